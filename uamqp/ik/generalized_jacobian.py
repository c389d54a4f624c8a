"""The generalized Jacobian with external forces (Sec. 5, Eqs. 23-26) and its trolley special
case (Sec. 4, Eqs. 14-17), from a :class:`~uamqp.model.UamConfiguration`."""

from __future__ import annotations

import numpy as np

from uamqp.model.configuration import UamConfiguration


class GeneralizedJacobian:
    """J_G and the momentum drift term of one state (Eq. 25).

        ee' = J_G q_m' + J_b H_b^-1 [L; K],       J_G = J_m - J_b H_b^-1 H_m        # Eq. 25
        q_b' = H_b^-1 ([L; K] - H_m q_m')                                           # Eq. 23-24

    with [L; K] the system momentum (K about the UAV CoG), H_b = H[:, :3], H_m = H[:, 3:],
    J_b = J_ee[:, :3], J_m = J_ee[:, 3:]. Arrays are reused between calls.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.J_G = np.zeros((2, n))
        self.X = np.zeros((3, n))  # H_b^-1 H_m
        self.base_free = np.zeros(3)  # H_b^-1 [L; K]
        self.drift = np.zeros(2)  # J_b H_b^-1 [L; K]

    def update(self, cfg: UamConfiguration, momentum: np.ndarray) -> GeneralizedJacobian:
        H = cfg.H
        Hb = H[:, :3]
        rhs = np.empty((3, self.n + 1))
        rhs[:, : self.n] = H[:, 3:]
        rhs[:, self.n] = momentum
        sol = np.linalg.solve(Hb, rhs)
        self.X[:] = sol[:, : self.n]
        self.base_free[:] = sol[:, self.n]
        Jb = cfg.J_ee[:, :3]
        self.J_G[:] = cfg.J_ee[:, 3:] - Jb @ self.X  # Eq. 25
        self.drift[:] = Jb @ self.base_free  # Eq. 25
        return self

    def base_rate(self, dq: np.ndarray) -> np.ndarray:
        """q_b' = H_b^-1 ([L; K] - H_m q_m') (Eqs. 23-24)."""
        return self.base_free - self.X @ dq


def zero_torque_row(cfg: UamConfiguration, gj: GeneralizedJacobian, arm_momentum_target: float
                    ) -> tuple[np.ndarray, float]:
    """The zero-reaction-torque row f q_m' = b of the extended Jacobian (Eqs. 29-34).

    With no reaction from the UAV the arm's angular momentum about the UAV CoG evolves only
    under gravity, the load and the pole's motion (Eq. 31), so over one step it must reach
    ``arm_momentum_target`` = K_man,k-1 + (tau_B - v_B x L_man)_{k-1} dt (Eq. 33). With
    K_man = H_man,b q_b' + H_man,m q_m' (Eq. 32) and q_b' from Eq. 23-24:

        (H_man,m - H_man,b H_b^-1 H_m) q_m' = target - H_man,b H_b^-1 [L; K]     # Eq. 34

    (the paper prints "+" and H_m^T in Eq. 34; both are misprints, docs/methods.md).
    """
    h_bm = cfg.H_arm[2, :3]
    f = cfg.H_arm[2, 3:] - h_bm @ gj.X  # Eq. 34, corrected
    b = arm_momentum_target - float(h_bm @ gj.base_free)  # Eq. 34, corrected
    return f, b


def trolley_jacobian(cfg: UamConfiguration) -> tuple[np.ndarray, np.ndarray]:
    """Generalized Jacobian of the ideal trolley (Sec. 4): only x moves, with L_x = 0.

        m_T x' + H_x,m q_m' = 0 (Eq. 15)  =>  J_G = J_m + J_b,x (-H_x,m / m_T)      # Eqs. 16-17

    Returns (J_G (2, n), dx/dq_m (n,)).
    """
    H = cfg.H
    a = -H[0, 3:] / H[0, 0]  # Eq. 17 (A_i times m_T / J_b,x)
    J_G = cfg.J_ee[:, 3:] + np.outer(cfg.J_ee[:, 0], a)  # Eq. 16
    return J_G, a
