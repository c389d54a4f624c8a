"""Tasks of the QP step: each supplies rows ``(A, b)`` over the joint velocities dq (rad/s).

This is the readable numpy form of the planar rows; :class:`~uamqp.qp.controller.QpMethod`
reads the same rows from the generalized Jacobian's float rows every step for speed, and
tests/test_qp.py checks that the two agree (``test_planar_rows_equal_the_numpy_reference``).

A task enters the QP as a row with slacks (uamqp.qp.formulation); :func:`add_least_squares`
is the objective form ``w |A dq - b|^2`` of a soft row, kept for callers that want it. All
rows are read from the one per-step
:class:`~uamqp.ik.generalized_jacobian.GeneralizedJacobian` (kinematics and momentum are
computed once per state, never here).
"""

from __future__ import annotations

import numpy as np

from uamqp.ik.generalized_jacobian import GeneralizedJacobian, zero_torque_row
from uamqp.model.configuration import UamConfiguration


def tracking_rows(gj: GeneralizedJacobian, v_des: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """EE tracking J_G dq = v_e - J_b H_b^-1 [L; K] (Eqs. 25-26).

    Args:
        gj: the generalized Jacobian of this state (J_G (2, n), drift (2,) m/s).
        v_des: (2,) commanded EE velocity, m/s.

    Returns:
        (J_G (2, n) m/rad, rhs (2,) m/s); the arrays are views/new, not to be kept.
    """
    return gj.J_G, v_des - gj.drift


def reaction_torque_row(cfg: UamConfiguration, gj: GeneralizedJacobian,
                        arm_momentum_target: float) -> tuple[np.ndarray, float]:
    """Zero reaction torque f dq = b (Eqs. 29/34), units kg m^2/s.

    The residual (f dq - b) / dt is the reaction torque on the UAV over the step, N m.
    """
    return zero_torque_row(cfg, gj, arm_momentum_target)


def posture_rate(q_arm: np.ndarray, q_rest: np.ndarray, gain_per_s: float) -> np.ndarray:
    """Preferred joint velocity dq_0 = -k (q - q_rest) (Eq. 7 null-space term), rad/s."""
    return -gain_per_s * (q_arm - q_rest)


def add_least_squares(P: np.ndarray, c: np.ndarray, A: np.ndarray, b: np.ndarray | float,
                      weight: float) -> None:
    """Add ``weight |A x - b|^2`` to the objective ``1/2 x^T P x + c^T x`` in place.

    ``A`` is (m, n) or (n,) for one row: P += 2 w A^T A, c -= 2 w A^T b.
    """
    if weight == 0.0:
        return
    if A.ndim == 1:
        P += (2.0 * weight) * np.outer(A, A)
        c -= (2.0 * weight * float(b)) * A
    else:
        P += (2.0 * weight) * (A.T @ A)
        c -= (2.0 * weight) * (A.T @ b)
