"""Line task of the paper (Sec. 3, task 1): out along a segment and back, Eq. 13 each way."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamqp.trajectories.base import State6, Trajectory, segment_many, vec2
from uamqp.trajectories.profiles import check_trapezoid, trapezoid, trapezoid_many


@dataclass(frozen=True, eq=False)
class LineTrajectory(Trajectory):
    """start -> start + displacement_m over [0, T], then back over [T, 2 T], T = half_duration_s.

    Each leg follows Eq. 13 with v_max = ds_axis / (T - t_a) per axis (t_a = accel_time_s),
    i.e. one Eq. 13 profile along the segment; the return leg is the same profile shifted by
    T with the opposite sign. The paper's values are the defaults of the scenario's
    ``trajectory`` section (:class:`~uamqp.scenarios.trajectory.LineSpec`).

    Attributes:
        start: (2,) initial EE position, m.
        displacement_m: (2,) out-leg displacement_m (dx, dz), m.
        half_duration_s: duration of each leg, s (>= 2 accel_time_s).
        accel_time_s: acceleration interval of Eq. 13, s (> 0).
    """

    start: Any
    displacement_m: Any
    half_duration_s: float
    accel_time_s: float
    _c: tuple[float, float, float, float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", vec2("line.start", self.start))
        d = vec2("line.displacement_m", self.displacement_m)
        object.__setattr__(self, "displacement_m", d)
        T, t_a = check_trapezoid(self.half_duration_s, self.accel_time_s,
                                 "line.half_duration_s", "line.accel_time_s")
        object.__setattr__(self, "half_duration_s", T)
        object.__setattr__(self, "accel_time_s", t_a)
        object.__setattr__(
            self, "_c", (float(self.start[0]), float(self.start[1]), float(d[0]), float(d[1]))
        )

    @property
    def duration_s(self) -> float:
        """2 half_duration_s, s."""
        return 2.0 * self.half_duration_s

    @property
    def end_point(self) -> np.ndarray:
        """The start: the line task ends where it began."""
        return self.start

    def _eval(self, t: float) -> State6:
        T = self.half_duration_s
        if t < T:  # out leg: f = sigma(t), Eq. 13 normalised to ds = 1
            f, df, ddf = trapezoid(t, T, 1.0, self.accel_time_s)
        else:  # return leg: f = 1 - sigma(t - T)
            s, v, a = trapezoid(t - T, T, 1.0, self.accel_time_s)
            f, df, ddf = 1.0 - s, -v, -a
        sx, sz, dx, dz = self._c
        return sx + dx * f, sz + dz * f, dx * df, dz * df, dx * ddf, dz * ddf

    def _eval_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.half_duration_s
        s1, v1, a1 = trapezoid_many(t, T, 1.0, self.accel_time_s)
        s2, v2, a2 = trapezoid_many(t - T, T, 1.0, self.accel_time_s)
        return segment_many(self.start, self.displacement_m, s1 - s2, v1 - v2, a1 - a2)
