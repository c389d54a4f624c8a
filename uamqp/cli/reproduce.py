"""``uamqp reproduce [--out DIR] [--doc FILE] [--jobs N]``: every paper scenario, ours beside
the paper's figures, as docs/reproduction.md."""

from __future__ import annotations

import argparse
import os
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


def register(rp: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp reproduce``."""
    rp.add_argument("--out", default="results/reproduction", help="results root folder")
    rp.add_argument("--doc", default="docs/reproduction.md", help="Markdown report to write")
    rp.add_argument("--no-plots", action="store_true")
    rp.add_argument("--paper-only", action="store_true",
                    help="skip the drift-free (beyond the paper) reruns")
    rp.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="worker processes, one case each (default: all cores)")
    rp.add_argument("--quiet", action="store_true")
    rp.set_defaults(func=cmd_reproduce)
