"""A sweep's tables and figures: DIR/sweep.csv (one row per case), DIR/sweep.json
(provenance and timing), DIR/sweep.md (the figures of interest per axis value and method)
and the plots (a figure against one axis with a line per method, heat maps over two axes,
distributions for Monte Carlo)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from uamqp.reports.output import write_text_file
from uamqp.sweeps.execute import SweepRun

TIMING_KEYS = frozenset({"ik_time_s", "validation_time_s", "median_step_us", "p99_step_us",
                         "max_step_us"})
"""Summary figures that are wall-clock times: kept in each case's summary.json and in
sweep.json, left out of sweep.csv so that the table is the same on any machine."""
_SKIP = frozenset({"scenario", "scenario_digest", "versions", "machine", "method_options",
                   "ik", "validation", "model", "step_status_counts", "status", "message"})


def _scalar(v: Any) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def figures_of(summary: dict[str, Any]) -> dict[str, Any]:
    """The scalar summary figures of one case (no timings, no provenance), with the total
    masses of the IK's and the simulated model (kg)."""
    out = {k: v for k, v in summary.items()
           if k not in _SKIP and k not in TIMING_KEYS and _scalar(v)}
    model = summary.get("model") or {}
    for which in ("nominal", "simulated"):
        if isinstance(model.get(which), dict):
            out[f"{which}_total_mass_kg"] = model[which].get("total_mass_kg")
    return out


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else str(v)
    return str(v)


def table(sr: SweepRun) -> tuple[list[str], list[list[str]]]:
    """Header and rows of sweep.csv: case, digest, the swept values, sample, status,
    message, then every summary figure (sorted by name)."""
    sw = sr.sweep
    figs = [figures_of(s) for s in sr.summaries]
    names = sorted({k for f in figs for k in f})
    head = (["case", "digest"] + [a.key for a in sw.axes]
            + (["sample"] if sw.random_axes else []) + ["status", "message"] + names)
    rows = []
    for c, s, f in zip(sw.cases, sr.summaries, figs):
        row = [str(c.index), c.digest] + [_cell(c.values[a.key]) for a in sw.axes]
        if sw.random_axes:
            row.append(str(c.sample))
        row += [str(s.get("status", "")), str(s.get("message", ""))]
        row += [_cell(f.get(k)) for k in names]
        rows.append(row)
    return head, rows


def csv_text(sr: SweepRun) -> str:
    head, rows = table(sr)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    w.writerows(rows)
    return buf.getvalue()


def timing(sr: SweepRun) -> dict[str, Any]:
    """Cases run, wall time, cases per minute, and the sweep's overhead per case: the
    workers' busy time not spent in ``run_scenario`` (rendering, scheduling, writing) over
    the cases' run time, overhead = (wall x workers - sum run_s) / sum run_s."""
    n = len(sr.run_s)
    run = float(sum(sr.run_s.values()))
    wall = sr.exec_wall_s
    out = {"cases_run": n, "cases_skipped": int(sum(sr.skipped)), "wall_s": wall,
           "executor": sr.executor, "workers": sr.workers,
           "sum_case_run_s": run, "sum_case_render_s": float(sum(sr.write_s.values())),
           "parent_write_s": sr.parent_write_s}
    if n and wall > 0:
        out["cases_per_min"] = 60.0 * n / wall
        out["mean_case_run_s"] = run / n
        out["overhead_fraction"] = (wall * sr.workers - run) / run if run > 0 else None
    return out


def provenance(sr: SweepRun, command: str, validate_s: float) -> dict[str, Any]:
    from uamqp.provenance import json_safe, machine, package_versions

    sw = sr.sweep
    cases = []
    for c, s, sk in zip(sw.cases, sr.summaries, sr.skipped):
        cases.append({"case": c.index, "digest": c.digest, "values": c.values,
                      "sample": c.sample, "status": s.get("status"), "skipped": sk,
                      "run_s": sr.run_s.get(c.digest), "render_s": sr.write_s.get(c.digest),
                      "timings": {k: s.get(k) for k in sorted(TIMING_KEYS) if k in s}})
    return json_safe({
        "sweep": sw.spec.name, "description": sw.spec.description, "file": str(sw.path),
        "command": command, "base": str(sw.base_path), "base_digest": sw.base.digest(),
        "set": sw.spec.set, "axes": {a.key: a.describe() for a in sw.axes},
        "samples": sw.spec.samples, "seed": sw.spec.seed, "n_cases": len(sw.cases),
        "validate_s": validate_s, "timing": timing(sr), "cases": cases,
        "versions": package_versions(), "machine": machine()})


def write_reports(sr: SweepRun, out: Path, command: str, validate_s: float,
                  plots: bool = True) -> dict[str, Path]:
    """sweep.csv, sweep.json, sweep.md and the figures into ``out``; returns them by name."""
    paths = {"csv": write_text_file(out / "sweep.csv", csv_text(sr)),
             "json": write_text_file(out / "sweep.json", json.dumps(
                 provenance(sr, command, validate_s), indent=2) + "\n"),
             "md": write_text_file(out / "sweep.md", markdown(sr))}
    if plots:
        from uamqp.sweeps.plots import write_sweep_plots

        paths.update(write_sweep_plots(sr, out))
    return paths


# ---------------------------------------------------------------------------------------------
# Markdown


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
             f"{_fmt(values[k])}" for k in keys]
    return ", ".join(parts)


def _fmt(v: Any) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def markdown(sr: SweepRun) -> str:
    """Per figure of interest: a table of the figure by x value (rows) and line (columns);
    with Monte Carlo axes the median and the 95th percentile over the samples."""
    sw = sr.sweep
    x, lines = line_axes(sr)
    t = timing(sr)
    out = [f"### Sweep `{sw.spec.name}`", "", sw.spec.description.strip(), "",
           f"Base `{sw.base_path.name}`, {len(sw.cases)} cases "
           f"({', '.join(f'`{a.key}`: {_axis_text(a)}' for a in sw.axes)}"
           f"{f'; {sw.spec.samples} samples, seed {sw.spec.seed}' if sw.spec.samples else ''}"
           f"). Statuses: {_status_counts(sr)}.", ""]
    if t.get("cases_per_min"):
        out += [f"Run: {t['cases_run']} cases on {t['workers']} {t['executor']} worker(s), "
                f"{t['cases_per_min']:.1f} cases/min, mean case {t['mean_case_run_s']:.2f} s, "
                f"overhead {100 * t['overhead_fraction']:.1f} % of the case run time.", ""]
    for fig in sw.spec.plot.figures:
        out += _figure_table(sr, fig, x, lines) + [""]
    return "\n".join(out)


def _axis_text(a: Any) -> str:
    if a.random:
        return json.dumps(a.describe())
    vals = [_fmt(v) for v in a.values]
    return "[" + ", ".join(vals) + "]"


def _status_counts(sr: SweepRun) -> str:
    counts: dict[str, int] = {}
    for s in sr.summaries:
        counts[str(s.get("status"))] = counts.get(str(s.get("status")), 0) + 1
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))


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


def _figure_table(sr: SweepRun, fig: str, x: str | None, lines: list[str]) -> list[str]:
    g = groups(sr, fig, x, lines)
    mc = bool(sr.sweep.random_axes)
    cols = list(g)
    xs = sorted({xv for d in g.values() for xv in d}, key=lambda v: (str(type(v)), v))
    what = "median (p95) over the samples" if mc else "value"
    by = ", ".join(f"`{k}`" for k in lines) or "-"
    out = [f"`{fig}` ({what}) by `{x or '-'}` (rows) and {by} (columns):", "",
           "| " + (x or "-") + " | " + " | ".join(str(c) for c in cols) + " |",
           "|---" * (len(cols) + 1) + "|"]
    for xv in xs:
        cells = []
        for c in cols:
            vals = np.array(g[c].get(xv, []), dtype=float)
            vals = vals[np.isfinite(vals)]
            if not vals.size:
                cells.append("-")
            elif mc:
                cells.append(f"{np.median(vals):.3g} ({np.percentile(vals, 95):.3g})")
            else:
                cells.append(f"{np.max(vals):.3g}")
        out.append(f"| {_fmt(xv)} | " + " | ".join(cells) + " |")
    return out
