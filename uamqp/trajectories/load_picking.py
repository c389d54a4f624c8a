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

    1. Forward: Eq. 13 from ``start`` to ``grasp_point = start + displacement`` over
       [0, T_forward].
    2. Rest at the grasp point until ``t_rest_end``; the load is grasped at ``t_grasp``.
    3. Return along the same segment with path speed (along u, the unit vector from the grasp
       point to the start) built from three Eq. 13 ramps r of length t_a (Sec. 7.2: superposed
       Eq. 13 profiles, accelerations continuous):

           w(t) = v1 r(t - t_re) + (v2 - v1) r(t - t_cf) - v2 r(t - (t_fe - t_a)),

       (t_re, t_cf, t_fe) = (t_rest_end, t_contact_free, t_fast_end) = (2, 7, 12) s.

       v1 lifts the EE by exactly ``lift_m`` at ``t_contact_free``,
       u_z v1 (t_contact_free - t_rest_end - t_a/2) = lift_m; with lift_m = m_c g / k_S the
       contact spring of Eq. 36 is then just unloaded. v2 brings the EE back to the start
       exactly at ``t_fast_end`` = ``duration_s``.

    Attributes:
        start: (2,) initial EE position, m.
        displacement: (2,) grasp point minus start, m (dz < 0: the return must lift the load).
        T_forward: forward duration, s (>= 2 t_a). t_rest_end: end of the rest, s.
        t_grasp: grasp instant, s (in [T_forward, t_rest_end]).
        t_contact_free: the load leaves the support, s. t_fast_end: back at the start, s.
        t_a: ramp length (Eq. 13 acceleration interval), s.
        lift_m: EE rise at t_contact_free, m; pass m_c g / k_S of the payload.
        grasp_point: (2,) m. return_direction: (2,) u. v1, v2: return path speeds, m/s.
    """

    start: Any
    displacement: Any = (0.08, -0.12)
    T_forward: float = 1.5
    t_rest_end: float = 2.0
    t_grasp: float = 1.6
    t_contact_free: float = 7.0
    t_fast_end: float = 12.0
    t_a: float = 0.4
    # Paper payload: m_c g / k_S = 0.2 kg * 9.81 m/s^2 / 200 N/m. Callers should pass the
    # value of their own Payload (mass, stiffness, gravity).
    lift_m: float = 0.2 * 9.81 / 200.0
    grasp_point: np.ndarray = field(init=False)
    return_direction: np.ndarray = field(init=False)
    v1: float = field(init=False)
    v2: float = field(init=False)
    _c: tuple[float, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pre = "load_picking"
        start = vec2(f"{pre}.start", self.start)
        d = vec2(f"{pre}.displacement", self.displacement)
        length = math.hypot(float(d[0]), float(d[1]))
        if not d[1] < 0.0:
            raise ParameterError(
                f"{pre}.displacement", tuple(d), "dz < 0 (the return leg must lift the load)"
            )
        T_f, t_a = check_trapezoid(self.T_forward, self.t_a, f"{pre}.T_forward", f"{pre}.t_a")
        t_re = real(f"{pre}.t_rest_end", self.t_rest_end)
        t_g = real(f"{pre}.t_grasp", self.t_grasp)
        t_cf = real(f"{pre}.t_contact_free", self.t_contact_free)
        t_fe = real(f"{pre}.t_fast_end", self.t_fast_end)
        if t_re < T_f:
            raise ParameterError(f"{pre}.t_rest_end", t_re, f">= T_forward = {T_f} s")
        if not T_f <= t_g <= t_re:
            raise ParameterError(
                f"{pre}.t_grasp",
                t_g,
                f"in [T_forward, t_rest_end] = [{T_f}, {t_re}] s (EE at rest)",
            )
        if t_cf < t_re + t_a:
            raise ParameterError(
                f"{pre}.t_contact_free", t_cf, f">= t_rest_end + t_a = {t_re + t_a} s"
            )
        if t_fe < t_cf + 2.0 * t_a:
            raise ParameterError(
                f"{pre}.t_fast_end", t_fe, f">= t_contact_free + 2 t_a = {t_cf + 2.0 * t_a} s"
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
            ("displacement", d),
            ("T_forward", T_f),
            ("t_rest_end", t_re),
            ("t_grasp", t_g),
            ("t_contact_free", t_cf),
            ("t_fast_end", t_fe),
            ("t_a", t_a),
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
    def grasp_time_s(self) -> float:
        """t_grasp, s."""
        return self.t_grasp

    @property
    def duration_s(self) -> float:
        """t_fast_end, s."""
        return self.t_fast_end

    @property
    def end_point(self) -> np.ndarray:
        """The start: the load is carried back to the initial EE position."""
        return self.start

    def _ramp_starts(self) -> tuple[float, float, float]:
        return self.t_rest_end, self.t_contact_free, self.t_fast_end - self.t_a

    def _eval(self, t: float) -> State6:
        sx, sz, dx, dz, k1, k2, k3 = self._c
        t_a = self.t_a
        if t < self.t_rest_end:  # forward (Eq. 13) and rest: f = sigma(t)
            f, df, ddf = trapezoid(t, self.T_forward, 1.0, t_a)
        else:  # return: f = 1 - L(t) / |d|, L = path length travelled back
            t1, t2, t3 = self._ramp_starts()
            i1, r1, d1 = ramp(t - t1, t_a)
            i2, r2, d2 = ramp(t - t2, t_a)
            i3, r3, d3 = ramp(t - t3, t_a)
            f = 1.0 - (k1 * i1 + k2 * i2 + k3 * i3)
            df = -(k1 * r1 + k2 * r2 + k3 * r3)
            ddf = -(k1 * d1 + k2 * d2 + k3 * d3)
        return sx + dx * f, sz + dz * f, dx * df, dz * df, dx * ddf, dz * ddf

    def _eval_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k = self._c[4:]
        f, df, ddf = trapezoid_many(t, self.T_forward, 1.0, self.t_a)
        for kj, tj in zip(k, self._ramp_starts(), strict=True):
            i, r, dr = ramp_many(t - tj, self.t_a)
            f = f - kj * i
            df = df - kj * r
            ddf = ddf - kj * dr
        return segment_many(self.start, self.displacement, f, df, ddf)
