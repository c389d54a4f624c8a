"""Joint limits of the QP step as separate, pink-style objects. Every limit here is
diagonal in dq, so each gives a box ``lower <= dq <= upper`` (rad/s);
:meth:`compute_qp_inequalities` returns the same as pink's ``(G, h)`` with ``G dq <= h``.
The box both QPs use is :class:`uamqp.qp.viability.ViabilityBounds` (position, velocity and
acceleration jointly viable, never dropped); :func:`combine_bounds` is its readable numpy
reference (tests/test_qp.py checks they agree).
"""

from __future__ import annotations

import numpy as np

from uamqp.errors import ParameterError
from uamqp.qp.viability import ROUND_TOL, ViabilityBounds


def _as_inequalities(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = lower.size
    G = np.vstack([np.eye(n), -np.eye(n)])
    return G, np.concatenate([upper, -lower])


class PositionLimit:
    """q_min + margin <= q + dq dt <= q_max - margin, approached like pink's
    ConfigurationLimit: dq <= gain (q_max - margin - q) / dt and
    dq >= gain (q_min + margin - q) / dt, gain in (0, 1] (the joint uses at most ``gain`` of
    its remaining range per step, so it slows down geometrically near the limit).

    Args:
        q_min, q_max: (n,) joint limits, rad; margin: rad; gain: dimensionless.
    Raises:
        ParameterError: q_min > q_max, margin negative or leaving no range, gain out of (0, 1].
    """

    def __init__(self, q_min: np.ndarray, q_max: np.ndarray, margin: float, gain: float) -> None:
        q_min = np.asarray(q_min, dtype=float)
        q_max = np.asarray(q_max, dtype=float)
        for i in range(q_min.size):
            if not (np.isfinite(q_min[i]) and np.isfinite(q_max[i])) or q_min[i] > q_max[i]:
                raise ParameterError(f"links[{i}].q_min_rad", float(q_min[i]),
                                     f"a finite angle <= q_max_rad = {float(q_max[i])!r}")
        if not (np.isfinite(margin) and margin >= 0):
            raise ParameterError("method.options.position_margin_rad", margin, "a number >= 0")
        width = float(np.min(q_max - q_min))
        if 2 * margin >= width:
            raise ParameterError("method.options.position_margin_rad", margin,
                                 f"< half the narrowest joint range ({width / 2:g} rad)")
        if not (np.isfinite(gain) and 0 < gain <= 1):
            raise ParameterError("method.options.position_gain", gain, "a number in (0, 1]")
        self.q_min, self.q_max = q_min, q_max
        self.lo = q_min + margin
        self.hi = q_max - margin
        self.gain = gain

    def bounds(self, q_arm: np.ndarray, dt: float, lower: np.ndarray, upper: np.ndarray
               ) -> None:
        """Write the box into ``lower``/``upper`` (n,), rad/s."""
        k = self.gain / dt
        np.multiply(self.lo - q_arm, k, out=lower)
        np.multiply(self.hi - q_arm, k, out=upper)

    def compute_qp_inequalities(self, q_arm: np.ndarray, dt: float
                                ) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.empty(q_arm.size), np.empty(q_arm.size)
        self.bounds(q_arm, dt, lo, hi)
        return _as_inequalities(lo, hi)

    def violation(self, q_next: np.ndarray) -> float:
        """Largest excess of ``q_next`` over [q_min, q_max] (no margin), rad; 0 if inside."""
        return float(max(0.0, np.max(q_next - self.q_max), np.max(self.q_min - q_next)))


class VelocityLimit:
    """|dq| <= dq_max (rad/s), per joint."""

    def __init__(self, dq_max: np.ndarray) -> None:
        dq_max = np.asarray(dq_max, dtype=float)
        for i, v in enumerate(dq_max):
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f"links[{i}].dq_max_rad_s", float(v), "a number > 0")
        self.dq_max = dq_max

    def compute_qp_inequalities(self) -> tuple[np.ndarray, np.ndarray]:
        return _as_inequalities(-self.dq_max, self.dq_max)

    def violation(self, dq: np.ndarray) -> float:
        return float(max(0.0, np.max(np.abs(dq) - self.dq_max)))


class AccelerationLimit:
    """|dq - dq_prev| <= ddq_max dt, ddq_max in rad/s^2 (dq_prev: the last committed rates)."""

    def __init__(self, ddq_max: float) -> None:
        if not (np.isfinite(ddq_max) and ddq_max > 0):
            raise ParameterError("method.options.ddq_max_rad_s2", ddq_max, "a number > 0")
        self.ddq_max = float(ddq_max)

    def compute_qp_inequalities(self, dq_prev: np.ndarray, dt: float
                                ) -> tuple[np.ndarray, np.ndarray]:
        d = self.ddq_max * dt
        return _as_inequalities(dq_prev - d, dq_prev + d)


def braking_rates(d: np.ndarray, u: float, dt: float, gain: float) -> np.ndarray:
    """Vectorised :func:`uamqp.qp.viability.braking_rate` (rad/s) for distances d (rad)."""
    gd = gain * np.maximum(d, 0.0)
    if np.isinf(u):
        return gd / dt
    with np.errstate(invalid="ignore"):
        m = np.floor((np.sqrt(1.0 + 8.0 * gd / (u * dt)) - 1.0) / 2.0)
        v = gd / ((m + 1.0) * dt) + u * m / 2.0
    return np.where(np.isinf(gd), np.inf, v)


def combine_bounds(q_arm: np.ndarray, dt: float, limits: ViabilityBounds,
                   dq_prev: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Readable numpy reference of :meth:`ViabilityBounds.box` (docs/qp.md): writes

        max(-dq_max, dq_prev - u, -v_brake(q - lo)) <= dq <= min(dq_max, dq_prev + u,
                                                                 v_brake(hi - q))

    with u = ddq_max dt (inf without an acceleration limit) and returns whether every joint
    is viable (inside [lo, hi] with a non-empty box). Non-viable joints are not repaired
    here (the per-step code gives them a recovery box)."""
    lo, hi = np.array(limits.lo), np.array(limits.hi)
    vm, u = np.array(limits.vmax), limits.u
    up = braking_rates(hi - q_arm, u, dt, limits.gain)
    dn = -braking_rates(q_arm - lo, u, dt, limits.gain)
    np.minimum(np.minimum(vm, dq_prev + u), up, out=upper)
    np.maximum(np.maximum(-vm, dq_prev - u), dn, out=lower)
    inside = (q_arm >= lo - ROUND_TOL) & (q_arm <= hi + ROUND_TOL)
    return bool(np.all(inside) and np.all(lower <= upper + ROUND_TOL))
