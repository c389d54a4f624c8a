"""End-effector reference trajectories in the x-z plane (z up): the common interface.

A :class:`Trajectory` maps a time t (s) to the desired end-effector position (m), velocity
(m/s) and acceleration (m/s^2). Before t = 0 it holds its start point, after ``duration_s``
its final point, both at rest. :meth:`Trajectory.sample` is meant for one call per 1 ms
control step (plain float maths, three small arrays; :meth:`Trajectory.state6` the same
six floats without arrays); :meth:`Trajectory.sample_many`
evaluates a whole time grid with numpy.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamqp.errors import ParameterError

# (px, pz, vx, vz, ax, az) in m, m/s, m/s^2.
State6 = tuple[float, float, float, float, float, float]


def vec2(field: str, value: Any) -> np.ndarray:
    """``value`` as a read-only finite float array of shape (2,)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise ParameterError(field, value, "a finite 2-vector (x, z)") from e
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ParameterError(field, value, "a finite 2-vector (x, z)")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class TrajectorySample:
    """Desired end-effector state at one instant.

    Attributes:
        p: (2,) position (x, z), m.
        v: (2,) velocity, m/s.
        a: (2,) acceleration, m/s^2.
    """

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


class Trajectory(ABC):
    """Abstract end-effector trajectory over [0, ``duration_s``].

    Subclasses provide ``start`` (the (2,) initial EE position, m), ``duration_s``,
    ``end_point`` and the two evaluators :meth:`_eval` (scalar, 0 < t < duration) and
    :meth:`_eval_many` (arrays); the base class handles the holds outside [0, duration].
    """

    start: np.ndarray
    duration_s: float  # duration of the motion, s (a field or a property of the subclass)

    @property
    @abstractmethod
    def end_point(self) -> np.ndarray:
        """(2,) position held after ``duration_s``, m."""

    @abstractmethod
    def _eval(self, t: float) -> State6:
        """(px, pz, vx, vz, ax, az) at 0 < t < duration_s, plain floats."""

    @abstractmethod
    def _eval_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, V, A), each (N, 2), at the times ``t`` (N,); holds are applied by the caller."""

    def state6(self, t: float) -> State6:
        """(px, pz, vx, vz, ax, az) at time t (s) as plain floats (m, m/s, m/s^2), the holds
        outside [0, duration_s] included: :meth:`sample` without its arrays (the 1 ms path
        of :class:`~uamqp.trajectories.spatial.SpatialTrajectory`).

        Raises:
            ParameterError: if t is NaN.
        """
        t = float(t)
        if t <= 0.0:
            if math.isnan(t):
                raise ParameterError("t", t, "a time in s (not NaN)")
            px, pz = self.start.tolist()
            return px, pz, 0.0, 0.0, 0.0, 0.0
        if t >= self.duration_s:
            px, pz = self.end_point.tolist()
            return px, pz, 0.0, 0.0, 0.0, 0.0
        if math.isnan(t):  # NaN fails both comparisons above
            raise ParameterError("t", t, "a time in s (not NaN)")
        return self._eval(t)

    def sample(self, t: float) -> TrajectorySample:
        """Desired EE position (m), velocity (m/s) and acceleration (m/s^2) at time t (s).

        Raises:
            ParameterError: if t is NaN.
        """
        px, pz, vx, vz, ax, az = self.state6(t)
        return TrajectorySample(np.array((px, pz)), np.array((vx, vz)), np.array((ax, az)))

    def sample_many(self, ts: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`sample` on a 1-D array of times ``ts`` (N,), s.

        Returns:
            (P, V, A): positions (N, 2) m, velocities (N, 2) m/s, accelerations (N, 2) m/s^2.

        Raises:
            ParameterError: if ``ts`` is not 1-D or contains NaN.
        """
        t = np.atleast_1d(np.asarray(ts, dtype=float))
        if t.ndim != 1:
            raise ParameterError("ts", t.shape, "a 1-D array of times in s")
        if np.isnan(t).any():
            raise ParameterError("ts", "NaN", "times in s (no NaN)")
        P, V, A = self._eval_many(t)
        before = t <= 0.0
        after = t >= self.duration_s
        P[before] = self.start
        P[after] = self.end_point
        rest = before | after
        V[rest] = 0.0
        A[rest] = 0.0
        return P, V, A


def segment_many(
    start: np.ndarray, d: np.ndarray, f: np.ndarray, df: np.ndarray, ddf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, V, A) of p = start + d f(t) on a grid, from f, f' (1/s) and f'' (1/s^2), each (N,)."""
    return start + np.outer(f, d), np.outer(df, d), np.outer(ddf, d)
