"""Joint limits of the QP step. Every limit here is diagonal in dq, so each gives a box
``lower <= dq <= upper`` (rad/s); :meth:`compute_qp_inequalities` returns the same as
pink's ``(G, h)`` with ``G dq <= h`` for callers that want rows. :func:`combine_bounds` is
the readable numpy reference of the box that :class:`~uamqp.qp.controller.QpMethod` builds
on plain floats every step (tests/test_qp.py checks they agree).
"""

from __future__ import annotations

import numpy as np

from uamqp.errors import ParameterError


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


def combine_bounds(q_arm: np.ndarray, dt: float, position: PositionLimit,
                   velocity: VelocityLimit | None, acceleration: AccelerationLimit | None,
                   dq_prev: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> int:
    """Intersect the limits into ``lower <= dq <= upper`` (written in place).

    Priorities keep the box non-empty: the position limit never asks for more than the
    speed limit (a joint pushed back from inside its margin retreats at most at dq_max); with
    an acceleration limit the speed towards a limit is also capped by the braking bound
    sqrt(2 ddq_max (q_max - margin - q)), and the acceleration limit is dropped on a joint
    where it contradicts the others.
    Returns the number of joints whose acceleration limit was dropped.
    """
    position.bounds(q_arm, dt, lower, upper)
    if velocity is not None:
        vm = velocity.dq_max
        np.minimum(upper, vm, out=upper)
        np.maximum(lower, -vm, out=lower)
        np.maximum(upper, -vm, out=upper)
        np.minimum(lower, vm, out=lower)
    np.minimum(lower, upper, out=lower)  # only possible with no speed limit: keep the box
    dropped = 0
    if acceleration is not None:
        # braking distance: a joint must be able to stop before q_max - margin at ddq_max
        a2 = 2.0 * acceleration.ddq_max
        np.minimum(upper, np.sqrt(a2 * np.maximum(position.hi - q_arm, 0.0)), out=upper)
        np.maximum(lower, -np.sqrt(a2 * np.maximum(q_arm - position.lo, 0.0)), out=lower)
        np.minimum(lower, upper, out=lower)
        d = acceleration.ddq_max * dt
        lo_a = np.maximum(lower, dq_prev - d)
        hi_a = np.minimum(upper, dq_prev + d)
        ok = lo_a <= hi_a
        dropped = int(np.count_nonzero(~ok))
        lower[ok] = lo_a[ok]
        upper[ok] = hi_a[ok]
    return dropped
