"""Command line: ``uamqp run | reproduce | compare | bench | methods | sweep | ...``."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Iterable

from uamqp.cli.cli_args import EXIT_CODES
from uamqp.errors import UamqpError

__all__ = ["COMMANDS", "build_parser", "main"]

COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("uamqp.cli.run", "run one scenario file and write its results folder"),
    "reproduce": ("uamqp.cli.reproduce", "run every paper scenario, regenerate "
                  "docs/reproduction.md"),
    "methods": ("uamqp.cli.methods", "list method names and whether they are installed"),
    "compare": ("uamqp.cli.compare", "run one scenario with several methods, side by side"),
    "bench": ("uamqp.cli.bench", "time the IK step per method and the validation simulator; "
              "regenerate docs/benchmarks.md"),
    "spatial": ("uamqp.cli.spatial", "run every spatial scenario on the core and regenerate "
                "the results table of docs/spatial.md"),
    "animate": ("uamqp.cli.animate", "write a self-contained 3-D HTML animation of a results "
                "folder (UAV, arm, desired and simulated EE paths)"),
    "sweep": ("uamqp.cli.sweep", "run a scenario over a grid or Monte Carlo samples of its "
              "fields (model mismatch, payload, gains, method)"),
}
"""Command name -> (its module, its one-line help), in the order of ``uamqp --help``.

Each module has ``register(parser)``, which adds the command's arguments and sets ``func``.
A command's module is imported only when that command is parsed: the commands import the
whole pipeline (Pinocchio, SciPy, matplotlib; over a second), which ``uamqp --help`` and
the one-line error of a bad command do not need."""


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The ``uamqp`` parser with the arguments of ``commands`` (default: every command); the
    other commands are listed with their help line only."""
    p = argparse.ArgumentParser(prog="uamqp", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    full = set(COMMANDS if commands is None else commands)
    for name, (module, help_text) in COMMANDS.items():
        parser = sub.add_parser(name, help=help_text)
        if name in full:
            importlib.import_module(module).register(parser)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run ``uamqp`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code
    (:data:`uamqp.cli.cli_args.EXIT_CODES`)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(argv[:1]).parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UamqpError as e:
        print(f"uamqp: error: {e}", file=sys.stderr)
        return EXIT_CODES["error"]
    except BrokenPipeError:  # the reader went away (`uamqp methods | head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
