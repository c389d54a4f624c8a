"""``uamqp animate RESULTS_DIR [--out anim.html] [--fps N]``: a self-contained 3-D animation
(HTML, no network needed to open it) of a results folder written by ``uamqp run``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uamqp.reports.animate import animate_results


def cmd_animate(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else Path(args.results_dir) / "animation.html"
    fr = animate_results(Path(args.results_dir), out, fps=args.fps)
    size_mb = out.stat().st_size / 1e6
    print(f"{fr.name} ({fr.method}): {fr.n_frames} frames over {fr.t[-1]:.2f} s -> {out} "
          f"({size_mb:.2f} MB)", file=sys.stderr)
    return 0
