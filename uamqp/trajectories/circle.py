"""Circle task of the paper (Sec. 3, task 2): one turn from the top point, Eq. 13 in arc length."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamqp.trajectories.base import State6, Trajectory, vec2
from uamqp.trajectories.profiles import check_trapezoid, trapezoid, trapezoid_many
from uamqp.values import positive


@dataclass(frozen=True, eq=False)
class CircleTrajectory(Trajectory):
    """One full turn of a circle whose TOP point is ``start``, clockwise in the x-z view.

    The centre is c = start - (0, R), R = diameter_m / 2, and

        p = c + R (sin psi, cos psi),  psi = s / R,

    with the arc length s(t) following Eq. 13 (ds = pi diameter_m over T), so the EE first moves
    toward +x. Chain rule: v = s' (cos psi, -sin psi), a = s'' (cos psi, -sin psi)
    - (s'^2 / R) (sin psi, cos psi) (tangential plus centripetal).

    Attributes:
        start: (2,) initial EE position (top of the circle), m.
        diameter_m: circle diameter, m (> 0; paper: 0.10).
        duration_s: duration of the turn, s (>= 2 accel_time_s; paper: 5).
        accel_time_s: acceleration interval of Eq. 13, s (> 0).
    """

    start: Any
    diameter_m: float
    duration_s: float
    accel_time_s: float
    _c: tuple[float, float, float, float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", vec2("circle.start", self.start))
        diameter_m = positive("circle.diameter_m", self.diameter_m)
        T, accel_time_s = check_trapezoid(self.duration_s, self.accel_time_s,
                                          "circle.duration_s", "circle.accel_time_s")
        object.__setattr__(self, "diameter_m", diameter_m)
        object.__setattr__(self, "duration_s", T)
        object.__setattr__(self, "accel_time_s", accel_time_s)
        R = 0.5 * diameter_m
        # (cx, cz, R, total arc length)
        object.__setattr__(
            self, "_c", (float(self.start[0]), float(self.start[1]) - R, R, math.pi * diameter_m)
        )

    @property
    def radius(self) -> float:
        """R = diameter_m / 2, m."""
        return 0.5 * self.diameter_m

    @property
    def centre(self) -> np.ndarray:
        """(2,) circle centre, start - (0, R), m."""
        return np.array((self._c[0], self._c[1]))

    @property
    def end_point(self) -> np.ndarray:
        """The start: one full turn."""
        return self.start

    def _eval(self, t: float) -> State6:
        cx, cz, R, length = self._c
        s, v, a = trapezoid(t, self.duration_s, length, self.accel_time_s)  # Eq. 13, arc length
        psi = s / R
        sp, cp = math.sin(psi), math.cos(psi)
        an = v * v / R  # centripetal
        return (
            cx + R * sp,
            cz + R * cp,
            v * cp,
            -v * sp,
            a * cp - an * sp,
            -a * sp - an * cp,
        )

    def _eval_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cx, cz, R, length = self._c
        s, v, a = trapezoid_many(t, self.duration_s, length, self.accel_time_s)
        psi = s / R
        sp, cp = np.sin(psi), np.cos(psi)
        an = v * v / R
        P = np.column_stack((cx + R * sp, cz + R * cp))
        V = np.column_stack((v * cp, -v * sp))
        A = np.column_stack((a * cp - an * sp, -a * sp - an * cp))
        return P, V, A
