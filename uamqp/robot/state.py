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
        M (nv, nv): joint-space inertia (symmetric).
        M_bb (nb, nb), M_bm (nb, n): its base rows split (Eq. 24).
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
        self.update(self.q)

    def update(self, q: np.ndarray, v: np.ndarray | None = None) -> RobotState:
        """Recompute every attribute at ``q`` (and store ``v`` if given)."""
        model, data, rb = self.model, self.data, self.robot
        self.q = np.array(q, dtype=float)
        if v is not None:
            self.v = np.array(v, dtype=float)
        q = self.q
        nb = self.nb
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        self.M = M
        self.M_bb = M[:nb, :nb]
        self.M_bm = M[:nb][:, self.iv_arm]
        Ag = pin.computeCentroidalMap(model, data, q)  # also FK, com, joint Jacobians
        pin.updateFramePlacements(model, data)
        self.com = np.array(data.com[0])
        self.J_e = pin.computeFrameJacobian(model, data, q, rb.ee_frame, _LWA)
        self.J_B = pin.computeFrameJacobian(model, data, q, rb.uav_frame, _LWA)
        oMe = data.oMf[rb.ee_frame]
        oMB = data.oMf[rb.uav_frame]
        self.ee, self.R_e = np.array(oMe.translation), np.array(oMe.rotation)
        self.r_B, self.R_B = np.array(oMB.translation), np.array(oMB.rotation)
        A = np.array(Ag)
        A[3:] += skew(self.com - self.r_B) @ Ag[:3]  # K_B = K_G + (r_G - r_B) x L
        self.A_B = A
        self.H_arm = A - self._uav_momentum_matrix()
        self.J_eb = self.J_e[:, :nb]
        self.J_em = self.J_e[:, self.iv_arm]
        self.J_Bb = self.J_B[:, :nb]
        oMu = data.oMi[rb.uav_joint]
        uav_com = oMu.act(self._uav_com_local)
        m, mu, ma = self.total_mass_kg, self.uav_mass_kg, self.arm_mass_kg
        self.uav_com = uav_com
        self.arm_com = (m * self.com - mu * uav_com) / ma if ma > 0 else self.r_B.copy()
        g = np.array([0.0, 0.0, -self.gravity_mps2])
        self.arm_gravity_moment = np.cross(self.arm_com - self.r_B, ma * g)
        self.com_gravity_moment = np.cross(self.com - self.r_B, m * g)
        return self

    def _uav_momentum_matrix(self) -> np.ndarray:
        """(6, nv): the UAV body's own [L; K about B] = A_uav v, world frame."""
        rb, data = self.robot, self.data
        J = pin.getJointJacobian(self.model, data, rb.uav_joint, _LOCAL)
        hl = self._Y @ J  # body-frame momentum at the joint origin
        R = data.oMi[rb.uav_joint].rotation
        out = np.empty_like(hl)
        out[:3] = R @ hl[:3]
        out[3:] = R @ (hl[3:] - skew(self._B_local) @ hl[:3])  # about B
        return out

    # -- derived quantities (allocate; not for the 1 ms path of a specialised method) --------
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
