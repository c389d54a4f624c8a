"""``uamqp run SCENARIO [--method NAME] [--out DIR]``: one scenario, its results folder and
its summary on stdout.

The arguments, the scenario's name and its schema are checked before the pipeline (Pinocchio,
the QP backends, matplotlib) is imported, so that a bad input answers at once."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TextIO

from uamqp.cli.cli_args import check_installed, exit_code, parse_methods
from uamqp.errors import ParameterError
from uamqp.method_names import known_method_names
from uamqp.reports.formatting import fmt
from uamqp.reports.output import check_output_folder, destination_note
from uamqp.reports.progress import Progress
from uamqp.scenarios.shipped import resolve_scenario

SUMMARY_KEYS = ["status", "reason", "degraded_steps", "steps_attempted", "method", "robot",
                "max_ee_error_m", "max_base_dx_m", "max_base_dy_m", "max_base_dz_m",
                "max_base_phi_rad", "max_base_tilt_rad", "max_reaction_torque_Nm",
                "max_position_limit_violation_rad", "max_velocity_limit_violation_rad_s",
                "ik_time_s", "median_step_us", "p99_step_us", "validation_time_s"]
"""The summary.json figures that ``uamqp run`` prints, in this order."""


def print_summary(metrics: dict, file: TextIO | None = None) -> None:
    """The :data:`SUMMARY_KEYS` of ``metrics`` present, one per line (floats to 4 digits)."""
    file = file or sys.stdout
    width = max(len(k) for k in SUMMARY_KEYS)
    for k in SUMMARY_KEYS:
        if k in metrics:
            print(f"  {k:<{width}}  {fmt(metrics[k], digits=4, none='None')}", file=file)


def cmd_run(args: argparse.Namespace) -> int:
    known = known_method_names()
    if args.method and (len(parse_methods(args.method, known, "--method")) != 1
                        or ":" in args.method):
        raise ParameterError("--method", args.method, "one method name, without options")
    path = resolve_scenario(args.scenario)
    out = check_output_folder(Path(args.out), "run") if args.out else None
    from uamqp.scenarios.loader import load_scenario  # the schema first, then the robot

    sc = load_scenario(path, methods=known)
    method = args.method or sc.method.name
    check_installed("--method" if args.method else "method.name", method, [method])
    out = out or check_output_folder(Path("results") / sc.name, "run")
    from uamqp.reports.results import write_results
    from uamqp.runner import run_scenario

    run = run_scenario(sc, method=args.method, progress=Progress(sc.name, not args.quiet))
    written = write_results(run, out, plots=False if args.no_plots else None)["summary"].parent
    print(f"{sc.name} ({run.method}) -> {written}")
    if note := destination_note(out, written):
        print(f"uamqp: {note}", file=sys.stderr)
    print_summary(run.summary)
    return exit_code([run.status])
