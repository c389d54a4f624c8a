"""The one result type every way of solving a step returns (exact inverses and QPs alike)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class StepStatus(str, Enum):
    """Outcome of one control step.

    SOLVED: an exact inverse solved its equations; OPTIMAL: the QP solved with every
    constraint as posed; TORQUE_RELAXED / TRACKING_RELAXED: the QP fallback relaxed the
    zero-torque row, then the tracking rows (docs/qp.md); SINGULAR: the matrix to invert is
    numerically singular (dq is not usable); INSUFFICIENT_DOF: an exact method was given more
    equality rows than the arm has DOF (use a QP with soft or bounded torque); FAILED: no
    solver produced a step; RATE_LIMIT_EXCEEDED: the method's rates are its answer (exact
    methods never clip) but a joint's exceeds its velocity limit (``reason`` names the joint
    and the value; dq is usable, the robot may not follow it); DIVERGED: the rates are not
    finite or exceed a velocity limit more than :data:`DIVERGENCE_FACTOR` times (dq = 0, not
    usable: the closed-loop controller stops).
    """

    SOLVED = "solved"
    OPTIMAL = "optimal"
    TORQUE_RELAXED = "torque_relaxed"
    TRACKING_RELAXED = "tracking_relaxed"
    SINGULAR = "singular"
    INSUFFICIENT_DOF = "insufficient_dof"
    FAILED = "failed"
    RATE_LIMIT_EXCEEDED = "rate_limit_exceeded"
    DIVERGED = "diverged"

    @property
    def usable(self) -> bool:
        return self not in _UNUSABLE


_UNUSABLE = frozenset((StepStatus.SINGULAR, StepStatus.INSUFFICIENT_DOF, StepStatus.FAILED,
                       StepStatus.DIVERGED))

RATE_TOLERANCE = 1e-6
"""Relative slack on a velocity limit before a rate counts as exceeding it (a QP meets its
box to its solver's tolerance)."""

DIVERGENCE_FACTOR = 10.0
"""Rates above this many times a joint's velocity limit are a blow-up (status ``diverged``)."""


@dataclass
class StepResult:
    """Joint velocities of one step plus how they were obtained.

    Attributes:
        dq: (n,) joint velocities, rad/s.
        base_rate: (nb,) base velocity implied by the momentum model (planar (x', z', phi'),
            m/s, rad/s; free flyer: root-frame linear and angular velocity).
        status: see :class:`StepStatus`.
        tracking_residual: |J* dq - (v_task - drift)| over the EE rows, m/s (Eq. 26).
        torque_residual: |f dq - b| over the selected zero-torque rows (Eq. 34), kg m^2/s
            (= N m s; divide by dt for the mean torque, N m); NaN if the method has none.
        limit_violation: largest joint-limit violation after the step (rad or rad/s), 0 if none.
        build_time_s, solve_time_s: time to assemble the problem and to solve it, s.
        condition: condition estimate of the matrix inverted (exact methods), or NaN.
        rate_ratio: max_i |dq_i| / dq_max_i over the joints with a finite limit (> 1: the
            rates exceed a limit), NaN when no joint has one or the step was not usable.
        info: per-row residuals ``track_<row>`` and ``torque_<axis>`` (and a QP's extras).
        reason: why the step is not usable (empty when it is), one line for the user.
    """

    dq: np.ndarray
    base_rate: np.ndarray
    status: StepStatus
    tracking_residual: float = 0.0
    torque_residual: float = float("nan")
    limit_violation: float = 0.0
    build_time_s: float = 0.0
    solve_time_s: float = 0.0
    condition: float = float("nan")
    info: dict[str, float] = field(default_factory=dict)
    reason: str = ""
    rate_ratio: float = float("nan")


class RateCheck:
    """Marks a step whose rates exceed a joint's velocity limit or are not finite.

    Args:
        dq_max: (n,) velocity limits, rad/s (or m/s); a non-finite or non-positive entry
            means no limit for that joint. names: (n,) joint names, for the reason.
    """

    def __init__(self, dq_max, names) -> None:
        lim = [float(x) for x in np.asarray(dq_max, dtype=float).ravel()]
        self.names = [str(x) for x in names]
        self.dq_max = lim
        self.inverse_limits = [1.0 / x if (math.isfinite(x) and x > 0) else 0.0 for x in lim]
        """1 / dq_max_i per joint, 0 for a joint without a limit (the compiled step's copy)."""
        self._limited = any(self.inverse_limits)

    def ratio(self, dq: list[float]) -> tuple[float, int]:
        """(max_i |dq_i| / dq_max_i, its joint index), over the limited joints."""
        best, arg = 0.0, -1
        for i, (x, inv) in enumerate(zip(dq, self.inverse_limits)):
            r = abs(x) * inv
            if r > best:
                best, arg = r, i
        return best, arg

    def mark(self, res: StepResult, method: str, dq_list: list[float] | None = None
             ) -> StepResult:
        """``res`` with ``rate_ratio`` set and, on a usable step, the status
        ``rate_limit_exceeded`` (dq kept) or ``diverged`` (dq = 0) when the rates call for it
        (in place; returned for chaining). ``dq_list``: ``res.dq.tolist()`` if the caller
        has it."""
        if res.status in _UNUSABLE:
            return res
        dq = res.dq.tolist() if dq_list is None else dq_list
        if not math.isfinite(math.fsum(dq)):
            bad = next(i for i, x in enumerate(dq) if not math.isfinite(x))
            return self._diverged(res, f"{method}: the rate of joint {self.names[bad]} is "
                                  f"{dq[bad]} (not finite): the command diverged")
        if not self._limited:
            return res
        r, i = self.ratio(dq)
        res.rate_ratio = r
        if r <= 1.0 + RATE_TOLERANCE:
            return res
        what = (f"joint {self.names[i]} rate {dq[i]:.4g} rad/s exceeds its velocity limit "
                f"{self.dq_max[i]:.4g} rad/s ({r:.3g}x)")
        if r > DIVERGENCE_FACTOR:
            return self._diverged(res, f"{method}: {what}, more than {DIVERGENCE_FACTOR:g}x: "
                                  "the command diverged")
        res.status = StepStatus.RATE_LIMIT_EXCEEDED
        res.reason = (f"{method}: {what}; the method does not clip: use a QP method with "
                      "velocity limits (qp-<backend>) or a slower path")
        return res

    @staticmethod
    def _diverged(res: StepResult, reason: str) -> StepResult:
        res.info["diverged_max_abs_rate"] = float(np.max(np.abs(res.dq)))
        res.dq = np.zeros_like(res.dq)
        res.base_rate = np.zeros_like(res.base_rate)
        res.status, res.reason = StepStatus.DIVERGED, reason
        return res
