"""What every report figure shares: the PNG path (``.png`` appended to a path without a
suffix, parent folders created), the save (PNG at :data:`DPI`, the figure closed even on
error) and the log-axis cleaning of a series."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["DPI", "out_path", "positive_or_nan", "save_figure"]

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
