"""``uamqp spatial [--out DIR] [--doc FILE | --docs] [--jobs N]``: every spatial scenario on
the core, validated in 3-D, as a results table: ``OUT/report.md`` by default (the checkout is
left untouched), the table between the markers of ``--doc FILE``, or the repository's
docs/spatial.md with ``--docs``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uamqp.cli.cli_args import check_int, report_page
from uamqp.reports.output import (
    SPATIAL_CMP_MARKERS,
    SPATIAL_MARKERS,
    check_marked_file,
    check_output_file,
    check_output_folder,
)
from uamqp.scenarios.shipped import shipped_dir


def cmd_spatial(args: argparse.Namespace) -> int:
    check_int("--jobs", args.jobs, 1)
    out = check_output_folder(Path(args.out), "spatial")
    doc = report_page(args.doc, args.docs, "spatial.md")
    command = ("uamqp spatial --docs" if args.docs else
               f"uamqp spatial --doc {args.doc}" if args.doc else "uamqp spatial")
    if doc is not None:
        marks = list(SPATIAL_MARKERS) + ([] if args.no_compare else list(SPATIAL_CMP_MARKERS))
        doc = check_marked_file("--doc", check_output_file(doc), marks)
    from uamqp.reports.spatial_report import spatial_report  # the pipeline, after the checks

    rows = spatial_report(shipped_dir() / "spatial", out_dir=out, doc_path=doc,
                          plots=not args.no_plots, jobs=args.jobs, quiet=args.quiet,
                          compare_peers=not args.no_compare, command=command)
    bad = [r["scenario"] for r in rows if r.get("status") not in ("completed", "skipped")]
    page = doc if doc is not None else out / "report.md"
    print(f"{len(rows)} spatial scenarios -> {out}/, {page}", file=sys.stderr)
    if bad:
        print(f"stopped or degraded (see the table): {', '.join(bad)}", file=sys.stderr)
    return 0
