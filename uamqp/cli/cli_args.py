"""What the commands share: exit codes, the ``--methods`` list and integer options.

Below every command module (``uamqp.cli.<command>``) and above nothing of the CLI; it imports
only :mod:`uamqp.errors` and :mod:`uamqp.method_names`, so that ``uamqp --help`` and every
bad-input error stay fast (the commands import the pipeline after these checks).
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from pathlib import Path

from uamqp.errors import ParameterError
from uamqp.method_names import install_hint, missing_methods
from uamqp.scenarios.shipped import shipped_dir

__all__ = ["EXIT_CODES", "check_installed", "check_int", "exit_code", "parse_methods"]

EXIT_CODES = {"completed": 0, "error": 2, "stopped": 3, "degraded": 4}
"""Exit codes (README, "Using it"): 0 every run completed; 2 bad input (one ``uamqp: error``
line); 3 a run stopped early (``singular``, ``failed``, ``diverged``) or a compared method
could not run; 4 every run went to the end but one is ``degraded`` (tracking relaxed or a
velocity limit exceeded on some steps)."""


def exit_code(statuses: list[str]) -> int:
    """The exit code of runs ending with ``statuses`` (the worst one wins)."""
    if any(s not in ("completed", "degraded") for s in statuses):
        return EXIT_CODES["stopped"]
    return EXIT_CODES["degraded"] if "degraded" in statuses else EXIT_CODES["completed"]


def parse_methods(text: str, known: Sequence[str], flag: str = "--methods",
                  options: bool = True) -> list[str]:
    """``a,b,c`` -> names, each one of ``known`` (``name[:options]`` if ``options``, as in
    bench), none twice.

    Args:
        text: the option's value.
        known: the known method names (:func:`uamqp.method_names.known_method_names`).
        flag: the option, for the error message.
        options: whether ``name:key=value`` items are allowed (bench) or refused (compare).

    Returns:
        The items of ``text``, stripped, in order.

    Raises:
        ParameterError: empty list, unknown name (with a suggestion), a repeated one, or
            options where they are not taken.
    """
    items = [m.strip() for m in text.split(",")]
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
    """``value`` of ``flag`` must be an integer >= ``minimum``.

    Raises:
        ParameterError: ``value`` < ``minimum``.
    """
    if value < minimum:
        raise ParameterError(flag, value, f"an integer >= {minimum}")
    return value


def check_installed(flag: str, text: str, methods: Sequence[str]) -> list[str]:
    """Every one of ``methods`` (known names, ``name[:options]`` allowed) is installed, so
    that nothing is computed for a command that would stop at a later method.

    Raises:
        ParameterError: naming each missing method and its install command.
    """
    missing = missing_methods(list(methods))
    if missing:
        hints = "; ".join(f"{m.partition(':')[0]}: {install_hint(m.partition(':')[0])}"
                          for m in missing)
        raise ParameterError(flag, text, f"installed methods only ({hints})")
    return list(methods)


def report_page(doc: str | None, docs: bool, page: str) -> Path | None:
    """The Markdown page a report command writes: ``--doc FILE``, the checkout's
    ``docs/<page>`` (``--docs``), or None for the command's own default (in its results
    folder: the checkout is left untouched).

    Raises:
        ParameterError: both given, or ``--docs`` outside a checkout of the repository.
    """
    if doc and docs:
        raise ParameterError("--docs", True, "either --doc FILE or --docs, not both")
    if doc:
        return Path(doc)
    if not docs:
        return None
    root = shipped_dir().parent
    if not (root / "pyproject.toml").is_file() or not (root / "docs").is_dir():
        raise ParameterError("--docs", True, "a run from a checkout of the repository "
                             "(its docs/ folder); give --doc FILE elsewhere")
    return root / "docs" / page
