"""Aerial manipulators from URDF: one file of the whole robot, or a UAV file plus an arm file.

Kinematics and dynamics only: no geometry is ever loaded, so mesh files named by the URDF need
not exist. The model is always a free flyer (nb = 6) whose root body is the UAV:

* the root link of the URDF (the one link that is no joint's child) is the UAV body; Pinocchio
  adds a free-flyer joint ``root_joint`` above it and merges every link fixed to it into the
  root body;
* the UAV CoG ``B`` -- where thrust acts and about which the reaction torque is taken -- is
  the root link's *own* ``<inertial><origin xyz>``, read from the XML (the merged body's CoG
  moves with the links fixed to it, B does not); the frame ``uav_cog`` sits there with the
  root frame's orientation;
* every other movable joint (revolute, continuous, prismatic) is an arm joint, in Pinocchio's
  order, with the URDF's position and velocity limits (``RobotModel.with_limits`` overrides).

Every problem is a :class:`~uamqp.errors.ModelError` naming the field (``model.urdf``,
``model.uav_urdf``, ``model.arm_urdf``, ``model.ee_frame``); Pinocchio's exceptions are
re-raised as ModelError ``from`` the original.
"""

from __future__ import annotations

import difflib
import math
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import numpy as np
import pinocchio as pin

from uamqp.errors import ModelError, ParameterError
from uamqp.robot.model import UAV_COG_FRAME, ArmJoint, RobotModel, arm_joints_of
from uamqp.values import MAX_JOINTS

_ONE_DOF = ("revolute", "continuous", "prismatic")
_MULTI_DOF = ("floating", "planar")
_JOINT_TYPES = _ONE_DOF + _MULTI_DOF + ("fixed",)
# preferred frame kinds when one name matches several frames (link before joint frames)
_FRAME_PREFERENCE = (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.FIXED_JOINT,
                     pin.FrameType.JOINT, pin.FrameType.SENSOR)
_UAV_JOINT = 1  # the free-flyer root joint


# -- the XML, read before Pinocchio so that problems get precise messages ----------------------
def _parse(path: str | Path, field: str) -> tuple[Path, ET.Element]:
    """The ``<robot>`` element of the URDF at ``path``.

    Raises:
        ModelError(field): missing or unreadable file, malformed XML (line, column), no
        ``<robot>`` root, no ``<link>``, a bad joint (:func:`_check_joints`).
    """
    p = Path(path)
    if not p.is_file():
        raise ModelError(field, f"no such URDF file: {str(p)!r}"
                         + (" (it is a directory)" if p.is_dir() else ""))
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as e:
        line, col = e.position
        raise ModelError(field, f"malformed XML in {str(p)!r} at line {line}, column {col}: "
                                f"{e}") from e
    except OSError as e:
        raise ModelError(field, f"cannot read {str(p)!r}: {e}") from e
    if root.tag != "robot":
        raise ModelError(field, f"{str(p)!r} has root element <{root.tag}>: expected <robot>")
    if root.find("link") is None:
        raise ModelError(field, f"{str(p)!r} has no <link>: a URDF needs at least one link")
    _check_joints(root, field)
    lines = _element_lines(p, root)
    _check_joint_count(root, p, field)
    for joint in root.findall("joint"):
        _check_joint_values(joint, _where(p, "joint", joint, joint, lines), field)
    for link in root.findall("link"):
        if (inertial := link.find("inertial")) is not None:
            _check_inertial(inertial, _where(p, "link", link, inertial, lines), field)
    return p, root


def _element_lines(path: Path, root: ET.Element) -> dict[ET.Element, int]:
    """The line of every element of ``root`` (parsed from ``path``): a second expat pass,
    whose start tags come in the document order of ``root.iter()``."""
    from xml.parsers import expat

    lines: list[int] = []
    px = expat.ParserCreate()
    px.StartElementHandler = lambda tag, attrs: lines.append(px.CurrentLineNumber)
    try:
        with open(path, "rb") as fh:
            px.ParseFile(fh)
    except (expat.ExpatError, OSError):
        return {}
    return dict(zip(root.iter(), lines, strict=False))


def _where(path: Path, kind: str, owner: ET.Element, el: ET.Element,
           lines: dict[ET.Element, int]) -> str:
    """``"link 'l1' (line 12 of 'arm.urdf')"``: the element named in a message."""
    line = lines.get(el)
    at = f"line {line} of {path.name!r}" if line else repr(path.name)
    return f"{kind} {owner.get('name')!r} ({at})"


def _numbers(text: str | None, n: int) -> np.ndarray | None:
    """``n`` finite numbers from a URDF attribute (None if it is not that)."""
    try:
        a = np.array([float(x) for x in (text or "").split()])
    except ValueError:
        return None
    return a if a.shape == (n,) and np.all(np.isfinite(a)) else None


def _check_origin(el: ET.Element | None, where: str, field: str) -> None:
    for attr in ("xyz", "rpy"):
        text = "0 0 0" if el is None else el.get(attr, "0 0 0")
        if _numbers(text, 3) is None:
            raise ModelError(field, f"{where}: <origin {attr}={text!r}> is not 3 finite numbers")


def _check_joint_count(robot: ET.Element, path: Path, field: str) -> None:
    """At most :data:`~uamqp.values.MAX_JOINTS` movable joints in one file."""
    movable = [j.get("name") for j in robot.findall("joint") if j.get("type") in _ONE_DOF]
    if len(movable) > MAX_JOINTS:
        shown = ", ".join(map(repr, movable[:3]))
        raise ModelError(field, f"{str(path)!r} has {len(movable)} movable joints ({shown}, "
                         f"...): uamqp supports at most {MAX_JOINTS} arm joints")


def _check_joint_values(joint: ET.Element, where: str, field: str) -> None:
    """A joint's numbers: origin finite; for a movable joint no ``<mimic>`` (a coupled joint
    is not an independent DOF), an axis of 3 finite numbers not all zero, and finite limits
    with a velocity > 0."""
    _check_origin(joint.find("origin"), where, field)
    if joint.get("type") not in _ONE_DOF:
        return
    if (mimic := joint.find("mimic")) is not None:
        raise ModelError(field, f"{where}: <mimic joint={mimic.get('joint')!r}> is not "
                         "supported (uamqp would move it as an independent joint); make it "
                         "a joint of its own or fixed")
    axis_el = joint.find("axis")
    text = "1 0 0" if axis_el is None else axis_el.get("xyz", "1 0 0")
    axis = _numbers(text, 3)
    if axis is None or not np.linalg.norm(axis) > 0:
        raise ModelError(field, f"{where}: <axis xyz={text!r}> must be 3 finite numbers, "
                         "not all zero")
    limit = joint.find("limit")
    if limit is None:
        return
    for attr in ("lower", "upper", "velocity"):
        value = limit.get(attr, "0" if attr != "velocity" else None)
        v = _numbers(value, 1)
        if v is None or (attr == "velocity" and not v[0] > 0):
            allowed = "a finite number > 0" if attr == "velocity" else "a finite number"
            raise ModelError(field, f"{where}: <limit {attr}={value!r}> must be {allowed}")
    effort = limit.get("effort")
    e = _numbers(effort, 1) if effort is not None else np.zeros(1)
    if e is None or not e[0] >= 0:
        raise ModelError(field, f"{where}: <limit effort={effort!r}> must be a finite number "
                         ">= 0 (N m; 0 or absent: no effort limit)")


_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _check_inertial(inertial: ET.Element, where: str, field: str) -> None:
    """A link's ``<inertial>``: finite origin, a mass that is finite and > 0 (0 only for a
    link without inertia), an inertia of six finite numbers that is positive semi-definite
    and meets the triangle inequality (:func:`inertia_problem`)."""
    _check_origin(inertial.find("origin"), f"{where} <inertial>", field)
    m_el = inertial.find("mass")
    mass = None if m_el is None else _numbers(m_el.get("value"), 1)
    if mass is None:
        got = None if m_el is None else m_el.get("value")
        raise ModelError(field, f"{where}: <inertial><mass value={got!r}> must be a finite "
                         "number (kg)")
    i_el = inertial.find("inertia")
    if i_el is None:
        raise ModelError(field, f"{where}: <inertial> has no <inertia ixx ixy ixz iyy iyz izz>")
    vals = {k: _numbers(i_el.get(k), 1) for k in _INERTIA_KEYS}
    bad = {k: i_el.get(k) for k, v in vals.items() if v is None}
    if bad:
        shown = " ".join(f"{k}={v!r}" for k, v in bad.items())
        raise ModelError(field, f"{where}: <inertia {shown}> must be finite numbers (kg m^2)")
    xx, xy, xz, yy, yz, zz = (float(vals[k][0]) for k in _INERTIA_KEYS)
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    if mass[0] < 0 or (mass[0] == 0 and np.any(inertia != 0)):
        raise ModelError(field, f"{where}: <mass value={m_el.get('value')!r}> must be > 0 kg "
                         "for a link with inertia")
    if (problem := inertia_problem(inertia)) is not None:
        raise ModelError(field, f"{where}: <inertia {_show(i_el)}> {problem}")


def _show(i_el: ET.Element) -> str:
    return " ".join(f"{k}={i_el.get(k)!r}" for k in _INERTIA_KEYS)


def inertia_problem(inertia: np.ndarray, rel_tol: float = 1e-9) -> str | None:
    """Why the 3x3 inertia about a CoM (kg m^2) is not physical, or None: it must be
    positive semi-definite and each principal moment at most the sum of the other two
    (up to ``rel_tol`` times the trace)."""
    ev = np.linalg.eigvalsh(inertia)
    tol = rel_tol * max(float(np.abs(ev).sum()), 1e-300)
    if ev.min() < -tol:
        return (f"is not positive semi-definite (principal moments "
                f"{', '.join(f'{e:.4g}' for e in ev)} kg m^2)")
    if ev[2] > ev[0] + ev[1] + tol:
        return (f"violates the triangle inequality: principal moment {ev[2]:.4g} > "
                f"{ev[0]:.4g} + {ev[1]:.4g} kg m^2")
    return None


def _check_joints(robot: ET.Element, field: str) -> None:
    """Each ``<joint>`` of the robot: a known one-DOF or fixed type (floating and planar
    joints are rejected: the free-flyer base is uamqp's), a ``<limit>`` on revolute and
    prismatic joints, parent and child links that exist."""
    links = {lk.get("name") for lk in robot.findall("link")}
    for j in robot.findall("joint"):
        name, jtype = j.get("name"), j.get("type")
        if jtype in _MULTI_DOF:
            raise ModelError(field, f"joint {name!r} is {jtype}: arm joints must have one DOF "
                                    "(revolute, continuous or prismatic); the free-flyer base "
                                    "is added by uamqp")
        if jtype not in _JOINT_TYPES:
            raise ModelError(field, f"joint {name!r} has type {jtype!r}: expected one of "
                                    f"{', '.join(_JOINT_TYPES)}")
        if jtype in ("revolute", "prismatic") and j.find("limit") is None:
            raise ModelError(field, f"{jtype} joint {name!r} has no <limit lower upper "
                                    "velocity effort> (URDF requires one)")
        for tag in ("parent", "child"):
            el = j.find(tag)
            if el is None or el.get("link") not in links:
                got = None if el is None else el.get("link")
                raise ModelError(field, f"joint {name!r}: <{tag} link={got!r}> is not a link "
                                        "of the file")


def _root_link(robot: ET.Element, path: Path, field: str) -> ET.Element:
    """The one link that is no joint's child (the UAV body for a whole-robot URDF)."""
    children = {c.get("link") for j in robot.findall("joint") if (c := j.find("child")) is not None}
    roots = [lk for lk in robot.findall("link") if lk.get("name") not in children]
    if len(roots) != 1:
        names = [lk.get("name") for lk in roots]
        raise ModelError(field, f"{str(path)!r} has {len(roots)} root links {names}: expected "
                                "exactly one (the UAV body)")
    return roots[0]


def _uav_cog(link: ET.Element, path: Path, field: str) -> tuple[np.ndarray, float]:
    """(B's offset in the root frame (3,) m, the root link's own mass kg) from its
    ``<inertial>``.

    Raises:
        ModelError(field): no ``<inertial>``, or a mass that is missing, not a number or <= 0.
    """
    name = link.get("name")
    inertial = link.find("inertial")
    if inertial is None:
        raise ModelError(field, f"root link {name!r} of {str(path)!r} has no <inertial>: the "
                                "root link is the UAV body and needs its mass and CoG (B)")
    m_el = inertial.find("mass")
    try:
        mass = float(m_el.get("value")) if m_el is not None else 0.0
    except (TypeError, ValueError) as e:
        raise ModelError(field, f"root link {name!r}: <mass value> is not a number") from e
    if not (math.isfinite(mass) and mass > 0):
        raise ModelError(field, f"root link {name!r} of {str(path)!r} has mass {mass} kg: the "
                                "UAV body needs a finite mass > 0")
    origin = inertial.find("origin")
    xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
    try:
        offset = np.array([float(s) for s in xyz.split()])
    except ValueError as e:
        raise ModelError(field, f"root link {name!r}: <inertial><origin xyz={xyz!r}> is not "
                                "3 numbers") from e
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ModelError(field, f"root link {name!r}: <inertial><origin xyz={xyz!r}> is not "
                                "3 finite numbers")
    return offset, mass


# -- Pinocchio ----------------------------------------------------------------------------------
def _build(path: Path, field: str, free_flyer: bool) -> pin.Model:
    """``pin.buildModelFromUrdf`` (no geometry), its exceptions re-raised as ModelError."""
    try:
        if free_flyer:
            return pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as e:
        raise ModelError(field, f"Pinocchio cannot build {str(path)!r}: {e}") from e


def frame_id(model: pin.Model, name: str, field: str = "model.ee_frame") -> int:
    """Index of the frame ``name`` (a link's BODY frame first when a joint shares the name).

    Raises:
        ModelError(field): no such frame; the message lists the 3 nearest frame names.
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        names = list(dict.fromkeys(f.name for f in model.frames))
        near = difflib.get_close_matches(name, names, n=3, cutoff=0.0)
        raise ModelError(field, f"unknown frame {name!r}; nearest: {', '.join(near)}")
    return min(matches, key=lambda i: _FRAME_PREFERENCE.index(model.frames[i].type))


def _arm(model: pin.Model, field: str) -> tuple[ArmJoint, ...]:
    """The arm joints (every joint after the root), checked: one DOF each, at least one,
    lower < upper position limit for revolute and prismatic joints."""
    for jid in range(_UAV_JOINT + 1, model.njoints):
        jm = model.joints[jid]
        if jm.nv != 1:
            raise ModelError(field, f"joint {model.names[jid]!r} ({jm.shortname()}) has "
                                    f"{jm.nv} DOF: arm joints must have one (revolute, "
                                    "continuous or prismatic)")
    if model.njoints <= _UAV_JOINT + 1:
        raise ModelError(field, "the model has no arm joint: expected at least one revolute, "
                                "continuous or prismatic joint after the UAV body")
    try:
        arm = arm_joints_of(model, _UAV_JOINT + 1)
    except ParameterError as e:
        raise ModelError(field, str(e)) from e
    for j in arm:
        if j.kind != "continuous" and not j.q_min < j.q_max:
            raise ModelError(field, f"joint {j.name!r} has position limits [{j.q_min}, "
                                    f"{j.q_max}]: expected lower < upper in its URDF <limit> "
                                    "(or make it a continuous joint)")
    return arm


def _add_uav_cog(model: pin.Model, offset: np.ndarray) -> int:
    """Add the OP_FRAME ``uav_cog`` at B (``offset`` in the root frame, root orientation)."""
    return model.addFrame(pin.Frame(UAV_COG_FRAME, _UAV_JOINT, pin.SE3(np.eye(3), offset),
                                    pin.FrameType.OP_FRAME))


def _check_free_flyer(model: pin.Model, field: str) -> None:
    if model.njoints < 2 or model.joints[_UAV_JOINT].shortname() != "JointModelFreeFlyer":
        raise ModelError(field, "expected a free-flyer root joint above the root link")


# -- public loaders -----------------------------------------------------------------------------
def load_urdf(path: str | Path, ee_frame: str, *, name: str | None = None) -> RobotModel:
    """The aerial manipulator described by one URDF (module docstring), on a free flyer.

    Args:
        path: the URDF file; its root link is the UAV body (meshes need not exist).
        ee_frame: the end-effector frame (a link or joint name of the file).
        name: model name; default the ``<robot name>`` or the file stem.

    Returns:
        A :class:`RobotModel`, base ``free_flyer``, gravity (0, 0, -9.81) m/s^2; ``meta`` holds
        ``root_link``, ``uav_cog_offset_m`` (B in the root frame) and ``root_link_mass_kg``.

    Raises:
        ModelError: ``model.urdf`` (missing file, malformed XML, no ``<robot>`` or no links,
            root link without inertia or with zero mass, a multi-DOF joint, a joint without
            ``<limit>`` or with lower >= upper, a joint to an unknown link, no arm joint, a
            Pinocchio failure) or ``model.ee_frame`` (unknown frame, with the 3 nearest
            names).
    """
    field = "model.urdf"
    p, robot = _parse(path, field)
    root = _root_link(robot, p, field)
    offset, root_mass = _uav_cog(root, p, field)
    model = _build(p, field, free_flyer=True)
    _check_free_flyer(model, field)
    arm = _arm(model, field)
    ee = frame_id(model, ee_frame)
    cog = _add_uav_cog(model, offset)
    rname = name or robot.get("name") or p.stem
    model.name = rname
    return RobotModel(name=rname, model=model, base="free_flyer", uav_joint=_UAV_JOINT, arm=arm,
                      ee_frame=ee, ee_frame_name=model.frames[ee].name, uav_frame=cog,
                      source=str(p),
                      meta={"root_link": root.get("name"), "uav_cog_offset_m": offset.tolist(),
                            "root_link_mass_kg": root_mass})


def _vec3(field: str, value) -> np.ndarray:
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ParameterError(field, value, "3 finite numbers")
    return a


def prefixed(model: pin.Model, prefix: str) -> pin.Model:
    """A copy of ``model`` with ``prefix`` before every joint and frame name (not the
    universe), so that it can be appended to a model using the same names.

    Frames that still share a name inside ``model`` (a joint named like a link, which
    ``pin.appendModel`` rejects as "several frames match") keep the name on the link's BODY
    frame; the others get the suffix ``__<frame type>`` (e.g. ``arm__gripper__joint``).
    """
    out = model.copy()
    for jid in range(1, out.njoints):
        out.names[jid] = prefix + out.names[jid]
    counts = Counter(f.name for f in out.frames)
    for i in range(1, len(out.frames)):
        f = out.frames[i]
        keep = counts[f.name] == 1 or f.type == pin.FrameType.BODY
        f.name = prefix + f.name + ("" if keep else f"__{str(f.type).rsplit('.', 1)[-1].lower()}")
        out.frames[i] = f
    return out


def _ee_in_pair(model: pin.Model, ee_frame: str, prefix: str) -> int:
    """The EE frame of an appended model, ``ee_frame`` given with or without the prefix."""
    if not ee_frame.startswith(prefix) and any(f.name == prefix + ee_frame
                                               for f in model.frames):
        return frame_id(model, prefix + ee_frame)
    return frame_id(model, ee_frame)


def _uav_part(path: str | Path) -> tuple[Path, ET.Element, np.ndarray, float, pin.Model]:
    """(path, root link element, B's offset (3,) m, root link mass kg, free-flyer model) of
    a rigid UAV URDF."""
    field = "model.uav_urdf"
    p, robot = _parse(path, field)
    root = _root_link(robot, p, field)
    offset, root_mass = _uav_cog(root, p, field)
    uav = _build(p, field, free_flyer=True)
    _check_free_flyer(uav, field)
    if uav.njoints > _UAV_JOINT + 1:
        raise ModelError(field, f"{str(p)!r} has movable joints "
                                f"{list(uav.names)[_UAV_JOINT + 1:]}: the UAV must be one rigid "
                                "body (put the arm in arm_urdf)")
    return p, root, offset, root_mass, uav


def _arm_part(path: str | Path) -> tuple[Path, pin.Model]:
    """(path, fixed-base model) of an arm URDF with at least one joint."""
    field = "model.arm_urdf"
    p, _ = _parse(path, field)
    arm = _build(p, field, free_flyer=False)
    if arm.njoints < 2:
        raise ModelError(field, f"{str(p)!r} has no arm joint: expected at least one "
                                "revolute, continuous or prismatic joint")
    return p, arm


def load_urdf_pair(uav_urdf: str | Path, arm_urdf: str | Path, *, mount_xyz_m,
                   mount_rpy_rad, ee_frame: str, arm_prefix: str = "arm__",
                   name: str | None = None) -> RobotModel:
    """A UAV URDF (rigid, on a free flyer) with a fixed-base arm URDF mounted on its root link.

    The arm model's universe is placed at the mount pose in the UAV root frame
    (``pin.appendModel``); every arm joint and frame name gets ``arm_prefix`` (both files
    commonly name a link ``base_link``; see :func:`prefixed`). B is the UAV root link's own
    inertial origin, as in :func:`load_urdf`; links fixed to the arm's base join the UAV body.

    Args:
        uav_urdf: the UAV (no movable joint). arm_urdf: the arm (fixed base, its root link
        at the mount). mount_xyz_m (3,) m, mount_rpy_rad (3,) rad: the pose of the arm's root
        link in the UAV root frame (roll-pitch-yaw, URDF convention). ee_frame: an arm
        frame, with or without ``arm_prefix``. name: default ``"<uav stem>+<arm stem>"``.

    Raises:
        ModelError: ``model.uav_urdf`` / ``model.arm_urdf`` (as :func:`load_urdf`, plus a UAV
            with movable joints, an arm without one) or ``model.ee_frame``.
        ParameterError: a mount that is not 3 finite numbers.
    """
    mount = pin.SE3(pin.rpy.rpyToMatrix(_vec3("model.mount.rpy_rad", mount_rpy_rad)),
                    _vec3("model.mount.xyz_m", mount_xyz_m))
    pu, root, offset, root_mass, uav = _uav_part(uav_urdf)
    pa, arm_model = _arm_part(arm_urdf)
    try:
        model = pin.appendModel(uav, prefixed(arm_model, arm_prefix),
                                frame_id(uav, root.get("name"), "model.uav_urdf"), mount)
    except (RuntimeError, ValueError) as e:
        raise ModelError("model.arm_urdf", f"Pinocchio cannot append {str(pa)!r} to "
                                           f"{str(pu)!r}: {e}") from e
    arm = _arm(model, "model.arm_urdf")
    ee = _ee_in_pair(model, ee_frame, arm_prefix)
    cog = _add_uav_cog(model, offset)
    rname = name or f"{pu.stem}+{pa.stem}"
    model.name = rname
    return RobotModel(name=rname, model=model, base="free_flyer", uav_joint=_UAV_JOINT, arm=arm,
                      ee_frame=ee, ee_frame_name=model.frames[ee].name, uav_frame=cog,
                      source=f"{pu} + {pa}",
                      meta={"root_link": root.get("name"), "uav_cog_offset_m": offset.tolist(),
                            "root_link_mass_kg": root_mass, "arm_prefix": arm_prefix,
                            "mount_xyz_m": mount.translation.tolist(),
                            "mount_rpy_rad": [float(x) for x in np.asarray(
                                mount_rpy_rad, dtype=float).reshape(-1)]})
