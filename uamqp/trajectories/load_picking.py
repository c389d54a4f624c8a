"""Load-picking task of the paper (Sec. 7.2): reach, rest and grasp, lift slowly, return fast."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamqp.errors import ParameterError
from uamqp.trajectories.base import State6, Trajectory, segment_many, vec2
from uamqp.trajectories.profiles import (
    check_trapezoid,
    ramp,
    ramp_many,
    trapezoid,
    trapezoid_many,
)
from uamqp.values import positive, real


@dataclass(frozen=True, eq=False)
class LoadPickingTrajectory(Trajectory):
    """Sec. 7.2 load picking along one segment, start -> grasp point -> start.

    1. Forward: Eq. 13 from ``start`` to ``grasp_point = start + displacement_m`` over
       [0, forward_duration_s].
    2. Rest at the grasp point until ``rest_until_s``; the load is grasped at ``grasp_time_s``.
    3. Return along the same segment with path speed (along u, the unit vector from the grasp
       point to the start) built from three Eq. 13 ramps r of length t_a = accel_time_s
       (Sec. 7.2: superposed Eq. 13 profiles, accelerations continuous):

           w(t) = v1 r(t - t_re) + (v2 - v1) r(t - t_cf) - v2 r(t - (t_fe - accel_time_s)),

       (t_re, t_cf, t_fe) = (rest_until_s, contact_free_s, end_s) = (2, 7, 12) s.

       v1 lifts the EE by exactly ``lift_m`` at ``contact_free_s``,
       u_z v1 (contact_free_s - rest_until_s - t_a/2) = lift_m; with lift_m = m_c g / k_S the
       contact spring of Eq. 36 is then just unloaded. v2 brings the EE back to the start
       exactly at ``end_s`` = ``duration_s``.

    Attributes:
        start: (2,) initial EE position, m.
        displacement_m: (2,) grasp point minus start, m (dz < 0: the return must lift the load).
        forward_duration_s: forward duration, s (>= 2 accel_time_s).
        rest_until_s: end of the rest, s.
        grasp_time_s: grasp instant, s (in [forward_duration_s, rest_until_s]).
        contact_free_s: the load leaves the support, s. end_s: back at the start, s.
        accel_time_s: ramp length (Eq. 13 acceleration interval), s.
        lift_m: EE rise at contact_free_s, m; pass m_c g / k_S of the payload.
        grasp_point: (2,) m. return_direction: (2,) u. v1, v2: return path speeds, m/s.
    """

    start: Any
    displacement_m: Any
    forward_duration_s: float
    rest_until_s: float
    grasp_time_s: float
    contact_free_s: float
    end_s: float
    accel_time_s: float
    lift_m: float  # m_c g / k_S of the payload (mass, stiffness, gravity)
    grasp_point: np.ndarray = field(init=False)
    return_direction: np.ndarray = field(init=False)
    v1: float = field(init=False)
    v2: float = field(init=False)
    _c: tuple[float, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pre = "load_picking"
        start = vec2(f"{pre}.start", self.start)
        d = vec2(f"{pre}.displacement_m", self.displacement_m)
        length = math.hypot(float(d[0]), float(d[1]))
        if not d[1] < 0.0:
            raise ParameterError(
                f"{pre}.displacement_m", tuple(d), "dz < 0 (the return leg must lift the load)"
            )
        T_f, t_a = check_trapezoid(self.forward_duration_s, self.accel_time_s,
                                   f"{pre}.forward_duration_s", f"{pre}.accel_time_s")
        t_re = real(f"{pre}.rest_until_s", self.rest_until_s)
        t_g = real(f"{pre}.grasp_time_s", self.grasp_time_s)
        t_cf = real(f"{pre}.contact_free_s", self.contact_free_s)
        t_fe = real(f"{pre}.end_s", self.end_s)
        if t_re < T_f:
            raise ParameterError(f"{pre}.rest_until_s", t_re, f">= forward_duration_s = {T_f} s")
        if not T_f <= t_g <= t_re:
            raise ParameterError(
                f"{pre}.grasp_time_s",
                t_g,
                f"in [forward_duration_s, rest_until_s] = [{T_f}, {t_re}] s (EE at rest)",
            )
        if t_cf < t_re + t_a:
            raise ParameterError(
                f"{pre}.contact_free_s", t_cf, f">= rest_until_s + t_a = {t_re + t_a} s"
            )
        if t_fe < t_cf + 2.0 * t_a:
            raise ParameterError(
                f"{pre}.end_s", t_fe, f">= contact_free_s + 2 t_a = {t_cf + 2.0 * t_a} s"
            )
        lift = positive(f"{pre}.lift_m", self.lift_m)
        u = -d / length
        u.flags.writeable = False
        v1 = lift / (float(u[1]) * (t_cf - t_re - 0.5 * t_a))
        v2 = (length - v1 * (t_cf - t_re)) / (t_fe - t_cf - t_a)  # total path = |d|
        if not v2 > 0.0:
            lift_max = float(u[1]) * length * (t_cf - t_re - 0.5 * t_a) / (t_cf - t_re)
            raise ParameterError(f"{pre}.lift_m", lift, f"< {lift_max:.6g} m (so that v2 > 0)")
        grasp = start + d
        grasp.flags.writeable = False
        for name, value in (
            ("start", start),
            ("displacement_m", d),
            ("forward_duration_s", T_f),
            ("rest_until_s", t_re),
            ("grasp_time_s", t_g),
            ("contact_free_s", t_cf),
            ("end_s", t_fe),
            ("accel_time_s", t_a),
            ("lift_m", lift),
            ("grasp_point", grasp),
            ("return_direction", u),
            ("v1", v1),
            ("v2", v2),
        ):
            object.__setattr__(self, name, value)
        # ramp coefficients of f(t) = 1 - L(t) / |d| on the return leg (1/s)
        k = (v1 / length, (v2 - v1) / length, -v2 / length)
        object.__setattr__(
            self, "_c", (float(start[0]), float(start[1]), float(d[0]), float(d[1])) + k
        )

    @property
    def duration_s(self) -> float:
        """end_s, s."""
        return self.end_s

    @property
    def end_point(self) -> np.ndarray:
        """The start: the load is carried back to the initial EE position."""
        return self.start

    def _ramp_starts(self) -> tuple[float, float, float]:
        return self.rest_until_s, self.contact_free_s, self.end_s - self.accel_time_s

    def _eval(self, t: float) -> State6:
        sx, sz, dx, dz, k1, k2, k3 = self._c
        accel_time_s = self.accel_time_s
        if t < self.rest_until_s:  # forward (Eq. 13) and rest: f = sigma(t)
            f, df, ddf = trapezoid(t, self.forward_duration_s, 1.0, accel_time_s)
        else:  # return: f = 1 - L(t) / |d|, L = path length travelled back
            t1, t2, t3 = self._ramp_starts()
            i1, r1, d1 = ramp(t - t1, accel_time_s)
            i2, r2, d2 = ramp(t - t2, accel_time_s)
            i3, r3, d3 = ramp(t - t3, accel_time_s)
            f = 1.0 - (k1 * i1 + k2 * i2 + k3 * i3)
            df = -(k1 * r1 + k2 * r2 + k3 * r3)
            ddf = -(k1 * d1 + k2 * d2 + k3 * d3)
        return sx + dx * f, sz + dz * f, dx * df, dz * df, dx * ddf, dz * ddf

    def _eval_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k = self._c[4:]
        f, df, ddf = trapezoid_many(t, self.forward_duration_s, 1.0, self.accel_time_s)
        for kj, tj in zip(k, self._ramp_starts(), strict=True):
            i, r, dr = ramp_many(t - tj, self.accel_time_s)
            f = f - kj * i
            df = df - kj * r
            ddf = ddf - kj * dr
        return segment_many(self.start, self.displacement_m, f, df, ddf)
