"""The generalized Jacobian and the zero-reaction-torque rows over any base (Eqs. 23-34).

From a :class:`~uamqp.robot.state.RobotState` at q and the system momentum h = [L; K_B]
(world, angular about the UAV CoG B), with nb base DOF and n arm DOF:

    p_b   = J_Bb^T h                                   generalised base momentum   (Eq. 23)
    v_b   = M_bb^-1 (p_b - M_bm dq)                     base rate                   (Eqs. 23-24)
    X     = M_bb^-1 M_bm (nb, n),  v_free = M_bb^-1 p_b (nb,)
    S ee' = J* dq + S J_eb v_free,  J* = S (J_em - J_eb X)                            (Eq. 25)
    K_arm = H_arm,b v_b + H_arm,m dq   (world, about B)                                (Eq. 32)
    f dq  = b:  f = S_tau R_B^T (H_arm,m - H_arm,b X),
                b = S_tau R_B^T (K_target - H_arm,b v_free)                           (Eq. 34)

(Eq. 34 as corrected in docs/methods.md: "-" between the matrix terms, H_b,man on the right.)
S selects rows of the world-aligned EE twist, S_tau the UAV body axes. On the planar base
p_b = (L_x, L_z, K_phi) and the pitch row is minus the planar φ-sense row (φ axis = -y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uamqp.core.tasks import TaskSpec
from uamqp.robot.state import RobotState


def base_momentum(state: RobotState, h: np.ndarray) -> np.ndarray:
    """p_b = J_Bb^T h (nb,): the momentum conjugate to the base coordinates (Eq. 23).

    Args:
        h: (6,) [L (kg m/s); K_B (kg m^2/s)], world frame, angular about B.
    """
    return state.J_Bb.T @ h  # Eq. 23


@dataclass
class CoreRows:
    """The rows of one step (module docstring); every array is a fresh copy.

    Attributes:
        p_b (nb,): generalised base momentum. X (nb, n): M_bb^-1 M_bm.
        base_free (nb,): M_bb^-1 p_b, the base rate with the arm at rest.
        J (n_ee, n), drift (n_ee,): the selected EE rows of Eq. 25 (m/s or rad/s per rad/s).
        F (n_tau, n), k_free (n_tau,): zero-torque rows f and S_tau R_B^T H_arm,b v_free
            (kg m^2/s per rad/s, kg m^2/s); b = S_tau R_B^T K_target - k_free (Eq. 34).
        R_sel (n_tau, 3): S_tau R_B^T (world -> selected body axes).
    """

    p_b: np.ndarray
    X: np.ndarray
    base_free: np.ndarray
    J: np.ndarray
    drift: np.ndarray
    F: np.ndarray
    k_free: np.ndarray
    R_sel: np.ndarray

    def base_rate(self, dq: np.ndarray) -> np.ndarray:
        """v_b = M_bb^-1 (p_b - M_bm dq) (nb,) (Eqs. 23-24)."""
        return self.base_free - self.X @ dq

    def torque_rhs(self, k_arm_target: np.ndarray) -> np.ndarray:
        """b (n_tau,) of Eq. 34 for the world target K_arm (3,), kg m^2/s."""
        return self.R_sel @ k_arm_target - self.k_free  # Eq. 34, corrected


class RowBuilder:
    """Builds :class:`CoreRows` for one robot and task (index arrays prepared once)."""

    def __init__(self, state: RobotState, task: TaskSpec) -> None:
        self.nb, self.n = state.nb, state.n
        self.iv_arm = state.iv_arm
        self.ee_rows = task.ee_rows
        self.torque_rows = task.torque_rows

    def build(self, state: RobotState, h: np.ndarray) -> CoreRows:
        """Rows at the state's q for the system momentum ``h`` (6,) (module docstring)."""
        nb, n = self.nb, self.n
        p_b = state.J_Bb.T @ h  # Eq. 23
        sol = np.linalg.solve(state.M_bb, np.column_stack((state.M_bm, p_b)))  # Eq. 24
        X, base_free = sol[:, :n], sol[:, n]
        Je = state.J_e[self.ee_rows]
        Jeb = Je[:, :nb]
        J = Je[:, self.iv_arm] - Jeb @ X  # Eq. 25
        drift = Jeb @ base_free  # Eq. 25
        Ha = state.H_arm[3:]
        Hab = Ha[:, :nb]
        R_sel = state.R_B.T[self.torque_rows]
        F = R_sel @ (Ha[:, self.iv_arm] - Hab @ X)  # Eq. 34, corrected
        k_free = R_sel @ (Hab @ base_free)
        return CoreRows(p_b=p_b, X=X, base_free=base_free, J=J, drift=drift, F=F,
                        k_free=k_free, R_sel=R_sel)


def full_velocity(state: RobotState, base_rate: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """v (nv,) from the base rate (nb,) and the arm rates (n,)."""
    v = np.zeros(state.nv)
    v[: state.nb] = base_rate
    v[state.iv_arm] = dq
    return v
