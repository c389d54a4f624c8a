"""Joint bounds that a discrete-time velocity controller can always keep (docs/qp.md).

The commanded rate dq_k of a joint is held over [t_k, t_k+1]:

    q_k+1 = q_k + dq_k dt,   |dq_k| <= dq_max,   |dq_k - dq_k-1| <= A dt   (A = ddq_max)

and q must stay in [lo, hi] = [q_min + margin, q_max - margin]. Adapted from Del Prete 2018
(IEEE RA-L, "Joint position and velocity bounds in discrete-time acceleration/torque control
of robot manipulators"): a rate is *viable* if, after it, braking at A (rates v - u, v - 2u,
..., 0 with u = A dt) stops the joint inside the range. The distance covered from q_k by the
rate v >= 0 and that braking sequence is

    S(v) = dt sum_{j >= 0} max(v - j u, 0) = dt (m + 1) (v - u m / 2),   m = floor(v / u),

continuous, piecewise linear and increasing. The largest viable rate towards hi, distance
d = hi - q_k >= 0 away, solves S(v) = g d (g in (0, 1] the ``position_gain``: braking may use
only the fraction g of the distance left):

    m = floor((sqrt(1 + 8 g d / (u dt)) - 1) / 2),   v_brake(d) = g d / ((m + 1) dt) + u m / 2.

Without an acceleration limit (u -> inf) this is v_brake = g d / dt, pink's configuration
limit. The box of step k is then

    max(-dq_max, dq_k-1 - u, -v_brake(q_k - lo))
        <= dq_k <= min(dq_max, dq_k-1 + u, v_brake(hi - q_k)).

Invariance: if dq_k-1 = v >= 0 was in the box of step k-1, the rate c = max(v - u, 0) is in
the box of step k (|c| <= dq_max, |c - v| <= u, and S(c) = S(v) - v dt <= g d_k-1 - v dt <=
g d_k), symmetrically for v < 0; so from a viable state (q in [lo, hi] and dq_prev braking
in time) every box is non-empty, forever, and no bound is ever dropped. A state that is not
viable (q outside the range, or moving too fast to stop in it) is reported as such.
"""

from __future__ import annotations

import math

import numpy as np

from uamqp import kernel
from uamqp.errors import ParameterError

ROUND_TOL = 1e-12  # rad/s: a box emptied by rounding alone is collapsed, not called empty


def braking_rate(d: float, u: float, dt: float, gain: float = 1.0) -> float:
    """Largest rate (rad/s) from which braking at ``u`` per step stops within ``gain * d``.

    Args:
        d: distance to the bound, rad (>= 0; a negative d gives 0); u: A dt, rad/s per step
        (inf: no acceleration limit); dt: step, s; gain: fraction of d usable, (0, 1].
    """
    gd = gain * d
    if not gd > 0.0:
        return 0.0
    if math.isinf(gd):
        return math.inf
    if math.isinf(u):
        return gd / dt
    m = math.floor((math.sqrt(1.0 + 8.0 * gd / (u * dt)) - 1.0) / 2.0)
    while m > 0 and dt * u * m * (m + 1) / 2.0 > gd:  # guard the floor against rounding
        m -= 1
    while dt * u * (m + 1) * (m + 2) / 2.0 <= gd:
        m += 1
    return gd / ((m + 1) * dt) + u * m / 2.0


def braking_distance(v: float, u: float, dt: float) -> float:
    """S(v) (rad): distance covered by holding v for one step and then braking at u per
    step to rest (module docstring); v of either sign (the distance is |.|)."""
    v = abs(v)
    if math.isinf(u) or math.isinf(v):
        return v * dt
    m = math.floor(v / u)
    return dt * (m + 1) * (v - u * m / 2.0)


class ViabilityBounds:
    """Position, velocity and acceleration limits of an n-joint arm as one viable box.

    Args:
        q_min, q_max: (n,) rad (or m); +-inf for unbounded (continuous) joints.
        dq_max: (n,) rad/s, > 0 (inf: none).
        dt: control step, s. margin: rad, kept inside [q_min, q_max].
        gain: position_gain in (0, 1]. ddq_max: rad/s^2 (None: no acceleration limit).
        names: joint names for messages.
    Raises:
        ParameterError: naming the offending field.
    """

    def __init__(self, q_min, q_max, dq_max, dt: float, *, margin: float = 0.0,
                 gain: float = 1.0, ddq_max: float | None = None,
                 names: tuple[str, ...] | None = None) -> None:
        q_min, q_max = np.asarray(q_min, float), np.asarray(q_max, float)
        dq_max = np.asarray(dq_max, float)
        n = q_min.size
        self.names = names or tuple(f"joint {i + 1}" for i in range(n))
        _check_limits(q_min, q_max, dq_max, margin, gain, ddq_max, self.names)
        if not (math.isfinite(dt) and dt > 0):
            raise ParameterError("ik.dt_s", dt, "a finite number > 0 (s)")
        self.n, self.dt, self.gain = n, float(dt), float(gain)
        self.q_min, self.q_max, self.dq_max = q_min, q_max, dq_max
        self.lo, self.hi = (q_min + margin).tolist(), (q_max - margin).tolist()
        self.vmax = dq_max.tolist()
        self._qmin, self._qmax = q_min.tolist(), q_max.tolist()
        self.ddq_max = ddq_max
        self.u = math.inf if ddq_max is None else float(ddq_max) * self.dt
        # beyond this distance from a bound the braking rate exceeds dq_max: no need for it
        self._far = [braking_distance(v, self.u, self.dt) / self.gain for v in self.vmax]
        self._joints = list(zip(self.lo, self.hi, self.vmax, self._far))  # per joint, box()
        self._steps = list(zip(self._qmin, self._qmax, self.vmax))  # per joint, step_violation
        # the compiled box and step_violation (uamqp.kernel; pinned by tests/test_kernel_qp.py)
        self._k = None if kernel.COMPILED is None else kernel.COMPILED.Viability(
            self.dt, self.gain, self.u, ROUND_TOL, self.lo, self.hi, self.vmax, self._far,
            self._qmin, self._qmax)

    @property
    def compiled_kernel(self):
        """The compiled box (``kernel.COMPILED.Viability``) or None (numpy reference)."""
        return self._k

    def box(self, q: list[float], dq_prev: list[float], lower: np.ndarray,
            upper: np.ndarray) -> tuple[bool, str]:
        """Write the box of this step into ``lower``/``upper`` (n,) (module docstring).

        Args:
            q: (n,) joint positions, rad; dq_prev: (n,) the rates of the previous step
                (lists, or float64 arrays); lower, upper: (n,) float64 arrays, written.
        Returns:
            (viable, reason). A joint that is not viable gets the box that keeps its
            velocity and acceleration limits and brakes towards the range as hard as they
            allow; ``reason`` names it, its position, rate and range.

        The loop below is the reference; the compiled kernel (when built) writes the same
        box of a viable state, and hands a state that is not viable (rare) to the loop,
        which writes the recovery box and words the reason.
        """
        if self._k is not None and self._k.box(q, dq_prev, lower, upper):
            return True, ""
        dt, g, u = self.dt, self.gain, self.u
        viable, reason = True, ""
        lows, highs = [], []
        for j, (lo, hi, vm, far) in enumerate(self._joints):
            qj, pj = q[j], dq_prev[j]
            d = hi - qj
            hi_b = math.inf if d >= far else braking_rate(d, u, dt, g)
            d = qj - lo
            lo_b = -math.inf if d >= far else -braking_rate(d, u, dt, g)
            # lj = max(-vm, pj - u, lo_b), hj = min(vm, pj + u, hi_b), as builtin max/min
            # compare (the first of equals kept, NaN only where max/min keep it), inlined
            lj, a = -vm, pj - u
            if a > lj:
                lj = a
            if lo_b > lj:
                lj = lo_b
            hj, a = vm, pj + u
            if a < hj:
                hj = a
            if hi_b < hj:
                hj = hi_b
            if viable and not (lo - ROUND_TOL <= qj <= hi + ROUND_TOL):
                viable, reason = False, self._why(j, qj, pj)  # outside: the box pushes back
            if lj > hj:
                if lj - hj <= ROUND_TOL:
                    lj = hj = min(max(0.5 * (lj + hj), -vm), vm)
                else:
                    if viable:
                        reason = self._why(j, qj, pj)
                    viable = False
                    lj, hj = self._recovery(qj, pj, vm, lo_b, hi_b)
            lows.append(lj)
            highs.append(hj)
        lower[:] = lows
        upper[:] = highs
        return viable, reason

    def _recovery(self, q: float, p: float, vm: float, lo_b: float, hi_b: float
                  ) -> tuple[float, float]:
        """Velocity and acceleration limits kept, rate pushed towards the position range."""
        u = self.u
        lj, hj = max(-vm, p - u), min(vm, p + u)
        if hi_b < lj:  # must go down (too high or too fast upwards): as fast as allowed
            return lj, lj
        return hj, hj  # lo_b > hj: must go up

    def _why(self, j: int, q: float, p: float) -> str:
        return (f"limits not viable: {self.names[j]} at q = {q:.6g} with rate {p:.6g} "
                f"cannot be kept in [{self.lo[j]:.6g}, {self.hi[j]:.6g}] (q_min/q_max minus "
                f"the margin) with |dq| <= {self.vmax[j]:g} and ddq_max = {self.ddq_max}; "
                "start inside the range (and at rest) or widen the limits")

    def is_viable(self, q: list[float], dq_prev: list[float]) -> bool:
        """Whether the box of the state (q, dq_prev) is non-empty on every joint."""
        lo, hi = np.empty(self.n), np.empty(self.n)
        return self.box(q, dq_prev, lo, hi)[0]

    def step_violation(self, q: list[float], dq: list[float], dq_prev: list[float]) -> float:
        """:meth:`violation` of the step q -> q + dq dt, on lists (the per-step path; the
        loop below is the reference; the compiled kernel, when built, gives the same number)."""
        if self._k is not None:
            return self._k.step_violation(q, dq, dq_prev)
        v, u, dt = 0.0, self.u, self.dt
        for qj, d, p, (lo, hi, vm) in zip(q, dq, dq_prev, self._steps):
            qn = qj + d * dt  # v = max(v, qn - hi, lo - qn, |d| - vm, |d - p| - u), inlined
            a = qn - hi
            if a > v:
                v = a
            a = lo - qn
            if a > v:
                v = a
            a = abs(d) - vm
            if a > v:
                v = a
            a = abs(d - p) - u
            if a > v:
                v = a
        return v

    def violation(self, q_next, dq, dq_prev) -> float:
        """Largest excess after a step (no margin, no gain): position (rad) over
        [q_min, q_max], rate over dq_max (rad/s), rate change over ddq_max dt (rad/s).
        Arguments (n,) arrays or lists."""
        v = 0.0
        u = self.u
        for qn, d, p, lo, hi, vm in zip(_floats(q_next), _floats(dq), _floats(dq_prev),
                                        self._qmin, self._qmax, self.vmax):
            v = max(v, qn - hi, lo - qn, abs(d) - vm, abs(d - p) - u)
        return v


def _floats(x) -> list[float]:
    return x.tolist() if isinstance(x, np.ndarray) else list(x)


def _check_limits(q_min, q_max, dq_max, margin, gain, ddq_max, names) -> None:
    n = q_min.size
    if q_max.size != n or dq_max.size != n:
        raise ParameterError("model.joint_limits", (q_min.size, q_max.size, dq_max.size),
                             "one q_min, q_max and dq_max per arm joint")
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and margin >= 0):
        raise ParameterError("method.options.position_margin_rad", margin, "a number >= 0")
    if not (isinstance(gain, (int, float)) and math.isfinite(gain) and 0 < gain <= 1):
        raise ParameterError("method.options.position_gain", gain, "a number in (0, 1]")
    if ddq_max is not None and not (math.isfinite(ddq_max) and ddq_max > 0):
        raise ParameterError("method.options.ddq_max_rad_s2", ddq_max, "null or a number > 0")
    for i in range(n):
        lo, hi = float(q_min[i]), float(q_max[i])
        if math.isnan(lo) or math.isnan(hi) or lo >= hi or lo == math.inf or hi == -math.inf:
            raise ParameterError(f"joint_limits.{names[i]}.q_min", lo,
                                 f"a position below q_max = {hi!r}")
        if not (dq_max[i] > 0):
            raise ParameterError(f"joint_limits.{names[i]}.dq_max", float(dq_max[i]),
                                 "a number > 0 (rad/s)")
        if 2 * margin >= hi - lo:
            raise ParameterError("method.options.position_margin_rad", margin,
                                 f"< half the range of {names[i]} ({(hi - lo) / 2:g})")
