"""Build the Pinocchio model of a planar UAM.

Kinematic tree (all in the x-z plane, y is the normal):

    universe -PX-> base_x -PZ-> base_z -R(0,-1,0)-> uav (phi) -R(0,-1,0)-> link_1 ... link_n

Generalised coordinates q = (x, z, phi, q_1..q_n) and velocities v = (x', z', phi', q_1'..q_n'),
with (x, z) the UAV CoG. A rotation about (0, -1, 0) by a positive angle turns +x toward +z,
i.e. it is counter-clockwise in the x-z view with z up (docs/conventions.md). Link i extends
along its local -z, so q = 0 hangs straight down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from uamqp.model.params import UamParams

AXIS_PHI = np.array([0.0, -1.0, 0.0])


def _planar_inertia(mass: float, com_local: np.ndarray, inertia_y: float) -> pin.Inertia:
    """Spatial inertia of a body with its CoG at ``com_local`` and ``inertia_y`` about it."""
    return pin.Inertia(mass, com_local, np.diag([inertia_y, inertia_y, inertia_y]))


@dataclass(frozen=True)
class UamModel:
    """A Pinocchio model of a UAM plus the indices that the rest of uamqp needs.

    Attributes:
        params: the physical parameters it was built from.
        model: the Pinocchio model (nq = nv = 3 + n).
        uav_joint: index of the phi joint, whose body is the UAV.
        arm_joints: indices of the arm joints, from the UAV outwards.
        ee_frame: frame index of the end-effector (tip of link n).
        payload_kg: point mass rigidly attached at the EE in this model (0 if none).
    """

    params: UamParams
    model: pin.Model
    uav_joint: int
    arm_joints: tuple[int, ...]
    ee_frame: int
    payload_kg: float = 0.0

    @property
    def n_joints(self) -> int:
        return len(self.arm_joints)

    @property
    def nv(self) -> int:
        return self.model.nv

    def neutral(self, arm_q: np.ndarray | None = None, base: tuple[float, float, float] = (0, 0, 0)
                ) -> np.ndarray:
        """Configuration vector (x, z, phi, q_1..q_n) in m and rad."""
        q = np.zeros(self.model.nq)
        q[:3] = base
        if arm_q is not None:
            q[3:] = arm_q
        return q


def build_uam_model(params: UamParams, payload_kg: float = 0.0) -> UamModel:
    """Build the planar floating-base model; optionally with a point payload fixed at the EE.

    Args:
        params: UAV and arm parameters (validated on construction).
        payload_kg: mass rigidly attached at the end-effector (the grasped load of Sec. 7
            as seen by the validation simulator after the grasp), kg, >= 0.
    """
    from uamqp.errors import ParameterError

    if not np.isfinite(payload_kg) or payload_kg < 0:
        raise ParameterError("payload_kg", payload_kg, "a finite number >= 0")
    model = pin.Model()
    model.name = "uam"
    model.gravity = pin.Motion(np.array([0.0, 0.0, -params.gravity_mps2]), np.zeros(3))
    zero = pin.Inertia(0.0, np.zeros(3), np.zeros((3, 3)))
    jx = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "base_x")
    model.appendBodyToJoint(jx, zero, pin.SE3.Identity())
    jz = model.addJoint(jx, pin.JointModelPZ(), pin.SE3.Identity(), "base_z")
    model.appendBodyToJoint(jz, zero, pin.SE3.Identity())
    jphi = model.addJoint(jz, pin.JointModelRevoluteUnaligned(AXIS_PHI), pin.SE3.Identity(),
                          "uav")
    model.appendBodyToJoint(
        jphi, _planar_inertia(params.uav_mass_kg, np.zeros(3), params.uav_inertia_kgm2),
        pin.SE3.Identity())
    model.addFrame(pin.Frame("uav", jphi, pin.SE3.Identity(), pin.FrameType.BODY))

    parent = jphi
    offset = np.array([params.mount_x_m, 0.0, params.mount_z_m])
    arm = []
    for i, link in enumerate(params.links, start=1):
        j = model.addJoint(
            parent, pin.JointModelRevoluteUnaligned(AXIS_PHI), pin.SE3(np.eye(3), offset),
            f"joint_{i}")
        model.appendBodyToJoint(
            j, _planar_inertia(link.mass_kg, np.array([0.0, 0.0, -link.com_m]),
                               link.inertia_kgm2), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link_{i}", j, pin.SE3.Identity(), pin.FrameType.BODY))
        arm.append(j)
        parent = j
        offset = np.array([0.0, 0.0, -link.length_m])
    tip = pin.SE3(np.eye(3), offset)
    if payload_kg > 0:
        model.appendBodyToJoint(parent, pin.Inertia(payload_kg, offset, np.zeros((3, 3))),
                                pin.SE3.Identity())
    ee = model.addFrame(pin.Frame("ee", parent, tip, pin.FrameType.OP_FRAME))
    model.lowerPositionLimit[3:] = [lk.q_min_rad for lk in params.links]
    model.upperPositionLimit[3:] = [lk.q_max_rad for lk in params.links]
    model.velocityLimit[3:] = [lk.dq_max_rad_s for lk in params.links]
    return UamModel(params=params, model=model, uav_joint=jphi, arm_joints=tuple(arm),
                    ee_frame=ee, payload_kg=float(payload_kg))
