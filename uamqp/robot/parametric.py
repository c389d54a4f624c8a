"""Parametric aerial manipulators built in code: a UAV body plus a chain of one-DOF links,
each with its own joint type, axis, offset, mass, CoM and inertia, on a planar base or a
free flyer. The paper's Table 1 robot is :func:`paper_robot`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from uamqp.errors import ParameterError
from uamqp.robot.model import UAV_COG_FRAME, BaseKind, RobotModel, arm_joints_of
from uamqp.robot.table1 import UamParams

AXIS_PHI = (0.0, -1.0, 0.0)  # the planar pitch axis: +phi turns +x toward +z (conventions.md)


def _vec3(field_name: str, value: Sequence[float]) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ParameterError(field_name, value, "a finite 3-vector")
    return arr


def _inertia(field_name: str, value: Sequence[float] | Sequence[Sequence[float]]
             ) -> np.ndarray:
    """3x3 inertia about the CoM (kg m^2) from a full matrix or its diagonal; must be
    symmetric positive semi-definite and satisfy the triangle inequality."""
    arr = np.asarray(value, dtype=float)
    if arr.shape == (3,):
        arr = np.diag(arr)
    if arr.shape != (3, 3) or not np.isfinite(arr).all():
        raise ParameterError(field_name, np.asarray(value).tolist(),
                             "a diagonal (3 numbers) or a full symmetric 3x3 matrix, kg m^2")
    if not np.allclose(arr, arr.T, atol=1e-12):
        raise ParameterError(field_name, arr.tolist(), "a symmetric 3x3 matrix")
    ev = np.linalg.eigvalsh(arr)
    tol = 1e-12 * max(1.0, float(ev.max()))
    if ev.min() < -tol or any(ev[i] > ev[(i + 1) % 3] + ev[(i + 2) % 3] + tol
                              for i in range(3)):
        raise ParameterError(field_name, arr.tolist(), "a physical inertia: positive "
                             "semi-definite, each principal moment <= the sum of the others")
    return arr


@dataclass(frozen=True)
class LinkSpec3D:
    """One arm link after its joint (SI units, rad).

    Attributes:
        joint_type: ``revolute`` or ``prismatic``.
        axis: joint axis in the joint frame (normalised).
        offset_xyz_m: joint origin in the previous link's frame (the first link: in the UAV
            frame at the mount pose).
        offset_rpy_rad: joint frame orientation relative to the previous frame.
        mass_kg, com_xyz_m: link mass and CoM in the joint frame.
        inertia_kgm2: about the CoM, joint-frame axes; diagonal or full 3x3.
        q_min, q_max: position limits (rad or m); dq_max: speed limit (rad/s or m/s).
        parent: the link this joint hangs from: None = the previous link (a chain), -1 = the
            UAV body (a branch such as a counterweight), k = link k (0-based).
    """

    joint_type: str = "revolute"
    axis: tuple[float, float, float] = (0.0, -1.0, 0.0)
    offset_xyz_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    offset_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mass_kg: float = 1.0
    com_xyz_m: tuple[float, float, float] = (0.0, 0.0, -0.065)
    inertia_kgm2: tuple = (6e-4, 6e-4, 6e-4)
    q_min: float = -2.9
    q_max: float = 2.9
    dq_max: float = 4.0
    parent: int | None = None


@dataclass(frozen=True)
class ParametricUam:
    """A UAV plus a chain of :class:`LinkSpec3D`, on a ``planar`` base or a ``free_flyer``.

    Attributes:
        uav_mass_kg, uav_inertia_kgm2: the UAV body (CoG at the base frame origin).
        mount_xyz_m, mount_rpy_rad: the arm's first joint in the UAV frame (joined to the
            first link's own offset).
        links: the arm; ee_xyz_m: the EE in the frame of link ``ee_link`` (default the last).
        gravity_mps2: |g| along -z.
    """

    links: tuple[LinkSpec3D, ...]
    ee_xyz_m: tuple[float, float, float] = (0.0, 0.0, -0.13)
    uav_mass_kg: float = 4.2
    uav_inertia_kgm2: tuple = (0.4097, 0.4097, 0.4097)
    mount_xyz_m: tuple[float, float, float] = (0.0, 0.0, -0.06)
    mount_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity_mps2: float = 9.81
    name: str = "parametric_uam"
    meta: dict = field(default_factory=dict)
    ee_link: int | None = None


def _add_base(model: pin.Model, base: BaseKind) -> int:
    zero = pin.Inertia(0.0, np.zeros(3), np.zeros((3, 3)))
    if base == "free_flyer":
        j = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
        model.lowerPositionLimit[:7] = -1e10  # Pinocchio's free-flyer convention
        model.upperPositionLimit[:7] = 1e10
        return j
    if base != "planar":
        raise ParameterError("model.base", base, "'planar' or 'free_flyer'")
    jx = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "base_x")
    model.appendBodyToJoint(jx, zero, pin.SE3.Identity())
    jz = model.addJoint(jx, pin.JointModelPZ(), pin.SE3.Identity(), "base_z")
    model.appendBodyToJoint(jz, zero, pin.SE3.Identity())
    return model.addJoint(jz, pin.JointModelRevoluteUnaligned(np.array(AXIS_PHI)),
                          pin.SE3.Identity(), "base_phi")


def _joint_model(prefix: str, link: LinkSpec3D):
    axis = _vec3(f"{prefix}.axis", link.axis)
    nrm = float(np.linalg.norm(axis))
    if nrm == 0:
        raise ParameterError(f"{prefix}.axis", list(link.axis), "a non-zero 3-vector")
    axis = axis / nrm
    if link.joint_type == "revolute":
        return pin.JointModelRevoluteUnaligned(axis)
    if link.joint_type == "prismatic":
        return pin.JointModelPrismaticUnaligned(axis)
    raise ParameterError(f"{prefix}.joint_type", link.joint_type, "'revolute' or 'prismatic'")


def _parent_joint(pre: str, link: LinkSpec3D, i: int, uav: int, jids: list[int]) -> int:
    if link.parent is None:
        return jids[-1] if jids else uav
    if link.parent == -1:
        return uav
    if not 0 <= link.parent < i:
        raise ParameterError(f"{pre}.parent", link.parent,
                             f"-1 (the UAV) or an earlier link index in 0..{i - 1}")
    return jids[link.parent]


def _set_limits(model: pin.Model, jid: int, pre: str, link: LinkSpec3D) -> None:
    if not link.q_min < link.q_max:
        raise ParameterError(f"{pre}.q_min", link.q_min, f"< q_max = {link.q_max}")
    if not (math.isfinite(link.dq_max) and link.dq_max > 0):
        raise ParameterError(f"{pre}.dq_max", link.dq_max, "a finite number > 0")
    jm = model.joints[jid]
    model.lowerPositionLimit[jm.idx_q] = link.q_min
    model.upperPositionLimit[jm.idx_q] = link.q_max
    model.velocityLimit[jm.idx_v] = link.dq_max


def build_parametric(spec: ParametricUam, base: BaseKind = "free_flyer",
                     link_keys: Sequence[str] | None = None) -> RobotModel:
    """Build the Pinocchio model of ``spec`` (all values validated, errors name the field).

    ``link_keys``: the scenario key path of each link, used in the messages (default
    ``model.links.<i>``; a parametric arm's are ``model.arm.<i>``, a counterweight's
    ``model.counterweight``)."""
    if not spec.links:
        raise ParameterError("model.links", [], "at least one link")
    keys = list(link_keys or ()) + [f"model.links.{i}" for i in range(len(link_keys or ()),
                                                                     len(spec.links))]
    model = pin.Model()
    model.name = spec.name
    g = spec.gravity_mps2
    if not (math.isfinite(g) and g >= 0):
        raise ParameterError("model.gravity_mps2", g, "a finite number >= 0")
    model.gravity = pin.Motion(np.array([0.0, 0.0, -g]), np.zeros(3))
    uav = _add_base(model, base)
    if not (math.isfinite(spec.uav_mass_kg) and spec.uav_mass_kg > 0):
        raise ParameterError("model.uav_mass_kg", spec.uav_mass_kg, "a finite number > 0")
    model.appendBodyToJoint(uav, pin.Inertia(spec.uav_mass_kg, np.zeros(3), _inertia(
        "model.uav_inertia_kgm2", spec.uav_inertia_kgm2)), pin.SE3.Identity())
    model.addFrame(pin.Frame("uav", uav, pin.SE3.Identity(), pin.FrameType.BODY))
    cog = model.addFrame(pin.Frame(UAV_COG_FRAME, uav, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    mount = pin.SE3(pin.rpy.rpyToMatrix(_vec3("model.mount_rpy_rad", spec.mount_rpy_rad)),
                    _vec3("model.mount_xyz_m", spec.mount_xyz_m))
    jids: list[int] = []
    for i, link in enumerate(spec.links):
        pre = keys[i]
        parent = _parent_joint(pre, link, i, uav, jids)
        place = mount if parent == uav else pin.SE3.Identity()
        off = pin.SE3(pin.rpy.rpyToMatrix(_vec3(f"{pre}.offset_rpy_rad", link.offset_rpy_rad)),
                      _vec3(f"{pre}.offset_xyz_m", link.offset_xyz_m))
        jid = model.addJoint(parent, _joint_model(pre, link), place * off, f"joint_{i + 1}")
        if not (math.isfinite(link.mass_kg) and link.mass_kg > 0):
            raise ParameterError(f"{pre}.mass_kg", link.mass_kg, "a finite number > 0")
        model.appendBodyToJoint(jid, pin.Inertia(link.mass_kg, _vec3(f"{pre}.com_xyz_m",
                                                                     link.com_xyz_m),
                                                 _inertia(f"{pre}.inertia_kgm2",
                                                          link.inertia_kgm2)),
                                pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link_{i + 1}", jid, pin.SE3.Identity(), pin.FrameType.BODY))
        _set_limits(model, jid, pre, link)
        jids.append(jid)
    k = len(jids) - 1 if spec.ee_link is None else spec.ee_link
    if not 0 <= k < len(jids):
        raise ParameterError("model.ee_link", spec.ee_link, f"a link index in 0..{len(jids) - 1}")
    ee = model.addFrame(pin.Frame("ee", jids[k], pin.SE3(np.eye(3), _vec3("model.ee_xyz_m",
                                                                         spec.ee_xyz_m)),
                                  pin.FrameType.OP_FRAME))
    return RobotModel(name=spec.name, model=model, base=base, uav_joint=uav,
                      arm=arm_joints_of(model, uav + 1), ee_frame=ee, ee_frame_name="ee",
                      uav_frame=cog, source="parametric", meta=dict(spec.meta))


def paper_spec(params: UamParams, counterweight: LinkSpec3D | None = None) -> ParametricUam:
    """The planar robot of :class:`~uamqp.robot.table1.UamParams` as a :class:`ParametricUam`:
    links along -z, joint axes (0, -1, 0), isotropic inertias (as the planar builder).

    ``counterweight`` (Sec. 8): an extra joint, usually prismatic and hung from the UAV
    (``parent=-1``); it becomes the last arm coordinate and the EE stays on the arm's tip."""
    links = []
    prev = 0.0
    for lk in params.links:
        links.append(LinkSpec3D(
            joint_type="revolute", axis=AXIS_PHI, offset_xyz_m=(0.0, 0.0, -prev),
            mass_kg=lk.mass_kg, com_xyz_m=(0.0, 0.0, -lk.com_m),
            inertia_kgm2=(lk.inertia_kgm2,) * 3, q_min=lk.q_min_rad, q_max=lk.q_max_rad,
            dq_max=lk.dq_max_rad_s))
        prev = lk.length_m
    n_arm = len(links)
    if counterweight is not None:
        links.append(counterweight)
    return ParametricUam(links=tuple(links), ee_xyz_m=(0.0, 0.0, -prev), ee_link=n_arm - 1,
                         uav_mass_kg=params.uav_mass_kg,
                         uav_inertia_kgm2=(params.uav_inertia_kgm2,) * 3,
                         mount_xyz_m=(params.mount_x_m, 0.0, params.mount_z_m),
                         gravity_mps2=params.gravity_mps2, name="paper_uam")


def paper_robot(params: UamParams | None = None, base: BaseKind = "planar") -> RobotModel:
    """The paper's Table 1 UAM (Sec. 2) on a planar base or a free flyer."""
    return build_parametric(paper_spec(params or UamParams()), base)
