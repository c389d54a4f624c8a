"""The ``uamqp`` command line: :mod:`uamqp.cli.main` parses the arguments of every command
and maps the outcome to an exit code, one module per command does the work
(``uamqp.cli.<command>.cmd_<command>``, imported when it runs), :mod:`uamqp.cli.cli_args`
holds what the commands share. Nothing outside this package imports it."""

from uamqp.cli.main import main

__all__ = ["main"]
