"""Per-state kinematics and momentum of a :class:`~uamqp.robot.model.RobotModel`, computed
once per state from Pinocchio and read by every task, method and simulator of the core.

Notation (docs/spatial.md): world frame, z up; B the UAV CoG; nb base DOF; v = (v_b, dq).

    h     = [L; K_B] = A_B v          world linear momentum and angular momentum about B (6)
    p_b   = M_bb v_b + M_bm dq        the base rows of the joint-space inertia (CRBA): the
          = J_Bb^T h                  generalised momentum conjugate to the base coordinates,
                                      J_Bb the base columns of B's frame Jacobian (Eq. 23)
    K_arm = H_arm v                   the arm's angular momentum about B (Eq. 32), world
    ee'   = J_e v                     EE twist, world-aligned, (linear; angular)

For the planar base p_b = (L_x, L_z, K_phi) -- exactly the paper's [L; K] of Eq. 23.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from uamqp import kernel
from uamqp.robot.model import RobotModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOCAL = pin.ReferenceFrame.LOCAL


def skew(a: np.ndarray) -> np.ndarray:
    """[a]x, so that skew(a) @ b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class RobotState:
    """Everything the core needs at one state (q, v); call :meth:`update` once per state.

    Attributes (after ``update``; columns of every (., nv) matrix follow v; the matrices are
    refreshed in place by ``update``, the vectors and rotations are new arrays):
        q (nq,), v (nv,): configuration and velocity.
        M_bb (nb, nb), M_bm (nb, n): the base rows of the joint-space inertia, split
            (Eq. 24), as J_Bb^T A_B (Eq. 23; equal to CRBA's rows).
        J_e (6, nv): EE Jacobian, world-aligned; J_eb, J_em: its base / arm columns (Eq. 9).
        ee (3,), R_e (3, 3): EE position (m) and orientation.
        r_B (3,), R_B (3, 3): UAV CoG position and UAV orientation.
        J_B (6, nv): Jacobian of the frame at B, world-aligned; J_Bb = J_B[:, :nb].
        com (3,): system CoG, m; total_mass_kg.
        A_B (6, nv): h = [L; K_B] = A_B v (world; angular about B).
        H_arm (6, nv): the arm's [L_arm; K_arm about B] = H_arm v (A_B minus the UAV body's).
        arm_mass_kg, arm_com (3,): mass and CoG of everything but the UAV body.
        arm_gravity_moment (3,): moment about B of the arm's weight, N m, world.
        com_gravity_moment (3,): moment about B of the whole system's weight, N m, world.
        R_root (3, 3) or None: a free-flyer root's rotation (a view of Pinocchio's data, valid
            until the next ``update``); None on a planar base.
        kernel_state: the compiled kernel's view of this state (:mod:`uamqp.kernel`), which
            computes the derived quantities of ``update`` and which the rows and the momentum
            model of this state use; None when the numpy reference runs.
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        nv, nb = robot.nv, robot.nb
        self.nb, self.n, self.nv = nb, robot.n, nv
        self.iv_arm = robot.arm_v_indices
        self.q = pin.neutral(robot.model)
        self.v = np.zeros(nv)
        self.total_mass_kg = robot.total_mass_kg
        self.uav_mass_kg = robot.uav_mass_kg
        self.arm_mass_kg = self.total_mass_kg - self.uav_mass_kg
        self.gravity_mps2 = robot.gravity_mps2
        Y = robot.model.inertias[robot.uav_joint]
        self._Y = Y.matrix()  # UAV body's spatial inertia in its joint frame
        self._uav_com_local = np.array(Y.lever)
        frame = robot.model.frames[robot.uav_frame]
        if frame.parentJoint != robot.uav_joint:
            raise ValueError("RobotState expects the frame at B on the UAV joint's body")
        self._B_local = np.array(frame.placement.translation)
        self._e_uB = self._uav_com_local - self._B_local  # UAV CoG - B, UAV joint frame
        shift = np.eye(6)
        shift[3:, :3] = -skew(self._B_local)
        self._SY = shift @ self._Y  # momentum about B (root-frame axes) per root twist
        self._ff = robot.base == "free_flyer"  # root twist = v_b: the UAV Jacobian is I6
        if not np.array_equal(robot.arm_v_indices, np.arange(nb, nv)):
            raise ValueError("RobotState expects the arm's velocity indices right after the "
                             "base (every model builder of uamqp.robot orders them so)")
        self._buffers(nb, nv)
        self.kernel_state = self._compiled_state()
        self.update(self.q)

    def _compiled_state(self):
        """The compiled kernel bound to this state's arrays (zero-copy), or None."""
        if kernel.COMPILED is None:
            return None
        self._grav = np.zeros(9)  # arm_com, arm_gravity_moment, com_gravity_moment
        return kernel.COMPILED.State(
            self.nb, self.nv, self._ff, self._SY, self._e_uB, self.total_mass_kg,
            self.uav_mass_kg, self.gravity_mps2, self.data.Ag, self.J_B, self.A_B, self._M_b,
            self.H_arm, self._com, self._r_B, self._R_u, self._grav)

    def _buffers(self, nb: int, nv: int) -> None:
        """Preallocate every per-state array and the views into them and into ``data``
        (Pinocchio's data members are views that stay valid and change in place)."""
        rb, data = self.robot, self.data
        self.J_e, self.J_B = np.zeros((6, nv)), np.zeros((6, nv))
        self.J_eb, self.J_em, self.J_Bb = self.J_e[:, :nb], self.J_e[:, nb:], self.J_B[:, :nb]
        self._J_BbT = self.J_Bb.T
        self.A_B, self.H_arm = np.zeros((6, nv)), np.zeros((6, nv))
        self._A_b, self._H_b = self.A_B[:, :nb], self.H_arm[:, :nb]
        self._M_b = np.zeros((nb, nv))  # [M_bb, M_bm] = J_Bb^T A_B (Eq. 23)
        self.M_bb, self.M_bm = self._M_b[:, :nb], self._M_b[:, nb:]
        self._T = np.eye(6)  # [[I, 0], [[r_G - r_B]x, I]]: momentum about G -> about B
        self._R6 = np.zeros((6, 6))  # diag(R_u, R_u), R_u the UAV joint's rotation
        self._R6a, self._R6b = self._R6[:3, :3], self._R6[3:, 3:]
        self._U = np.zeros((6, nb))  # the UAV body's own momentum matrix
        self._com = data.com[0]
        oMe, oMB, oMu = data.oMf[rb.ee_frame], data.oMf[rb.uav_frame], data.oMi[rb.uav_joint]
        self._ee, self._R_e = oMe.translation, oMe.rotation
        self._r_B, self._R_B = oMB.translation, oMB.rotation
        self._R_u = oMu.rotation
        # the free-flyer root's rotation (the UAV joint is the root; None on a planar base)
        root = self.model.jointPlacements[1]
        plain = np.array_equal(root.rotation, np.eye(3)) and not root.translation.any()
        self.R_root = self._R_u if (self._ff and rb.uav_joint == 1 and plain) else None

    def update(self, q: np.ndarray, v: np.ndarray | None = None) -> RobotState:
        """Recompute every attribute at ``q`` (and store ``v`` if given).

        Pinocchio calls: computeCentroidalMap (kinematics, joint Jacobians, the CoG and
        A_G) and the two frame Jacobians (which also place their frames). The base rows of
        the inertia follow from them, [M_bb, M_bm] = J_Bb^T A_B (Eq. 23: p_b = J_Bb^T h for
        every v), so no CRBA. The (6, nv) and (nb, .) matrices (J_e, J_B, A_B, H_arm, M_bb,
        M_bm and their column views) are preallocated and refreshed in place: copy one to
        keep it past the next ``update``; the small vectors and rotations (ee, R_e, r_B,
        R_B, com, arm_com, the weight moments) are new arrays at every update.
        """
        self.q = q = np.array(q, dtype=float)
        if v is not None:
            self.v = np.array(v, dtype=float)
        Ag = self.compute_kinematics(q)
        self.com, self.ee, self.R_e = self._com.copy(), self._ee.copy(), self._R_e.copy()
        self.r_B, self.R_B = self._r_B.copy(), self._R_B.copy()
        if self.kernel_state is not None:  # the same equations, compiled (uamqp.kernel)
            self.kernel_state.update(self.uav_joint_jacobian())
            g = self._grav.copy()
            self.arm_com, self.arm_gravity_moment, self.com_gravity_moment = g[:3], g[3:6], g[6:]
            return self
        c0, c1, c2 = self.com.tolist()
        b0, b1, b2 = self.r_B.tolist()
        d0, d1, d2 = c0 - b0, c1 - b1, c2 - b2
        T = self._T  # K_B = K_G + (r_G - r_B) x L
        T[3, 1], T[3, 2], T[4, 0], T[4, 2], T[5, 0], T[5, 1] = -d2, d1, d2, -d0, -d1, d0
        np.dot(T, Ag, out=self.A_B)
        np.dot(self._J_BbT, self.A_B, out=self._M_b)  # [M_bb, M_bm] (Eqs. 23-24)
        self.H_arm[...] = self.A_B
        np.subtract(self._A_b, self._uav_momentum_matrix(), out=self._H_b)
        self._gravity(d0, d1, d2, b0, b1, b2)
        return self

    def compute_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's calls of :meth:`update` alone, at ``q`` (nq,) float64: the centroidal
        map (kinematics, joint Jacobians, CoG, A_G) and the two frame Jacobians, written into
        ``data``, ``J_e`` and ``J_B``; returns A_G (a view of ``data``). Nothing derived is
        refreshed and ``self.q`` is not set: the planner's compiled whole step
        (``kernel.COMPILED.PlanLoop``) derives the rest itself."""
        model, data, rb = self.model, self.data, self.robot
        Ag = pin.computeCentroidalMap(model, data, q)
        self.J_e[...] = pin.getFrameJacobian(model, data, rb.ee_frame, _LWA)
        self.J_B[...] = pin.getFrameJacobian(model, data, rb.uav_frame, _LWA)
        return Ag

    def uav_joint_jacobian(self) -> np.ndarray | None:
        """The UAV joint's LOCAL Jacobian (6, nv) at the last computed kinematics on a base
        that is not a free flyer (a new array); None on a free flyer (it is I6 there)."""
        if self._ff:
            return None
        return pin.getJointJacobian(self.model, self.data, self.robot.uav_joint, _LOCAL)

    def _gravity(self, d0: float, d1: float, d2: float, b0: float, b1: float, b2: float
                 ) -> None:
        """arm_com and the two weight moments, from d = r_G - r_B and r_B: m r_G =
        m_u r_u + m_a r_arm, with r_u - r_B = R_u (c_u - B) on the UAV body."""
        m, mu, ma = self.total_mass_kg, self.uav_mass_kg, self.arm_mass_kg
        a0 = a1 = a2 = 0.0
        if ma > 0:
            e0, e1, e2 = (self._R_u @ self._e_uB).tolist()
            a0, a1, a2 = (m * d0 - mu * e0) / ma, (m * d1 - mu * e1) / ma, (m * d2 - mu * e2) / ma
        self.arm_com = np.array((b0 + a0, b1 + a1, b2 + a2))
        wa, wm = ma * self.gravity_mps2, m * self.gravity_mps2
        # (r - r_B) x (0, 0, -w) of the arm's and of the whole system's weight
        self.arm_gravity_moment = np.array((-a1 * wa, a0 * wa, 0.0))
        self.com_gravity_moment = np.array((-d1 * wm, d0 * wm, 0.0))

    @property
    def uav_com(self) -> np.ndarray:
        """(3,) the UAV body's CoG, m, world."""
        return self.r_B + self._R_u @ self._e_uB

    def _uav_momentum_matrix(self) -> np.ndarray:
        """(6, nb): the UAV body's own [L; K about B] = A_uav v, world frame. Only the base
        columns are non-zero (the UAV body moves with the base joints alone)."""
        R6 = self._R6
        self._R6a[...] = self._R_u
        self._R6b[...] = self._R_u
        if self._ff:
            return np.dot(R6, self._SY, out=self._U)
        J = self.uav_joint_jacobian()
        return np.dot(R6, self._SY @ J[:, : self.nb], out=self._U)

    # -- derived quantities (allocate; not for the 1 ms path of a specialised method) --------
    @property
    def M(self) -> np.ndarray:
        """(nv, nv) the whole joint-space inertia at ``q`` (symmetric; recomputed)."""
        U = np.triu(pin.crba(self.model, self.robot.model.createData(), self.q))
        return U + np.triu(U, 1).T

    def momentum(self) -> np.ndarray:
        """h = [L; K_B] of the stored velocity (kg m/s, kg m^2/s), world."""
        return self.A_B @ self.v

    def base_momentum(self, h: np.ndarray) -> np.ndarray:
        """p_b = J_Bb^T h: the generalised base momentum of a world momentum ``h`` (Eq. 23)."""
        return self.J_Bb.T @ h

    def arm_momentum(self) -> np.ndarray:
        """The arm's [L_arm; K_arm about B] of the stored velocity, world."""
        return self.H_arm @ self.v

    def base_twist(self) -> np.ndarray:
        """(v_B, omega) of the UAV at B, world-aligned, of the stored velocity."""
        return self.J_B @ self.v
