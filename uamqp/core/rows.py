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
from scipy.linalg import lapack

from uamqp import kernel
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
    """The rows of one step (module docstring).

    Every task row is linear in v, g v, with g = [g_b, g_m] (base and arm columns): the EE
    rows S J_e, the torque rows S_tau R_B^T H_arm[3:]. Eliminating the base with
    v_b = v_free - X dq gives (g_m - g_b X) dq + g_b v_free, computed for all rows at once:
    ``A`` = [J*; f] (n_ee + n_tau, n) and ``c`` = [drift; k_free].

    Attributes:
        p_b (nb,): generalised base momentum. X (nb, n): M_bb^-1 M_bm.
        base_free (nb,): M_bb^-1 p_b, the base rate with the arm at rest.
        A, c: as above; n_ee: how many of their rows are EE rows.
        R_sel (n_tau, 3): S_tau R_B^T (world -> selected body axes).
    """

    p_b: np.ndarray
    X: np.ndarray
    base_free: np.ndarray
    A: np.ndarray
    c: np.ndarray
    n_ee: int
    R_sel: np.ndarray

    @property
    def J(self) -> np.ndarray:
        """(n_ee, n) J* = S (J_em - J_eb X), m/s or rad/s per arm rate (Eq. 25)."""
        return self.A[: self.n_ee]

    @property
    def drift(self) -> np.ndarray:
        """(n_ee,) S J_eb M_bb^-1 p_b, the EE rows' motion with the arm at rest (Eq. 25)."""
        return self.c[: self.n_ee]

    @property
    def F(self) -> np.ndarray:
        """(n_tau, n) f = S_tau R_B^T (H_arm,m - H_arm,b X), kg m^2/s per arm rate (Eq. 34)."""
        return self.A[self.n_ee:]

    @property
    def k_free(self) -> np.ndarray:
        """(n_tau,) S_tau R_B^T H_arm,b M_bb^-1 p_b, kg m^2/s (Eq. 34)."""
        return self.c[self.n_ee:]

    def base_rate(self, dq: np.ndarray) -> np.ndarray:
        """v_b = M_bb^-1 (p_b - M_bm dq) (nb,) (Eqs. 23-24)."""
        return self.base_free - self.X @ dq

    def torque_rhs(self, k_arm_target: np.ndarray) -> np.ndarray:
        """b (n_tau,) of Eq. 34 for the world target K_arm (3,), kg m^2/s."""
        return self.R_sel @ k_arm_target - self.k_free  # Eq. 34, corrected


def _rows_of(index: np.ndarray) -> slice | np.ndarray:
    """A slice for a run of consecutive indices (a view, no copy), else the index array."""
    i = [int(k) for k in index]
    if i and i == list(range(i[0], i[-1] + 1)):
        return slice(i[0], i[-1] + 1)
    return np.asarray(i, dtype=int)


class RowBuilder:
    """Builds :class:`CoreRows` for one robot, task and state: every array is preallocated
    once and refreshed in place by :meth:`build` (the returned rows are the builder's own,
    valid until the next ``build``)."""

    def __init__(self, state: RobotState, task: TaskSpec) -> None:
        nb, n = self.nb, self.n = state.nb, state.n
        self.state = state
        self.ee_rows = task.ee_rows
        self.torque_rows = task.torque_rows
        self.n_ee = n_ee = task.n_ee
        m = n_ee + len(self.torque_rows)
        self._ee_sel, self._tau_sel = _rows_of(self.ee_rows), _rows_of(self.torque_rows)
        self._G = np.zeros((m, state.nv))  # rows g v: [S J_e; S_tau R_B^T H_arm[3:]]
        self._G_ee, self._G_tau = self._G[:n_ee], self._G[n_ee:]
        self._G_b, self._G_m = self._G[:, :nb], self._G[:, nb:]
        self._tmp = np.zeros((3, state.nv))
        self._H_ang = state.H_arm[3:]
        self._W = np.zeros((nb, n + 1), order="F")  # [M_bm, p_b] -> M_bb^-1 [M_bm, p_b]
        self._Mbb = np.zeros((nb, nb), order="F")
        self._P = np.zeros((m, n + 1))
        self._R_sel = np.zeros((len(self.torque_rows), 3))
        self.rows = CoreRows(p_b=np.zeros(nb), X=self._W[:, :n], base_free=self._W[:, n],
                             A=np.zeros((m, n)), c=self._P[:, n], n_ee=n_ee,
                             R_sel=self._R_sel)
        # the compiled kernel of these rows (uamqp.kernel), writing the same arrays; or None
        self.kernel = None if state.kernel_state is None else kernel.COMPILED.Rows(
            state.kernel_state, state.J_e, [int(i) for i in self.ee_rows],
            [int(i) for i in self.torque_rows], self.rows.p_b, self._W, self.rows.A, self._P,
            self._R_sel)

    def build(self, state: RobotState, h: np.ndarray) -> CoreRows:
        """Rows at the state's q for the system momentum ``h`` (6,) (module docstring).
        The arm's columns of v follow the base's (``RobotState`` guarantees it)."""
        if state is not self.state:
            raise ValueError("RowBuilder.build: a state other than the builder's own")
        if self.kernel is not None:  # the same equations, compiled (uamqp.kernel)
            self.kernel.build(h, state.R_B)
            return self.rows
        return self.build_reference(state, h)

    def build_reference(self, state: RobotState, h: np.ndarray) -> CoreRows:
        """:meth:`build` by the numpy reference."""
        rows, W, n = self.rows, self._W, self.n
        np.dot(state.J_Bb.T, h, out=rows.p_b)  # Eq. 23
        W[:, :n] = state.M_bm
        W[:, n] = rows.p_b
        self._Mbb[...] = state.M_bb
        _, x, info = lapack.dposv(self._Mbb, W, overwrite_a=1, overwrite_b=1)  # Eq. 24
        if info != 0:  # not positive definite: LU on the original matrices
            x = np.linalg.solve(state.M_bb, np.column_stack((state.M_bm, rows.p_b)))
        if x is not W:
            W[...] = x
        self._R_sel[...] = state.R_B.T[self._tau_sel]  # S_tau R_B^T
        np.dot(self._R_sel, self._H_ang, out=self._G_tau)
        self._G_ee[...] = state.J_e[self._ee_sel]
        np.dot(self._G_b, W, out=self._P)
        np.subtract(self._G_m, self._P[:, :n], out=rows.A)  # Eq. 25, Eq. 34 corrected
        return rows


def full_velocity(state: RobotState, base_rate: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """v (nv,) from the base rate (nb,) and the arm rates (n,)."""
    v = np.zeros(state.nv)
    v[: state.nb] = base_rate
    v[state.iv_arm] = dq
    return v
