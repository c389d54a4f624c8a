"""``uamqp reproduce [--out DIR] [--doc FILE | --docs] [--jobs N]``: every paper scenario,
ours beside the paper's figures, as a Markdown report: ``DIR/report.md`` by default (the
checkout is left untouched), the repository's ``docs/reproduction.md`` with ``--docs``."""

from __future__ import annotations

import argparse
from pathlib import Path

from uamqp.cli.cli_args import check_int, exit_code, report_page
from uamqp.reports.output import check_output_file, check_output_folder
from uamqp.scenarios.shipped import shipped_dir


def cmd_reproduce(args: argparse.Namespace) -> int:
    check_int("--jobs", args.jobs, 1)
    out = check_output_folder(Path(args.out), "reproduce")
    doc = check_output_file(report_page(args.doc, args.docs, "reproduction.md")
                            or out / "report.md")
    if not args.no_plots:  # figures are replaced one file at a time beside the report
        check_output_file(doc.parent / "figures" / "s4_trolley_ideal_strobe.png")
    from uamqp.reports.reproduction import reproduce  # the pipeline, after the checks

    cases = reproduce(shipped_dir() / "paper", out_dir=out, doc_path=doc,
                      plots=not args.no_plots, beyond=not args.paper_only,
                      progress_enabled=not args.quiet, jobs=args.jobs)
    print(f"wrote {doc.resolve()} and {out.resolve()}/")
    return exit_code([c.paper_mode.get("status", "failed") for c in cases])
