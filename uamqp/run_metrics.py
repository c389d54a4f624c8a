"""Figures of a run computed from its commanded rates and its validated reaction torque:
the commanded joint accelerations against their limit, and how much the reaction torque
chatters (total variation, sign flips between values of some size); with a ``collision:``
section, the validated minimum collision distance."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from uamqp.robot.collision import CollisionModel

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


COLLISION_SAMPLE_STRIDE = 10
"""The minimum collision distance of a run is computed on every this-th recorded sample
(and the last): ~1-4 ms per sample over every checked pair (GJK on ~70 pairs of the 7-DOF
arm), so every sample of a 5 s run at 1 ms would cost 5-20 s; at 10 it is 10 ms apart."""


@dataclass(frozen=True)
class CollisionSeries:
    """The validated configuration's minimum collision distance per recorded sample.

    Attributes:
        distance_m: (N,) the smallest distance over every checked pair, m (< 0: two shapes
            penetrate), NaN on the samples not checked (see ``stride``).
        pair: (N,) the index of that pair into ``names`` (NaN where not checked).
        names: the checked pairs' names (``CollisionModel.pairs``); stride: every stride-th
            sample (and the last) is checked.
    """

    distance_m: np.ndarray
    pair: np.ndarray
    names: tuple[str, ...]
    stride: int

    def figures(self) -> dict[str, Any]:
        """summary.json's ``min_collision_distance_m``, ``min_collision_pair`` (its name),
        ``min_collision_sample`` (its sample index), ``collision_sample_stride`` and
        ``collision_pairs`` (the names trajectory.csv's min_collision_pair indexes)."""
        out: dict[str, Any] = {"min_collision_distance_m": math.nan, "min_collision_pair": "",
                               "min_collision_sample": None}
        if np.isfinite(self.distance_m).any():
            i = int(np.nanargmin(self.distance_m))
            out = {"min_collision_distance_m": float(self.distance_m[i]),
                   "min_collision_pair": self.names[int(self.pair[i])], "min_collision_sample": i}
        return {**out, "collision_sample_stride": self.stride,
                "collision_pairs": list(self.names)}


def collision_series(model: CollisionModel, theta: np.ndarray, q_base: np.ndarray,
                     stride: int = COLLISION_SAMPLE_STRIDE) -> CollisionSeries:
    """:meth:`CollisionModel.min_distance` at the configurations (``theta`` (N, n) arm
    coordinates, ``q_base`` (N, nq_b) base) of every ``stride``-th sample and the last, on
    the collision model's robot."""
    import pinocchio as pin

    robot = model.robot
    N = theta.shape[0]
    dist, pair = np.full(N, np.nan), np.full(N, np.nan)
    names = tuple(p.name for p in model.pairs)
    index = {name: k for k, name in enumerate(names)}
    data = robot.model.createData()
    checked = sorted(set(range(0, N, stride)) | ({N - 1} if N else set()))
    for i in checked:
        if not (np.isfinite(theta[i]).all() and np.isfinite(q_base[i]).all()):
            continue
        pin.forwardKinematics(robot.model, data, robot.configuration(theta[i], q_base[i]))
        d, name = model.min_distance(data)
        if name:
            dist[i], pair[i] = d, index[name]
    return CollisionSeries(dist, pair, names, stride)
