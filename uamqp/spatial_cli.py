"""``uamqp spatial [--out DIR] [--doc docs/spatial.md] [--jobs N]``: every spatial scenario on
the core, validated in 3-D, as the results table of docs/spatial.md."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def cmd_spatial(args: argparse.Namespace) -> int:
    from uamqp.cli import check_int
    from uamqp.reports.output import check_output_file, check_output_folder
    from uamqp.reports.spatial_report import spatial_report
    from uamqp.scenarios.shipped import shipped_dir

    check_int("--jobs", args.jobs, 1)
    out = check_output_folder(Path(args.out), "spatial")
    doc = check_output_file(Path(args.doc)) if args.doc else None
    rows = spatial_report(shipped_dir() / "spatial", out_dir=out, doc_path=doc,
                          plots=not args.no_plots, jobs=args.jobs, quiet=args.quiet,
                          compare_peers=not args.no_compare)
    bad = [r["scenario"] for r in rows if r.get("status") not in ("completed", "skipped")]
    print(f"{len(rows)} spatial scenarios -> {out}" + (f", {doc}" if doc else ""),
          file=sys.stderr)
    if bad:
        print(f"stopped or degraded (see the table): {', '.join(bad)}", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    """Add the ``spatial`` sub-command to the ``uamqp`` parser."""
    s = subparsers.add_parser("spatial", help="run every spatial scenario on the core and "
                              "regenerate the results table of docs/spatial.md")
    s.add_argument("--out", default="results/spatial", help="results root folder")
    s.add_argument("--doc", default="docs/spatial.md",
                   help="Markdown file with the spatial-results markers ('' for none)")
    s.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="worker processes, one scenario each (default: all cores)")
    s.add_argument("--no-plots", action="store_true", help="skip the figures")
    s.add_argument("--no-compare", action="store_true",
                   help="skip the side-by-side comparisons with fixed-base, pink, gj, egj and "
                   "the QP")
    s.add_argument("--quiet", action="store_true", help="no progress on stderr")
    s.set_defaults(func=cmd_spatial)
