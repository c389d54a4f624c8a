"""``uamqp reproduce [--out DIR] [--doc FILE] [--jobs N]``: every paper scenario, ours beside
the paper's figures, as docs/reproduction.md."""

from __future__ import annotations

import argparse
from pathlib import Path

from uamqp.cli.cli_args import check_int, exit_code
from uamqp.reports.output import check_output_file, check_output_folder
from uamqp.reports.reproduction import reproduce
from uamqp.scenarios.shipped import shipped_dir


def cmd_reproduce(args: argparse.Namespace) -> int:
    check_int("--jobs", args.jobs, 1)
    out, doc = check_output_folder(Path(args.out)), check_output_file(Path(args.doc))
    if not args.no_plots:  # figures are replaced one file at a time beside the report
        check_output_file(doc.parent / "figures" / "s4_trolley_ideal_strobe.png")
    cases = reproduce(shipped_dir() / "paper", out_dir=out, doc_path=doc,
                      plots=not args.no_plots, beyond=not args.paper_only,
                      progress_enabled=not args.quiet, jobs=args.jobs)
    print(f"wrote {args.doc} and {args.out}/")
    return exit_code([c.paper_mode.get("status", "failed") for c in cases])
