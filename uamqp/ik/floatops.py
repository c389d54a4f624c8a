"""Plain-float helpers for the per-step hot path (lists of floats, no numpy overhead)."""

from __future__ import annotations


def dot(a: list[float], x: list[float]) -> float:
    """Sum of a_i x_i over two equal-length float lists."""
    s = 0.0
    for ai, xi in zip(a, x):
        s += ai * xi
    return s
