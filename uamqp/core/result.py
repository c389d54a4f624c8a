"""The one result type every way of solving a step returns (exact inverses and QPs alike)."""

from __future__ import annotations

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
    solver produced a step.
    """

    SOLVED = "solved"
    OPTIMAL = "optimal"
    TORQUE_RELAXED = "torque_relaxed"
    TRACKING_RELAXED = "tracking_relaxed"
    SINGULAR = "singular"
    INSUFFICIENT_DOF = "insufficient_dof"
    FAILED = "failed"

    @property
    def usable(self) -> bool:
        return self not in (StepStatus.SINGULAR, StepStatus.INSUFFICIENT_DOF, StepStatus.FAILED)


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
