"""Line task of the paper (Sec. 3, task 1): out along a segment and back, Eq. 13 each way."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamqp.trajectories.base import State6, Trajectory, segment_many, vec2
from uamqp.trajectories.profiles import check_trapezoid, trapezoid, trapezoid_many


@dataclass(frozen=True, eq=False)
class LineTrajectory(Trajectory):
    """start -> start + displacement over [0, T_half], then back over [T_half, 2 T_half].

    Each leg follows Eq. 13 with v_max = ds_axis / (T_half - t_a) per axis, i.e. one Eq. 13
    profile along the segment; the return leg is the same profile shifted by T_half with the
    opposite sign. Paper defaults: (0.10, 0.06) m in 2 x 2.5 s with t_a = 0.4 s.

    Attributes:
        start: (2,) initial EE position, m.
        displacement: (2,) out-leg displacement (dx, dz), m.
        T_half: duration of each leg, s (>= 2 t_a).
        t_a: acceleration interval of Eq. 13, s (> 0).
    """

    start: Any
    displacement: Any = (0.10, 0.06)
    T_half: float = 2.5
    t_a: float = 0.4
    _c: tuple[float, float, float, float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", vec2("line.start", self.start))
        d = vec2("line.displacement", self.displacement)
        object.__setattr__(self, "displacement", d)
        T, t_a = check_trapezoid(self.T_half, self.t_a, "line.T_half", "line.t_a")
        object.__setattr__(self, "T_half", T)
        object.__setattr__(self, "t_a", t_a)
        object.__setattr__(
            self, "_c", (float(self.start[0]), float(self.start[1]), float(d[0]), float(d[1]))
        )

    @property
    def duration_s(self) -> float:
        """2 T_half, s."""
        return 2.0 * self.T_half

    @property
    def end_point(self) -> np.ndarray:
        """The start: the line task ends where it began."""
        return self.start

    def _eval(self, t: float) -> State6:
        T = self.T_half
        if t < T:  # out leg: f = sigma(t), Eq. 13 normalised to ds = 1
            f, df, ddf = trapezoid(t, T, 1.0, self.t_a)
        else:  # return leg: f = 1 - sigma(t - T)
            s, v, a = trapezoid(t - T, T, 1.0, self.t_a)
            f, df, ddf = 1.0 - s, -v, -a
        sx, sz, dx, dz = self._c
        return sx + dx * f, sz + dz * f, dx * df, dz * df, dx * ddf, dz * ddf

    def _eval_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.T_half
        s1, v1, a1 = trapezoid_many(t, T, 1.0, self.t_a)
        s2, v2, a2 = trapezoid_many(t - T, T, 1.0, self.t_a)
        return segment_many(self.start, self.displacement, s1 - s2, v1 - v2, a1 - a2)
