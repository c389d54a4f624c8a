"""Per-state kinematics and momentum of a planar UAM, computed once per state from Pinocchio.

All planar quantities are world-frame (x, z) vectors and phi-sense scalars. Pinocchio works
in 3-D; the plane is x-z, so a planar angular quantity is minus the 3-D y component (the phi
axis is (0, -1, 0)). The planar cross product is ``cross2(a, b) = a_x b_z - a_z b_x``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from uamqp.model.builder import UamModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def cross2(a: np.ndarray, b: np.ndarray) -> float:
    """Planar cross product a x b = a_x b_z - a_z b_x (positive in the phi sense)."""
    return float(a[0] * b[1] - a[1] * b[0])


class UamConfiguration:
    """Kinematics and momentum of one state (q, v) of a UAM.

    Call :meth:`update` once per state; every attribute below is then valid until the next
    call. Arrays are owned by this object and overwritten in place by the next update.

    Attributes (after ``update``; nv = 3 + n, columns ordered (x, z, phi, q_1..q_n)):
        q, v: configuration (m, rad) and velocity (m/s, rad/s).
        r_uav: (2,) UAV CoG position, m.
        ee: (2,) end-effector position, m.
        J_ee: (2, nv) EE Jacobian, ee' = J_ee v (Eq. 9 with J_b = J_ee[:, :3], J_m = J_ee[:, 3:]).
        com: (2,) system CoG (UAV + arm [+ payload if in the model]), m.
        H: (3, nv) system momentum matrix, rows (L_x, L_z, K) with the angular momentum K
            taken about the UAV CoG (Eq. 23, pole as in Eq. 28): [L; K] = H v.
        H_arm: (3, nv) the arm's momentum matrix: rows (L_x, L_z) of the arm and its angular
            momentum about the UAV CoG (H_man of Eq. 32).
        arm_com: (2,) CoG of the arm (and payload if in the model), m.
        arm_mass_kg: its mass, kg.
        arm_gravity_moment: moment about the UAV CoG of the arm's weight, N m, phi sense.
    """

    def __init__(self, uam: UamModel) -> None:
        self.uam = uam
        self.model = uam.model
        self.data = uam.model.createData()
        nv = uam.model.nv
        self.nv = nv
        self.q = np.zeros(nv)
        self.v = np.zeros(nv)
        self.r_uav = np.zeros(2)
        self.ee = np.zeros(2)
        self.J_ee = np.zeros((2, nv))
        self.com = np.zeros(2)
        self.H = np.zeros((3, nv))
        self.H_arm = np.zeros((3, nv))
        self.arm_com = np.zeros(2)
        self.total_mass_kg = float(pin.computeTotalMass(uam.model))
        p = uam.params
        self.uav_mass_kg = p.uav_mass_kg
        self.uav_inertia_kgm2 = p.uav_inertia_kgm2
        self.arm_mass_kg = self.total_mass_kg - p.uav_mass_kg
        self.gravity_mps2 = p.gravity_mps2
        self.arm_gravity_moment = 0.0
        # UAV's own momentum matrix: its linear momentum passes through its CoG.
        self._H_uav = np.zeros((3, nv))
        self._H_uav[0, 0] = self._H_uav[1, 1] = p.uav_mass_kg
        self._H_uav[2, 2] = p.uav_inertia_kgm2
        self._ee = uam.ee_frame

    def update(self, q: np.ndarray, v: np.ndarray | None = None) -> UamConfiguration:
        """Recompute every quantity at configuration ``q`` (and store ``v`` if given).

        H is the first three rows of the joint-space inertia matrix M (CRBA): the generalised
        momenta conjugate to x and z are L_x and L_z, and the one conjugate to phi, whose axis
        passes through the UAV CoG, is the angular momentum about the UAV CoG (Eq. 23).
        """
        model, data = self.model, self.data
        qq = self.q
        qq[:] = q
        if v is not None:
            self.v[:] = v
        M = pin.crba(model, data, qq)
        H = self.H
        H[:] = M[:3]
        H[1, 0], H[2, 0], H[2, 1] = H[0, 1], H[0, 2], H[1, 2]  # lower triangle of M
        np.subtract(H, self._H_uav, out=self.H_arm)
        pin.computeJointJacobians(model, data, qq)  # also forward kinematics
        pin.updateFramePlacement(model, data, self._ee)
        self.J_ee[:] = pin.getFrameJacobian(model, data, self._ee, _LWA)[0:3:2]  # rows x, z
        t = data.oMf[self._ee].translation
        c = pin.centerOfMass(model, data, qq, False)
        xb, zb = float(qq[0]), float(qq[1])
        self.ee[0], self.ee[1] = t[0], t[2]
        self.com[0], self.com[1] = c[0], c[2]
        self.r_uav[0], self.r_uav[1] = xb, zb
        m, ma, mb = self.total_mass_kg, self.arm_mass_kg, self.uav_mass_kg
        ax = (m * c[0] - mb * xb) / ma
        self.arm_com[0], self.arm_com[1] = ax, (m * c[2] - mb * zb) / ma
        # (c_arm - r_B) x (0, -m_arm g)
        self.arm_gravity_moment = -(ax - xb) * ma * self.gravity_mps2
        return self

    def momentum_matrix_about(self, point: np.ndarray) -> np.ndarray:
        """(3, nv) momentum matrix with the angular row about a fixed world ``point`` (m):
        K_P = K_B + (r_B - P) x L. Not for the hot path (allocates)."""
        out = self.H.copy()
        dx = self.r_uav[0] - float(point[0])
        dz = self.r_uav[1] - float(point[1])
        out[2] += dx * self.H[1] - dz * self.H[0]
        return out

    def joint_positions(self) -> np.ndarray:
        """(n + 1, 2) world positions of joints 1..n and of the EE at the last update, m."""
        out = np.empty((self.uam.n_joints + 1, 2))
        for r, j in enumerate(self.uam.arm_joints):
            t = self.data.oMi[j].translation
            out[r] = t[0], t[2]
        out[-1] = self.ee
        return out

    # Partitions used by the generalized Jacobian (Eq. 24).
    @property
    def H_b(self) -> np.ndarray:
        """(3, 3) base block of H (Eq. 24)."""
        return self.H[:, :3]

    @property
    def H_m(self) -> np.ndarray:
        """(3, n) manipulator block of H (Eq. 24)."""
        return self.H[:, 3:]

    def momentum(self) -> np.ndarray:
        """[L_x, L_z, K_B] = H v of the stored velocity (kg m/s, kg m^2/s)."""
        return self.H @ self.v

    def arm_momentum(self) -> np.ndarray:
        """The arm's [L_x, L_z, K about the UAV CoG] of the stored velocity."""
        return self.H_arm @ self.v
