"""The sweep's figures: each figure of interest against one axis (a line per method), heat
maps over the first two numeric grid axes (one per line value), and histograms of the
Monte Carlo samples (one per line value, overlaid).

Lines and histograms that coincide (egj and the QP often do) stay visible: each has its own
colour, line style and hollow marker (:func:`~uamqp.reports.figure_io.curve_style`), the
legend sits outside the axes, and a note under the title names the lines that agree
(:func:`~uamqp.reports.figure_io.coinciding_groups`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uamqp.reports.figure_io import (  # noqa: E402
    LINE_STYLES,
    coincidence_note,
    coinciding_groups,
    curve_style,
    save_figure,
)
from uamqp.sweeps.execute import SweepRun  # noqa: E402
from uamqp.sweeps.groups import groups, line_axes, line_label  # noqa: E402


def _safe(key: str) -> str:
    return key.replace(".", "_")


def _numeric_axes(sr: SweepRun) -> list[str]:
    return [a.key for a in sr.sweep.grid_axes
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in a.values)
            and len(a.values) > 1]


def write_sweep_plots(sr: SweepRun, out: Path) -> dict[str, Path]:
    """Every figure that the sweep's axes allow; returns the written files by name."""
    x, lines = line_axes(sr)
    paths: dict[str, Path] = {}
    num = _numeric_axes(sr)
    for fig in sr.sweep.spec.plot.figures:
        if x is not None and not sr.sweep.random_axes:
            p = _line_plot(sr, fig, x, lines, out / f"{_safe(fig)}_vs_{_safe(x)}.png")
            paths[p.stem] = p
        if len(num) >= 2:
            for p in _heat_maps(sr, fig, num[0], num[1], lines, out):
                paths[p.stem] = p
        if sr.sweep.random_axes:
            p = _distribution(sr, fig, lines, out / f"{_safe(fig)}_distribution.png")
            paths[p.stem] = p
    return paths


def _line_plot(sr: SweepRun, fig: str, x: str, lines: list[str], path: Path) -> Path:
    g = groups(sr, fig, x, lines)
    f, ax = plt.subplots(figsize=(6.4, 4.2))
    curves: dict[str, list[np.ndarray]] = {}
    for k, (lv, d) in enumerate(g.items()):
        xs = sorted(d)
        ys = [np.nanmax(d[v]) if np.isfinite(d[v]).any() else math.nan for v in xs]
        style = curve_style(k, len(xs), len(g))
        style.update(markevery=None, markersize=7.0 - 0.5 * (k % 4))
        ax.plot(xs, ys, label=lv if lines else None, **style)
        curves[str(lv)] = [np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)]
    _log(ax, sr, [v for d in g.values() for vals in d.values() for v in vals])
    ax.set_xlabel(x)
    ax.set_ylabel(fig)
    ax.grid(True, alpha=0.3)
    _title_and_legend(f, ax, f"{sr.sweep.spec.name}: {fig}", lines, curves)
    return _save(f, path)


def _title_and_legend(f: Any, ax: Any, title: str, lines: list[str],
                      curves: dict[str, list[np.ndarray]]) -> None:
    """Title, the note naming coinciding lines under it, the legend outside on the right."""
    note = coincidence_note(coinciding_groups(curves)) if len(curves) > 1 else ""
    ax.set_title(title + (f"\n{note}" if note else ""), fontsize=10 if note else None)
    if lines:
        ax.legend(title=", ".join(k.rsplit(".", 1)[-1] for k in lines), fontsize=8,
                  loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)


def _save(f: Any, path: Path) -> Path:
    f.tight_layout()
    return save_figure(f, path)


def _log(ax: Any, sr: SweepRun, values: list[float]) -> None:
    v = np.array(values, dtype=float)
    v = v[np.isfinite(v)]
    if sr.sweep.spec.plot.log_y and v.size and (v > 0).all():
        ax.set_yscale("log")


def _heat_maps(sr: SweepRun, fig: str, kx: str, ky: str, lines: list[str], out: Path
               ) -> list[Path]:
    sw = sr.sweep
    xs = sorted({c.values[kx] for c in sw.cases})
    ys = sorted({c.values[ky] for c in sw.cases})
    by_line: dict[Any, np.ndarray] = {}
    for c, s in zip(sw.cases, sr.summaries):
        lv = line_label(c.values, [k for k in lines if k not in (kx, ky)])
        grid = by_line.setdefault(lv, np.full((len(ys), len(xs)), np.nan))
        v = s.get(fig)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            i, j = ys.index(c.values[ky]), xs.index(c.values[kx])
            grid[i, j] = v if np.isnan(grid[i, j]) else max(grid[i, j], v)
    paths = []
    for lv, grid in by_line.items():
        f, ax = plt.subplots(figsize=(6.0, 4.6))
        data = np.log10(grid) if sw.spec.plot.log_y and (grid[np.isfinite(grid)] > 0).all() \
            else grid
        im = ax.imshow(data, origin="lower", aspect="auto", cmap="viridis",
                       extent=(-0.5, len(xs) - 0.5, -0.5, len(ys) - 0.5))
        ax.set_xticks(range(len(xs)), [f"{v:.3g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:.3g}" for v in ys])
        ax.set_xlabel(kx)
        ax.set_ylabel(ky)
        label = f"log10 {fig}" if data is not grid else fig
        f.colorbar(im, ax=ax, label=label)
        ax.set_title(f"{sw.spec.name}: {fig}" + (f" ({lv})" if lv != "" else ""))
        f.tight_layout()
        suffix = f"_{_safe(lv).replace(' = ', '_').replace(', ', '_')}" if lv else ""
        paths.append(_save(f, out / f"{_safe(fig)}_heatmap{suffix}.png"))
    return paths


def _distribution(sr: SweepRun, fig: str, lines: list[str], path: Path) -> Path:
    g = groups(sr, fig, None, lines)
    f, ax = plt.subplots(figsize=(6.4, 4.2))
    vals_all = [v for d in g.values() for vals in d.values() for v in vals]
    v = np.array(vals_all, dtype=float)
    v = v[np.isfinite(v)]
    log = sr.sweep.spec.plot.log_y and v.size and (v > 0).all()
    bins = (np.geomspace(v.min(), v.max() * 1.0001, 25) if log and v.min() < v.max()
            else 25)
    curves: dict[str, list[np.ndarray]] = {}
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (lv, d) in enumerate(g.items()):
        case_values = np.array([y for vals in d.values() for y in vals], dtype=float)
        curves[str(lv)] = [case_values]
        x = case_values[np.isfinite(case_values)]
        if x.size:
            ax.hist(x, bins=bins, histtype="step", lw=max(0.9, 2.4 - 0.4 * k),
                    ls=LINE_STYLES[k % len(LINE_STYLES)], color=colors[k % len(colors)],
                    label=lv if lines else None)
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(fig)
    ax.set_ylabel("cases")
    _title_and_legend(f, ax, f"{sr.sweep.spec.name}: {fig} over {sr.sweep.spec.samples} "
                      "samples", lines, curves)
    return _save(f, path)
