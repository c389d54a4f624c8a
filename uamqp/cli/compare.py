"""``uamqp compare SCENARIO.yaml --methods egj,qp-proxqp,... [--out DIR] [--summary-only]``:
the same scenario with each method, side by side (comparison.json, comparison.md,
comparison.png; plus one result folder per method unless ``--summary-only``); the engine is
:mod:`uamqp.reports.compare`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uamqp.cli.cli_args import exit_code, parse_methods
from uamqp.methods import known_method_names
from uamqp.reports.compare import compare, markdown_table
from uamqp.reports.output import check_output_folder
from uamqp.scenarios.shipped import resolve_scenario


def cmd_compare(args: argparse.Namespace) -> int:
    methods = parse_methods(args.methods, known_method_names(), options=False)
    path = resolve_scenario(args.scenario)
    out = check_output_folder(Path(args.out) if args.out
                              else Path("results") / (path.stem + "_cmp"), "compare")
    rows = compare(path, methods, out, summary_only=args.summary_only)
    print(markdown_table(rows))
    print(f"-> {out}/comparison.md, comparison.json, comparison.png", file=sys.stderr)
    return exit_code([r.get("final_status", "error") for r in rows.values()])
