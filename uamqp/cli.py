"""Command line: ``uamqp run | reproduce | compare | bench | methods | sweep | ...``."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from uamqp.errors import UamqpError


class _Progress:
    """One-line progress on stderr for long runs (quiet when stderr is not a terminal,
    except for a line per phase)."""

    def __init__(self, label: str, enabled: bool = True) -> None:
        self.label = label
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.phase = ""
        self.t0 = time.perf_counter()

    def __call__(self, phase: str, fraction: float) -> None:
        if not self.enabled:
            return
        if phase != self.phase:
            if self.phase and self.tty:
                sys.stderr.write("\n")
            self.phase = phase
            self.t0 = time.perf_counter()
            if not self.tty:
                sys.stderr.write(f"{self.label}: {phase} ...\n")
        if self.tty:
            bar = "#" * int(30 * fraction)
            el = time.perf_counter() - self.t0
            sys.stderr.write(f"\r{self.label}: {phase:<11} [{bar:<30}] {100 * fraction:5.1f}% "
                             f"{el:6.1f}s")
            if fraction >= 1.0:
                sys.stderr.write("\n")
                self.phase = ""
        sys.stderr.flush()


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def print_summary(metrics: dict, file=None) -> None:
    file = file or sys.stdout
    keys = ["status", "reason", "degraded_steps", "steps_attempted", "method", "robot",
            "max_ee_error_m", "max_base_dx_m", "max_base_dy_m", "max_base_dz_m",
            "max_base_phi_rad", "max_base_tilt_rad", "max_reaction_torque_Nm",
            "max_position_limit_violation_rad",
            "max_velocity_limit_violation_rad_s", "ik_time_s", "median_step_us", "p99_step_us",
            "validation_time_s"]
    width = max(len(k) for k in keys)
    for k in keys:
        if k in metrics:
            print(f"  {k:<{width}}  {_fmt(metrics[k])}", file=file)


EXIT_CODES = {"completed": 0, "error": 2, "stopped": 3, "degraded": 4}
"""Exit codes (README, "Using it"): 0 every run completed; 2 bad input (one ``uamqp: error``
line); 3 a run stopped early (``singular``, ``failed``) or a compared method could not run;
4 every run went to the end but one is ``degraded`` (tracking relaxed on some steps)."""


def exit_code(statuses: list[str]) -> int:
    """The exit code of runs ending with ``statuses`` (the worst one wins)."""
    if any(s not in ("completed", "degraded") for s in statuses):
        return EXIT_CODES["stopped"]
    return EXIT_CODES["degraded"] if "degraded" in statuses else EXIT_CODES["completed"]


def parse_methods(text: str, flag: str = "--methods", options: bool = True) -> list[str]:
    """``a,b,c`` -> names, each a known method (``name[:options]`` if ``options``, as in
    bench), none twice.

    Raises:
        ParameterError: empty list, unknown name (with a suggestion), a repeated one, or
            options where they are not taken.
    """
    import difflib

    from uamqp.errors import ParameterError
    from uamqp.methods import known_method_names

    items = [m.strip() for m in text.split(",")]
    known = known_method_names()
    names = f"known method names ({', '.join(known)})"
    if not any(items) or not all(items):
        raise ParameterError(flag, text, f"one or more comma-separated {names}, none empty")
    for i, item in enumerate(items):
        base = item.partition(":")[0].strip()
        if base not in known:
            hint = difflib.get_close_matches(base, known, n=1)
            raise ParameterError(flag, text, f"{names}; {base!r} is unknown"
                                 + (f" (did you mean {hint[0]!r}?)" if hint else ""))
        if ":" in item and not options:
            raise ParameterError(flag, text, f"method names without options ({item!r}: "
                                 "name:options is bench's syntax; set method.options in the "
                                 "scenario file)")
        if item in items[:i]:
            raise ParameterError(flag, text, f"each method once; {item!r} is repeated")
    return items


def check_int(flag: str, value: int, minimum: int) -> int:
    """``value`` of ``flag`` must be an integer >= ``minimum``."""
    from uamqp.errors import ParameterError

    if value < minimum:
        raise ParameterError(flag, value, f"an integer >= {minimum}")
    return value


def cmd_run(args: argparse.Namespace) -> int:
    from uamqp.methods import known_method_names
    from uamqp.reports.output import check_output_folder, destination_note
    from uamqp.reports.results import write_results
    from uamqp.runner import run_scenario
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario

    sc = load_scenario(resolve_scenario(args.scenario), methods=known_method_names())
    if args.method and (len(parse_methods(args.method, "--method")) != 1 or ":" in args.method):
        from uamqp.errors import ParameterError

        raise ParameterError("--method", args.method, "one method name, without options")
    out = check_output_folder(Path(args.out) if args.out else Path("results") / sc.name, "run")
    run = run_scenario(sc, method=args.method, progress=_Progress(sc.name, not args.quiet))
    written = write_results(run, out, plots=False if args.no_plots else None)["summary"].parent
    print(f"{sc.name} ({run.method}) -> {written}")
    if note := destination_note(out, written):
        print(f"uamqp: {note}", file=sys.stderr)
    print_summary(run.summary)
    return exit_code([run.status])


def cmd_reproduce(args: argparse.Namespace) -> int:
    from uamqp.reports.output import check_output_file, check_output_folder
    from uamqp.reports.reproduction import reproduce
    from uamqp.scenarios.shipped import shipped_dir

    check_int("--jobs", args.jobs, 1)
    out, doc = check_output_folder(Path(args.out), "reproduce"), check_output_file(Path(args.doc))
    if not args.no_plots:  # figures are replaced one file at a time beside the report
        check_output_file(doc.parent / "figures" / "s4_trolley_ideal_strobe.png")
    cases = reproduce(shipped_dir() / "paper", out_dir=out, doc_path=doc,
                      plots=not args.no_plots, beyond=not args.paper_only,
                      progress_enabled=not args.quiet, jobs=args.jobs)
    print(f"wrote {args.doc} and {args.out}/")
    return exit_code([c.paper_mode.get("status", "failed") for c in cases])


def cmd_methods(args: argparse.Namespace) -> int:
    from uamqp.methods import available_methods, known_method_names

    avail = set(available_methods())
    for name in known_method_names():
        print(f"  {name:<16} {'available' if name in avail else 'not installed'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uamqp", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scenario file and write its results folder")
    r.add_argument("scenario", help="scenario YAML file, or a shipped scenario by name such "
                   "as paper/s6_egj_line")
    r.add_argument("--out", help="results folder (default results/<scenario name>)")
    r.add_argument("--method", help="override the scenario's method (same names as files)")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    r.add_argument("--quiet", action="store_true", help="no progress output")
    r.set_defaults(func=cmd_run)

    rp = sub.add_parser("reproduce", help="run every paper scenario, regenerate "
                        "docs/reproduction.md")
    rp.add_argument("--out", default="results/reproduction", help="results root folder")
    rp.add_argument("--doc", default="docs/reproduction.md", help="Markdown report to write")
    rp.add_argument("--no-plots", action="store_true")
    rp.add_argument("--paper-only", action="store_true",
                    help="skip the drift-free (beyond the paper) reruns")
    rp.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="worker processes, one case each (default: all cores)")
    rp.add_argument("--quiet", action="store_true")
    rp.set_defaults(func=cmd_reproduce)

    m = sub.add_parser("methods", help="list method names and whether they are installed")
    m.set_defaults(func=cmd_methods)

    from uamqp import animate_cli, bench_cli, compare_cli, spatial_cli, sweep_cli

    compare_cli.register(sub)
    bench_cli.register(sub)
    spatial_cli.register(sub)
    animate_cli.register(sub)
    sweep_cli.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UamqpError as e:
        print(f"uamqp: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:  # Ctrl-C: one line (a sweep says how to resume), 130
        print(f"uamqp: {e or 'interrupted'}", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`uamqp methods | head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
