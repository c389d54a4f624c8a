"""Command line: ``uamqp run | reproduce | compare | bench | methods | sweep | ...``."""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Callable

from uamqp.cli.cli_args import EXIT_CODES
from uamqp.errors import UamqpError

__all__ = ["COMMANDS", "build_parser", "configure_logging", "main"]

Command = Callable[[argparse.Namespace], int]


def _command(name: str) -> Command:
    """``cmd_<name>(args)`` of the module ``uamqp.cli.<name>``, imported when the command
    runs: the commands import the pipeline (Pinocchio, SciPy, matplotlib: over a second),
    which ``uamqp --help``, ``uamqp run --help`` and a mistyped option do not need."""
    def run(args: argparse.Namespace) -> int:
        return getattr(importlib.import_module(f"uamqp.cli.{name}"), f"cmd_{name}")(args)

    run.__name__ = f"cmd_{name}"
    return run


def _run_arguments(r: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp run``."""
    r.add_argument("scenario", help="scenario YAML file, or a shipped scenario by name such "
                   "as paper/s6_egj_line")
    r.add_argument("--out", help="results folder (default results/<scenario name>)")
    r.add_argument("--method", help="override the scenario's method (same names as files)")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    r.add_argument("--quiet", action="store_true", help="no progress output")
    r.set_defaults(func=_command("run"))


def _reproduce_arguments(rp: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp reproduce``."""
    rp.add_argument("--out", default="results/reproduction",
                    help="results folder: the runs, report.md and its figures "
                         "(default results/reproduction)")
    rp.add_argument("--doc", help="write the Markdown report here instead (its figures "
                                  "beside it, in figures/)")
    rp.add_argument("--docs", action="store_true",
                    help="regenerate the repository's docs/reproduction.md and docs/figures "
                         "(in a checkout only)")
    rp.add_argument("--no-plots", action="store_true")
    rp.add_argument("--paper-only", action="store_true",
                    help="skip the drift-free (beyond the paper) reruns")
    rp.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="worker processes, one case each (default: all cores)")
    rp.add_argument("--quiet", action="store_true")
    rp.set_defaults(func=_command("reproduce"))


def _methods_arguments(m: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp methods`` (none)."""
    m.set_defaults(func=_command("methods"))


def _compare_arguments(c: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp compare``."""
    c.add_argument("scenario", help="scenario YAML file, or a shipped scenario by name")
    c.add_argument("--methods", required=True,
                   help="comma-separated method names (as in scenario files), e.g. "
                   "egj,qp-proxqp,qp-osqp")
    c.add_argument("--out", help="output folder (default results/<scenario>_cmp)")
    c.add_argument("--summary-only", action="store_true",
                   help="write only comparison.md, comparison.json and comparison.png (no "
                   "per-method result folders)")
    c.set_defaults(func=_command("compare"))


def _bench_arguments(b: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp bench``."""
    b.add_argument("scenarios", nargs="*", help="scenario YAML files or shipped names "
                   "(default: the shipped scenarios/paper/*.yaml and scenarios/qp/*.yaml)")
    b.add_argument("--methods", help="comma-separated method names, each optionally with "
                   "option overrides, e.g. qp-osqp:max_iter=50 (default: the "
                   "scenario's own plus every applicable available method)")
    b.add_argument("--repeats", type=int, default=5, help="timed repeats per case (default 5)")
    b.add_argument("--warmup", type=int, default=1, help="untimed warm-up runs (default 1)")
    b.add_argument("--out", default="results/bench", help="folder of bench.json")
    b.add_argument("--doc", default=None,
                   help="Markdown report to write (default OUT/benchmarks.md; '' for none)")
    b.add_argument("--docs", action="store_true",
                   help="write the report into the checkout's docs/benchmarks.md")
    b.add_argument("--plot", default=None,
                   help="step-time plot (default: figures/bench_step_times.png beside a --doc "
                   "elsewhere, OUT/bench_step_times.png otherwise; '' for the latter)")
    b.add_argument("--no-validation", action="store_true",
                   help="skip the validation-simulator timing")
    b.add_argument("--pin-cpu", type=int, metavar="N",
                   help="run the timed loops on CPU N only (os.sched_setaffinity)")
    b.add_argument("--gc-off", action="store_true",
                   help="freeze and disable Python's garbage collector in every timed run")
    b.add_argument("--compare-conditions", action="store_true",
                   help="time every case as a plain process, then with --pin-cpu/--gc-off")
    b.add_argument("--placo-python", metavar="PYTHON",
                   help="interpreter that imports placo, for the compiled reference line "
                   "(default: this one)")
    b.add_argument("--no-placo", action="store_true", help="no placo reference line")
    b.add_argument("--quiet", action="store_true", help="no progress on stderr")
    b.set_defaults(func=_command("bench"), argv=None)


def _spatial_arguments(s: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp spatial``."""
    s.add_argument("--out", default="results/spatial", help="results root folder")
    s.add_argument("--doc", default="",
                   help="Markdown file with the spatial-results markers to write the table "
                        "into (default: OUT/report.md)")
    s.add_argument("--docs", action="store_true",
                   help="write the table into the checkout's docs/spatial.md")
    s.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="worker processes, one scenario each (default: all cores)")
    s.add_argument("--no-plots", action="store_true", help="skip the figures")
    s.add_argument("--no-compare", action="store_true",
                   help="skip the side-by-side comparisons with fixed-base, pink, gj, egj and "
                   "the QP")
    s.add_argument("--quiet", action="store_true", help="no progress on stderr")
    s.set_defaults(func=_command("spatial"))


def _animate_arguments(a: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp animate``."""
    a.add_argument("results_dir", help="results folder written by `uamqp run` (scenario.yaml, "
                   "trajectory.csv)")
    a.add_argument("--out", help="HTML file to write (default RESULTS_DIR/animation.html)")
    a.add_argument("--fps", type=float, default=30.0,
                   help="animation frames per second of simulated time (default 30, at most "
                   "240)")
    a.set_defaults(func=_command("animate"))


def _sweep_arguments(s: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp sweep``."""
    s.add_argument("sweep", help="sweep YAML file, or a shipped sweep by name such as "
                   "sweeps/paper_line_payload")
    s.add_argument("--out", help="results folder (default results/sweeps/<file name>)")
    s.add_argument("--jobs", type=int, default=1, help="local worker processes (default 1: "
                   "this process); with --dask local the LocalCluster's workers")
    s.add_argument("--dask", metavar="ADDRESS", help="run the cases on the Dask scheduler at "
                   "ADDRESS (tcp://host:8786), or 'local' for a LocalCluster; needs "
                   'pip install "uamqp-ik[dask]"')
    s.add_argument("--no-plots", action="store_true", help="skip the sweep's figures")
    s.add_argument("--case-plots", action="store_true", help="also the figures of every case")
    s.add_argument("--trajectories", action="store_true", help="also trajectory.csv and "
                   "steps.csv of every case (about 10 %% more time per case)")
    s.add_argument("--retry-failed", action="store_true",
                   help="run again the cases recorded with status error")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_command("sweep"))


def _scenarios_arguments(s: argparse.ArgumentParser) -> None:
    """The arguments of ``uamqp scenarios``."""
    s.add_argument("--json", action="store_true", help="as a JSON list of {name, description}")
    s.set_defaults(func=_command("scenarios"))


COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None]]] = {
    "run": ("run one scenario file and write its results folder", _run_arguments),
    "reproduce": ("run every paper scenario, report ours beside the paper's figures",
                  _reproduce_arguments),
    "methods": ("list method names and whether they are installed", _methods_arguments),
    "scenarios": ("list the shipped scenarios (the names uamqp run takes)",
                  _scenarios_arguments),
    "compare": ("run one scenario with several methods, side by side", _compare_arguments),
    "bench": ("time the IK step per method and the validation simulator; regenerate "
              "docs/benchmarks.md", _bench_arguments),
    "spatial": ("run every spatial scenario on the core: the results table in OUT/report.md "
                "(--docs: the checkout's docs/spatial.md)", _spatial_arguments),
    "animate": ("write a self-contained 3-D HTML animation of a results folder (UAV, arm, "
                "desired and simulated EE paths)", _animate_arguments),
    "sweep": ("run a scenario over a grid or Monte Carlo samples of its fields (model "
              "mismatch, payload, gains, method)", _sweep_arguments),
}
"""Command name -> (its help line, the function adding its arguments), in the order of
``uamqp --help``; the work is ``cmd_<name>`` in the module ``uamqp.cli.<name>``."""


class _Version(argparse.Action):
    """``--version``: uamqp-ik's version and those of pin and the QP backends, then exit 0."""

    def __call__(self, parser, namespace, values, option_string=None):
        from uamqp import __version__
        from uamqp.provenance import package_versions

        v = package_versions()
        deps = ", ".join(f"{k} {v[k]}" for k in ("pin", "qpsolvers", "proxsuite", "osqp",
                                                  "daqp", "quadprog") if k in v)
        print(f"uamqp-ik {__version__} ({deps})")
        parser.exit(0)


class _Stderr(logging.StreamHandler):
    """A handler writing to the ``sys.stderr`` of the moment (a test's capture included)."""

    @property
    def stream(self):  # noqa: D102
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:  # StreamHandler.__init__ sets it
        pass


def configure_logging(verbosity: int = 0) -> logging.Logger:
    """Route the library's messages (the ``uamqp`` logger and its children) to stderr as
    ``uamqp: <message>`` lines: warnings and errors by default (``verbosity`` 0), errors only
    at -1 (``-q``), also info at 1 (``-v``) and debug at 2 (``-vv``). Replaces the handler
    an earlier call installed. Progress bars and tables are the commands' own output."""
    level = {-1: logging.ERROR, 0: logging.WARNING, 1: logging.INFO}.get(
        verbosity, logging.DEBUG if verbosity > 1 else logging.ERROR)
    log = logging.getLogger("uamqp")
    for h in [h for h in log.handlers if isinstance(h, _Stderr)]:
        log.removeHandler(h)
    handler = _Stderr()
    handler.setFormatter(logging.Formatter("uamqp: %(message)s"))
    log.addHandler(handler)
    log.setLevel(level)
    return log


def build_parser() -> argparse.ArgumentParser:
    """The ``uamqp`` parser: one sub-command per entry of :data:`COMMANDS`."""
    p = argparse.ArgumentParser(prog="uamqp", description=__doc__)
    p.add_argument("--version", action=_Version, nargs=0,
                   help="print the version of uamqp-ik, Pinocchio and the QP backends")
    p.add_argument("-v", "--verbose", action="count", default=0, dest="log_verbose",
                   help="more library messages: -v info, -vv debug (default: warnings)")
    p.add_argument("-q", "--quiet", action="store_true", dest="log_quiet",
                   help="library messages: errors only (a command's own --quiet hides its "
                   "progress)")
    sub = p.add_subparsers(dest="command", required=True)
    for name, (help_text, add_arguments) in COMMANDS.items():
        add_arguments(sub.add_parser(name, help=help_text))
    return p


def main(argv: list[str] | None = None) -> int:
    """Run ``uamqp`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code
    (:data:`uamqp.cli.cli_args.EXIT_CODES`)."""
    args = build_parser().parse_args(argv)
    log = configure_logging(-1 if args.log_quiet else args.log_verbose)
    try:
        rc = int(args.func(args) or 0)
        log.debug("uamqp %s: exit %d", args.command, rc)
        return rc
    except UamqpError as e:
        print(f"uamqp: error: {e}", file=sys.stderr)
        return EXIT_CODES["error"]
    except KeyboardInterrupt as e:  # Ctrl-C: one line (a sweep says how to resume), 130
        print(f"uamqp: {str(e) or 'interrupted'}", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`uamqp methods | head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
