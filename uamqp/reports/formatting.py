"""Numbers as table text, and JSON-safe copies of summaries: one implementation for the
CLI's summaries, comparison.md, docs/reproduction.md, docs/spatial.md and the sweep tables."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["fmt"]


def fmt(value: Any, *, digits: int = 3, none: str = "-", nonfinite: str | None = None) -> str:
    """One table cell.

    Args:
        value: a float (``digits`` significant digits), ``None``, a mapping (``key value``
            pairs, as the step-status counts) or anything else (``str``).
        digits: significant digits of a float.
        none: the text of ``None`` (a figure that does not apply or is missing).
        nonfinite: the text of a NaN or infinite float; ``None`` prints it as Python does
            (``nan``, ``inf``).

    Returns:
        The cell text.
    """
    if value is None:
        return none
    if isinstance(value, float):
        if nonfinite is not None and not math.isfinite(value):
            return nonfinite
        return f"{value:.{digits}g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k} {n}" for k, n in value.items())
    return str(value)


