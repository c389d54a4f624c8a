"""The generalized Jacobian with external forces (Sec. 5, Eqs. 23-26) and its trolley special
case (Sec. 4, Eqs. 14-17), from a :class:`~uamqp.model.UamConfiguration`."""

from __future__ import annotations

import math

import numpy as np

from uamqp.model.configuration import UamConfiguration


class GeneralizedJacobian:
    """J_G and the momentum drift term of one state (Eq. 25).

        ee' = J_G q_m' + J_b H_b^-1 [L; K],       J_G = J_m - J_b H_b^-1 H_m        # Eq. 25
        q_b' = H_b^-1 ([L; K] - H_m q_m')                                           # Eq. 23-24

    with [L; K] the system momentum (K about the UAV CoG), H_b = H[:, :3], H_m = H[:, 3:],
    J_b = J_ee[:, :3], J_m = J_ee[:, 3:]. Arrays are reused between calls.

    The algebra runs on plain Python floats (a 3x3 solve by cofactors is ~20x cheaper than
    ``np.linalg.solve`` at this size); the arrays ``J_G``, ``X``, ``base_free`` and ``drift``
    are filled in place from those floats when first read after an :meth:`update`. The float
    rows stay available to the exact methods as ``J_G_rows``, ``X_rows``, ``base_free_list``
    and ``drift_list``.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self._J_G = np.zeros((2, n))
        self._X = np.zeros((3, n))  # H_b^-1 H_m
        self._base_free = np.zeros(3)  # H_b^-1 [L; K]
        self._drift = np.zeros(2)  # J_b H_b^-1 [L; K]
        self._stale = False
        zero = [0.0] * n
        self.J_G_rows: list[list[float]] = [zero[:], zero[:]]
        self.X_rows: list[list[float]] = [zero[:], zero[:], zero[:]]
        self.base_free_list: list[float] = [0.0, 0.0, 0.0]
        self.drift_list: list[float] = [0.0, 0.0]

    def _fill(self) -> None:
        self._J_G[0] = self.J_G_rows[0]
        self._J_G[1] = self.J_G_rows[1]
        X = self._X
        X[0], X[1], X[2] = self.X_rows
        self._base_free[:] = self.base_free_list
        self._drift[:] = self.drift_list
        self._stale = False

    @property
    def J_G(self) -> np.ndarray:
        """(2, n) generalized Jacobian (Eq. 25)."""
        if self._stale:
            self._fill()
        return self._J_G

    @property
    def X(self) -> np.ndarray:
        """(3, n) H_b^-1 H_m."""
        if self._stale:
            self._fill()
        return self._X

    @property
    def base_free(self) -> np.ndarray:
        """(3,) H_b^-1 [L; K]."""
        if self._stale:
            self._fill()
        return self._base_free

    @property
    def drift(self) -> np.ndarray:
        """(2,) J_b H_b^-1 [L; K] (Eq. 25)."""
        if self._stale:
            self._fill()
        return self._drift

    def update(self, cfg: UamConfiguration, momentum: np.ndarray) -> GeneralizedJacobian:
        n = self.n
        H0, H1, H2 = cfg.H.tolist()
        J0, J1 = cfg.J_ee.tolist()
        h0, h1, h2 = momentum.tolist()
        a, b, c = H0[0], H0[1], H0[2]
        d, e, f = H1[0], H1[1], H1[2]
        g, hh, i = H2[0], H2[1], H2[2]
        # H_b^-1 = adj(H_b) / det(H_b), by cofactors.
        A_ = e * i - f * hh
        B_ = f * g - d * i
        C_ = d * hh - e * g
        det = a * A_ + b * B_ + c * C_
        if not (det != 0.0 and math.isfinite(det)):
            self._update_lapack(cfg, momentum)  # raises LinAlgError like before if singular
            return self
        r = 1.0 / det
        i00, i01, i02 = A_ * r, (c * hh - b * i) * r, (b * f - c * e) * r
        i10, i11, i12 = B_ * r, (a * i - c * g) * r, (c * d - a * f) * r
        i20, i21, i22 = C_ * r, (b * g - a * hh) * r, (a * e - b * d) * r
        jb00, jb01, jb02 = J0[0], J0[1], J0[2]
        jb10, jb11, jb12 = J1[0], J1[1], J1[2]
        X0, X1, X2 = self.X_rows
        G0, G1 = self.J_G_rows
        for j in range(n):
            m0, m1, m2 = H0[3 + j], H1[3 + j], H2[3 + j]
            x0 = i00 * m0 + i01 * m1 + i02 * m2
            x1 = i10 * m0 + i11 * m1 + i12 * m2
            x2 = i20 * m0 + i21 * m1 + i22 * m2
            X0[j], X1[j], X2[j] = x0, x1, x2
            G0[j] = J0[3 + j] - (jb00 * x0 + jb01 * x1 + jb02 * x2)  # Eq. 25
            G1[j] = J1[3 + j] - (jb10 * x0 + jb11 * x1 + jb12 * x2)
        bf0 = i00 * h0 + i01 * h1 + i02 * h2
        bf1 = i10 * h0 + i11 * h1 + i12 * h2
        bf2 = i20 * h0 + i21 * h1 + i22 * h2
        self.base_free_list = [bf0, bf1, bf2]
        self.drift_list = [jb00 * bf0 + jb01 * bf1 + jb02 * bf2,  # Eq. 25
                           jb10 * bf0 + jb11 * bf1 + jb12 * bf2]
        self._stale = True
        return self

    def _update_lapack(self, cfg: UamConfiguration, momentum: np.ndarray) -> None:
        """The same quantities with ``np.linalg.solve`` (fallback for a degenerate H_b)."""
        H = cfg.H
        rhs = np.empty((3, self.n + 1))
        rhs[:, : self.n] = H[:, 3:]
        rhs[:, self.n] = momentum
        sol = np.linalg.solve(H[:, :3], rhs)
        Jb = cfg.J_ee[:, :3]
        self._X[:] = sol[:, : self.n]
        self._base_free[:] = sol[:, self.n]
        self._J_G[:] = cfg.J_ee[:, 3:] - Jb @ self._X
        self._drift[:] = Jb @ self._base_free
        self._stale = False
        self.X_rows = self._X.tolist()
        self.J_G_rows = self._J_G.tolist()
        self.base_free_list = self._base_free.tolist()
        self.drift_list = self._drift.tolist()

    def base_rate(self, dq: np.ndarray) -> np.ndarray:
        """q_b' = H_b^-1 ([L; K] - H_m q_m') (Eqs. 23-24)."""
        return self.base_free - self.X @ dq

    def base_rate_list(self, dq: list[float]) -> np.ndarray:
        """:meth:`base_rate` from a list of joint rates, on the float rows."""
        out = []
        for bf, row in zip(self.base_free_list, self.X_rows):
            s = 0.0
            for xj, dj in zip(row, dq):
                s += xj * dj
            out.append(bf - s)
        return np.array(out)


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


def zero_torque_row_list(cfg: UamConfiguration, gj: GeneralizedJacobian,
                         arm_momentum_target: float) -> tuple[list[float], float]:
    """:func:`zero_torque_row` on the float rows of ``gj`` (same algebra, no arrays)."""
    hrow = cfg.H_arm[2].tolist()
    h0, h1, h2 = hrow[0], hrow[1], hrow[2]
    X0, X1, X2 = gj.X_rows
    f = [hrow[3 + j] - (h0 * X0[j] + h1 * X1[j] + h2 * X2[j]) for j in range(gj.n)]
    bf = gj.base_free_list
    b = arm_momentum_target - (h0 * bf[0] + h1 * bf[1] + h2 * bf[2])
    return f, b
