"""``uamqp compare SCENARIO.yaml --methods egj,qp-proxqp,... [--out DIR] [--summary-only]``:
the same scenario with each method, side by side (comparison.json, comparison.md,
comparison.png; plus one result folder per method unless ``--summary-only``); the engine is
:mod:`uamqp.reports.compare`. Every method must be installed before any runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uamqp.cli.cli_args import check_installed, exit_code, parse_methods
from uamqp.method_names import known_method_names
from uamqp.reports.output import check_output_folder
from uamqp.scenarios.shipped import resolve_scenario


def cmd_compare(args: argparse.Namespace) -> int:
    methods = parse_methods(args.methods, known_method_names(), options=False)
    check_installed("--methods", args.methods, methods)  # before any method runs
    path = resolve_scenario(args.scenario)
    out = check_output_folder(Path(args.out) if args.out
                              else Path("results") / (path.stem + "_cmp"), "compare")
    from uamqp.scenarios.loader import load_scenario  # the schema first, then the robot

    load_scenario(path, methods=known_method_names())
    from uamqp.reports.compare import compare, markdown_table  # the pipeline, after the checks

    rows = compare(path, methods, out, summary_only=args.summary_only)
    print(markdown_table(rows))
    print(f"-> {out}/comparison.md, comparison.json, comparison.png", file=sys.stderr)
    return exit_code([r.get("final_status", "error") for r in rows.values()])
