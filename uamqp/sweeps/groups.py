"""How a sweep's cases group into lines: the x axis and the line axes of its tables and
figures, a line's label, and the figure of every case by line and x value. The tables
(:mod:`uamqp.sweeps.report`) and the figures (:mod:`uamqp.sweeps.plots`) both read them."""

from __future__ import annotations

import math
from typing import Any

from uamqp.reports.formatting import fmt
from uamqp.sweeps.execute import SweepRun

__all__ = ["groups", "line_axes", "line_label"]


def line_axes(sr: SweepRun) -> tuple[str | None, list[str]]:
    """(x axis, line axes) of the line plots and tables: ``plot.x`` or the first numeric
    grid axis; one line per combination of the other grid axes (``method.name`` first)."""
    sw = sr.sweep
    num = [a.key for a in sw.grid_axes if all(isinstance(v, (int, float))
                                              and not isinstance(v, bool) for v in a.values)]
    x = sw.spec.plot.x or (num[0] if num else None)
    rest = [a.key for a in sw.grid_axes if a.key != x and len(a.values) > 1]
    rest.sort(key=lambda k: k != "method.name")
    return x, rest


def line_label(values: dict[str, Any], keys: list[str]) -> str:
    """The label of one line: the method name bare, other axes as ``field = value``."""
    parts = [str(values[k]) if k == "method.name" else f"{k.rsplit('.', 1)[-1]} = "
             f"{fmt(values[k], nonfinite='-')}" for k in keys]
    return ", ".join(parts)


def groups(sr: SweepRun, fig: str, x: str | None, lines: list[str]
           ) -> dict[str, dict[Any, list[float]]]:
    """{line label: {x value: [figure of each case there]}} (NaN for missing or failed)."""
    out: dict[str, dict[Any, list[float]]] = {}
    for c, s in zip(sr.sweep.cases, sr.summaries):
        xv = c.values.get(x) if x else ""
        v = s.get(fig)
        val = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan
        out.setdefault(line_label(c.values, lines), {}).setdefault(xv, []).append(val)
    return out
