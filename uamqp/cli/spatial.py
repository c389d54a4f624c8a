"""``uamqp spatial [--out DIR] [--doc docs/spatial.md] [--jobs N]``: every spatial scenario on
the core, validated in 3-D, as the results table of docs/spatial.md."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uamqp.cli.cli_args import check_int
from uamqp.reports.output import check_output_file, check_output_folder
from uamqp.scenarios.shipped import shipped_dir


def cmd_spatial(args: argparse.Namespace) -> int:
    check_int("--jobs", args.jobs, 1)
    out = check_output_folder(Path(args.out), "spatial")
    doc = check_output_file(Path(args.doc)) if args.doc else None
    from uamqp.reports.spatial_report import spatial_report  # the pipeline, after the checks

    rows = spatial_report(shipped_dir() / "spatial", out_dir=out, doc_path=doc,
                          plots=not args.no_plots, jobs=args.jobs, quiet=args.quiet,
                          compare_peers=not args.no_compare)
    bad = [r["scenario"] for r in rows if r.get("status") not in ("completed", "skipped")]
    print(f"{len(rows)} spatial scenarios -> {out}" + (f", {doc}" if doc else ""),
          file=sys.stderr)
    if bad:
        print(f"stopped or degraded (see the table): {', '.join(bad)}", file=sys.stderr)
    return 0
