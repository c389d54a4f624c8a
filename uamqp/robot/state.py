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

from uamqp.robot.model import RobotModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOCAL = pin.ReferenceFrame.LOCAL


def skew(a: np.ndarray) -> np.ndarray:
    """[a]x, so that skew(a) @ b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class RobotState:
    """Everything the core needs at one state (q, v); call :meth:`update` once per state.

    Attributes (after ``update``; columns of every (., nv) matrix follow v):
        q (nq,), v (nv,): configuration and velocity.
        M_bb (nb, nb), M_bm (nb, n): the base rows of the joint-space inertia (CRBA), split
            (Eq. 24).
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
        self._B_local = np.array(robot.model.frames[robot.uav_frame].placement.translation)
        shift = np.eye(6)
        shift[3:, :3] = -skew(self._B_local)
        self._SY = shift @ self._Y  # momentum about B (root-frame axes) per root twist
        self._il = np.tril_indices(nb, -1)
        self._ff = robot.base == "free_flyer"  # root twist = v_b: the UAV Jacobian is I6
        if not np.array_equal(robot.arm_v_indices, np.arange(nb, nv)):
            raise ValueError("RobotState expects the arm's velocity indices right after the "
                             "base (every model builder of uamqp.robot orders them so)")
        self.update(self.q)

    def update(self, q: np.ndarray, v: np.ndarray | None = None) -> RobotState:
        """Recompute every attribute at ``q`` (and store ``v`` if given).

        Pinocchio calls: crba (upper triangle of M; the base rows are all the core needs),
        computeCentroidalMap (also kinematics, joint Jacobians and the CoG), two frame
        placements and Jacobians. The small products are written without temporaries where
        numpy's per-call overhead would dominate (np.cross costs ~10 us at this size).
        """
        model, data, rb = self.model, self.data, self.robot
        self.q = np.array(q, dtype=float)
        if v is not None:
            self.v = np.array(v, dtype=float)
        q = self.q
        nb = self.nb
        U = pin.crba(model, data, q)[:nb]  # upper triangle rows of the base
        Mbb = U[:, :nb].copy()
        Mbb[self._il] = Mbb.T[self._il]  # symmetric from the upper triangle
        self.M_bb = Mbb
        self.M_bm = U[:, nb:].copy()  # arm columns lie right of the base: upper triangle
        Ag = pin.computeCentroidalMap(model, data, q)
        pin.updateFramePlacement(model, data, rb.ee_frame)
        pin.updateFramePlacement(model, data, rb.uav_frame)
        self.com = c = data.com[0].copy()
        self.J_e = pin.getFrameJacobian(model, data, rb.ee_frame, _LWA)
        self.J_B = pin.getFrameJacobian(model, data, rb.uav_frame, _LWA)
        oMe = data.oMf[rb.ee_frame]
        oMB = data.oMf[rb.uav_frame]
        self.ee, self.R_e = oMe.translation.copy(), oMe.rotation.copy()
        self.r_B, self.R_B = oMB.translation.copy(), oMB.rotation.copy()
        A = Ag.copy()
        A[3:] += skew(c - self.r_B) @ Ag[:3]  # K_B = K_G + (r_G - r_B) x L
        self.A_B = A
        H = A.copy()
        H[:, :nb] -= self._uav_momentum_matrix()
        self.H_arm = H
        self.J_eb = self.J_e[:, :nb]
        self.J_em = self.J_e[:, nb:]
        self.J_Bb = self.J_B[:, :nb]
        self.uav_com = uav_com = data.oMi[rb.uav_joint].act(self._uav_com_local)
        m, mu, ma = self.total_mass_kg, self.uav_mass_kg, self.arm_mass_kg
        self.arm_com = (m * c - mu * uav_com) / ma if ma > 0 else self.r_B.copy()
        self.arm_gravity_moment = self._weight_moment(self.arm_com, ma)
        self.com_gravity_moment = self._weight_moment(c, m)
        return self

    def _weight_moment(self, point: np.ndarray, mass: float) -> np.ndarray:
        """(point - r_B) x (0, 0, -mass g), N m, world."""
        w = mass * self.gravity_mps2
        d0, d1 = float(point[0] - self.r_B[0]), float(point[1] - self.r_B[1])
        return np.array([-d1 * w, d0 * w, 0.0])

    def _uav_momentum_matrix(self) -> np.ndarray:
        """(6, nb): the UAV body's own [L; K about B] = A_uav v, world frame. Only the base
        columns are non-zero (the UAV body moves with the base joints alone)."""
        rb, data = self.robot, self.data
        if self._ff:
            hl = self._SY
        else:
            hl = self._SY @ pin.getJointJacobian(self.model, data, rb.uav_joint,
                                                 _LOCAL)[:, : self.nb]
        R = data.oMi[rb.uav_joint].rotation
        out = np.empty((6, self.nb))
        out[:3] = R @ hl[:3]
        out[3:] = R @ hl[3:]
        return out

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
