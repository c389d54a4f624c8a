"""Figures of a run computed from its commanded rates and its validated reaction torque:
the commanded joint accelerations against their limit, and how much the reaction torque
chatters (total variation, sign flips between values of some size)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

FLIP_THRESHOLD_NM = 0.05
"""A sign flip counts when the torque changes sign between two values above this, N m."""


def step_figures(step_times_us: np.ndarray, counts: dict[str, int],
                 degrading: tuple[str, ...]) -> dict[str, Any]:
    """Per-step IK time (median, p99, max, us, over the finite samples) and the step counts
    (``degrading``: the statuses on which the EE task was not done as commanded)."""
    st = np.asarray(step_times_us, dtype=float)
    st = st[np.isfinite(st)]
    nan = float("nan")
    return {
        "median_step_us": float(np.median(st)) if st.size else nan,
        "p99_step_us": float(np.percentile(st, 99)) if st.size else nan,
        "max_step_us": float(np.max(st)) if st.size else nan,
        "steps": int(st.size),
        "step_status_counts": counts,
        "degraded_steps": int(sum(counts.get(s, 0) for s in degrading)),
        "steps_attempted": int(sum(counts.values())),
    }


def commanded_acceleration(dq: np.ndarray, dt: float) -> np.ndarray:
    """(N, n) commanded accelerations (dq_k - dq_{k-1}) / dt, rad/s^2, from rest
    (dq_{-1} = 0); rows with a non-finite rate are NaN."""
    dq = np.asarray(dq, dtype=float)
    prev = np.vstack([np.zeros((1, dq.shape[1])), dq[:-1]])
    return (dq - prev) / dt


def acceleration_figures(dq: np.ndarray, dt: float, ddq_max: float | None) -> dict[str, float]:
    """The largest commanded acceleration and, with a limit ``ddq_max`` (rad/s^2), the
    largest excess over it (0 when it holds)."""
    acc = np.abs(commanded_acceleration(dq, dt))
    acc = acc[np.isfinite(acc).all(axis=1)]
    peak = float(acc.max()) if acc.size else 0.0
    out = {"max_commanded_acceleration_rad_s2": peak}
    if ddq_max is not None:
        out["max_commanded_acceleration_limit_violation_rad_s2"] = max(0.0, peak - ddq_max)
    return out


def sign_flips(series: np.ndarray, threshold: float = FLIP_THRESHOLD_NM) -> int:
    """How often ``series`` (N,) changes sign between successive values whose magnitude
    exceeds ``threshold`` (smaller values in between are skipped)."""
    s = np.asarray(series, dtype=float)
    big = s[np.abs(s) > threshold]
    return int(np.count_nonzero(np.signbit(big[1:]) != np.signbit(big[:-1])))


def torque_chatter(tau: np.ndarray, threshold: float = FLIP_THRESHOLD_NM) -> dict[str, float]:
    """Total variation (N m) and sign flips of the reaction torque: ``tau`` (N,) (planar,
    phi sense) or (N, 3) (body axes; flips and variation summed over the axes)."""
    t = np.asarray(tau, dtype=float)
    t = t[:, None] if t.ndim == 1 else t
    t = t[np.isfinite(t).all(axis=1)]
    if not t.size:
        return {"reaction_torque_total_variation_Nm": math.nan, "reaction_torque_sign_flips": 0}
    tv = float(np.abs(np.diff(t, axis=0)).sum())
    flips = sum(sign_flips(t[:, j], threshold) for j in range(t.shape[1]))
    return {"reaction_torque_total_variation_Nm": tv, "reaction_torque_sign_flips": flips}
