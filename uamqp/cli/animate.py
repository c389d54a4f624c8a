"""``uamqp animate RESULTS_DIR [--out anim.html] [--fps N]``: a self-contained 3-D animation
(HTML, no network needed to open it) of a results folder written by ``uamqp run``.

``--fps`` and ``--out`` are checked before Pinocchio and the animation module are imported
(which checks ``fps`` again, for callers of :func:`uamqp.reports.animate.animate_results`, and
the results folder: a ``ResultsFolderError`` naming the missing file).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from uamqp.errors import ParameterError
from uamqp.reports.output import check_output_file

MAX_FPS = 240.0
"""The largest ``--fps`` (:data:`uamqp.reports.animate.MAX_FPS`)."""


def check_arguments(args: argparse.Namespace) -> Path:
    """The HTML file to write, once ``--fps`` is valid.

    Raises:
        ParameterError: ``--fps`` outside (0, 240]; OutputError: ``--out`` cannot be written.
    """
    d = Path(args.results_dir)
    if not (math.isfinite(args.fps) and 0 < args.fps <= MAX_FPS):
        raise ParameterError("--fps", args.fps, f"a number in (0, {MAX_FPS:g}] (frames per "
                             "second of simulated time)")
    return check_output_file(Path(args.out)) if args.out else d / "animation.html"


def cmd_animate(args: argparse.Namespace) -> int:
    out = check_arguments(args)
    import numpy as np

    from uamqp.reports.animate import animate_results  # Pinocchio, after the checks
    from uamqp.reports.progress import Progress

    fr = animate_results(Path(args.results_dir), out, fps=args.fps,
                         progress=Progress(Path(args.results_dir).name))
    size_mb = out.stat().st_size / 1e6
    print(f"{fr.name} ({fr.method}): {fr.n_frames} frames over {fr.t[-1]:.2f} s -> {out} "
          f"({size_mb:.2f} MB)", file=sys.stderr)
    cf = fr.collision
    if cf is not None and (cf.pair >= 0).any():
        k = int(np.argmin(np.where(cf.pair >= 0, cf.distance_m, np.inf)))
        print(f"  closest pair over the frames: {cf.model.pairs[cf.pair[k]].name} at "
              f"{1e3 * cf.distance_m[k]:.1f} mm (t = {fr.t[k]:.2f} s; {len(cf.model.shapes)} "
              f"shapes, {len(cf.model.pairs)} pairs)", file=sys.stderr)
    return 0
