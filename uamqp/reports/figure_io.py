"""What every report figure shares: the PNG path (``.png`` appended to a path without a
suffix, parent folders created), the save (PNG at :data:`DPI`, the figure closed even on
error), the log-axis cleaning of a series, and the style of curves that may coincide (a
colour, line style and marker per curve, and a note naming the curves that agree)."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["COINCIDE_REL", "DPI", "coincidence_note", "coinciding_groups", "curve_style",
           "out_path", "positive_or_nan", "relative_difference", "save_figure"]

DPI = 120
"""Resolution of every PNG figure, dots per inch."""


def out_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a PNG path (``.png`` appended when it has no suffix), its folder made."""
    p = Path(path)
    if not p.suffix:
        p = p.with_suffix(".png")
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` as PNG and close it (also when writing fails)."""
    try:
        fig.savefig(path, format="png", dpi=DPI, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def positive_or_nan(values: np.ndarray) -> np.ndarray:
    """Copy with non-finite and non-positive entries replaced by NaN (for log axes)."""
    v = np.array(values, dtype=float, copy=True)
    v[~np.isfinite(v) | (v <= 0.0)] = np.nan
    return v


# --------------------------------------------------------------------------------------------
# Curves that coincide: a distinct style per curve, and a note naming the ones that agree
# --------------------------------------------------------------------------------------------

LINE_STYLES = ("-", "--", "-.", ":", (0, (5, 1.5, 1, 1.5, 1, 1.5)), (0, (1, 1)))
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
COINCIDE_REL = 1e-3
"""Two curves coincide on a figure when they differ by at most this fraction of their own
scale (:func:`relative_difference`): 0.1 % of an axis is below one pixel of a figure panel."""


def curve_style(k: int, n_points: int, n_curves: int) -> dict[str, object]:
    """Matplotlib ``plot`` keywords of the ``k``-th of ``n_curves`` curves of ``n_points``
    samples: its own colour, line style and marker, the markers every ~1/10 of the curve and
    shifted per curve (so that coinciding curves show each other's markers), the first curve
    widest (so that it shows around the ones drawn over it)."""
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    every = max(1, n_points // 10)
    return {"color": colors[k % len(colors)], "linestyle": LINE_STYLES[k % len(LINE_STYLES)],
            "marker": MARKERS[k % len(MARKERS)], "markersize": 5.0, "markerfacecolor": "none",
            "markevery": (int(k * every / max(n_curves, 1)) % every, every),
            "linewidth": max(0.9, 2.4 - 0.3 * k), "zorder": 2 + 0.01 * k}


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max(|a|, |b|) over the samples where both are finite (0 when both are
    identically zero, inf when they have different shapes or no finite sample in common)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return math.inf
    ok = np.isfinite(a) & np.isfinite(b)
    if not ok.any():
        return math.inf
    scale = max(float(np.max(np.abs(a[ok]))), float(np.max(np.abs(b[ok]))))
    diff = float(np.max(np.abs(a[ok] - b[ok])))
    return 0.0 if diff == 0.0 else (diff / scale if scale > 0 else math.inf)


def coinciding_groups(series: Mapping[str, Sequence[np.ndarray]],
                      tol: float = COINCIDE_REL) -> list[tuple[list[str], float]]:
    """Groups of curve names whose every series agree to ``tol`` (:func:`relative_difference`,
    per series, the largest over the series), with the largest relative difference inside the
    group; names in their given order, groups of two or more only.

    Args:
        series: per name the same number of arrays (e.g. one per panel of a figure).
    """
    names = list(series)
    parent = {n: n for n in names}

    def root(n: str) -> str:
        while parent[n] != n:
            n = parent[n]
        return n

    worst: dict[tuple[str, str], float] = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if len(series[a]) != len(series[b]):
                continue
            r = max((relative_difference(x, y) for x, y in zip(series[a], series[b])),
                    default=math.inf)
            worst[(a, b)] = r
            if r <= tol:
                parent[root(b)] = root(a)
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(root(n), []).append(n)
    out = []
    for members in groups.values():
        if len(members) > 1:
            r = max(worst[(a, b)] for i, a in enumerate(members) for b in members[i + 1:])
            out.append((members, r))
    return out


def coincidence_note(groups: Sequence[tuple[Sequence[str], float]]) -> str:
    """"egj = qp-daqp to 1e-9 of their scale" per group (the relative difference of
    :func:`relative_difference` rounded up to a decade; "exactly" when it is 0), one line per
    group, and why only one curve shows; "" for no group."""
    lines = []
    for members, r in groups:
        to = "exactly" if r == 0 else f"to 1e{math.ceil(math.log10(r))} of their scale"
        lines.append(" = ".join(members) + f" {to} (curves drawn over each other)")
    return "\n".join(lines)
