"""The simulated robot of a scenario with model mismatch (``validation.model``).

The IK always plans on the nominal model (``model``); the validation simulator integrates
the robot built here, which differs by the fields of
:class:`~uamqp.scenarios.schema.ModelMismatchSpec`. This module is the one place that
builds "the simulated robot": :func:`simulated_params` for the planar Table 1 path and
:func:`simulated_robot` for the spatial core. Without ``validation.model`` (or with every
field at its nominal value) both return the nominal model itself, so the run is the plain
run bit for bit.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin

from uamqp.errors import ParameterError
from uamqp.robot.model import RobotModel
from uamqp.robot.table1 import LinkParams, UamParams


def _mismatch(scenario: Any):
    mm = scenario.validation.model
    return None if mm is None or mm.is_nominal else mm


def _link_params(link: LinkParams, i: int, mm: Any) -> LinkParams:
    """Link ``i`` with its absolute overrides, then its mass scales (mass and inertia about
    the CoG scale together: the same shape, denser)."""
    over = (mm.links or {}).get(i)
    if over is not None:
        link = replace(link, **{k: v for k, v in over.model_dump().items() if v is not None})
    s = (mm.arm_mass_scale or 1.0) * (mm.link_mass_scale or {}).get(i, 1.0)
    if s != 1.0:
        link = replace(link, mass_kg=link.mass_kg * s, inertia_kgm2=link.inertia_kgm2 * s)
    return link


def _with_tip_mass(link: LinkParams, m_p: float) -> LinkParams:
    """The last link carrying a point mass ``m_p`` (kg) at its tip (the EE, ``length_m``
    from its joint): mass m + m_p, CoG a' = (m a + m_p l) / (m + m_p), inertia about the
    new CoG I + m (a - a')^2 + m_p (l - a')^2 (parallel axes)."""
    m, a, l = link.mass_kg, link.com_m, link.length_m
    M = m + m_p
    a_new = (m * a + m_p * l) / M
    inertia = link.inertia_kgm2 + m * (a - a_new) ** 2 + m_p * (l - a_new) ** 2
    return replace(link, mass_kg=M, com_m=a_new, inertia_kgm2=inertia)


def simulated_params(scenario: Any, *, tip_payload: bool = True) -> UamParams:
    """The Table 1 parameters of the simulated robot (the nominal ones without mismatch);
    with ``tip_payload`` the unmodelled EE mass is merged into the last link.

    Raises:
        ParameterError: a changed value the model rejects (named by its library field).
    """
    nominal = scenario.uam_params()
    mm = _mismatch(scenario)
    if mm is None:
        return nominal
    links = [_link_params(lk, i, mm) for i, lk in enumerate(nominal.links)]
    if mm.ee_payload_kg and tip_payload:
        links[-1] = _with_tip_mass(links[-1], mm.ee_payload_kg)
    absolute = {k: getattr(mm, k) for k in ("uav_mass_kg", "uav_inertia_kgm2", "mount_x_m",
                                            "mount_z_m") if getattr(mm, k) is not None}
    return replace(nominal, links=tuple(links), **absolute)


def _scaled(inertia: pin.Inertia, s: float) -> pin.Inertia:
    """The body inertia with mass and rotational inertia times ``s`` (same CoM)."""
    return pin.Inertia(inertia.mass * s, inertia.lever.copy(), inertia.inertia * s)


def simulated_robot(scenario: Any, robot: RobotModel) -> RobotModel:
    """The robot the validation simulator integrates: ``robot`` (the IK's nominal model)
    itself without mismatch; else a copy whose body inertias are changed. A Table 1 model
    is rebuilt from :func:`simulated_params` (link fields and scales, UAV and mount); any
    other model's arm bodies (the rigid body of each arm joint, fixed links merged) are
    scaled (``arm_mass_scale``, ``link_mass_scale``) and the UAV body (the root joint's)
    takes ``uav_mass_kg`` with its rotational inertia scaled by the same ratio. Then, for
    every model, the CoMs move (``link_com_offset_m``, m, joint frame) and
    ``ee_payload_kg`` is added as a point mass at the EE frame.

    Raises:
        ParameterError: a link index beyond the arm.
    """
    mm = _mismatch(scenario)
    if mm is None:
        return robot
    _check_indices(mm, robot.n)
    if scenario.model.source == "table1":

        robot = scenario.build_robot(simulated_params(scenario, tip_payload=False))
        model = robot.model.copy()
    else:
        model = robot.model.copy()
        for i, joint in enumerate(robot.arm):
            s = (mm.arm_mass_scale or 1.0) * (mm.link_mass_scale or {}).get(i, 1.0)
            if s != 1.0:
                model.inertias[joint.joint_id] = _scaled(model.inertias[joint.joint_id], s)
        if mm.uav_mass_kg is not None:
            body = model.inertias[robot.uav_joint]
            model.inertias[robot.uav_joint] = _scaled(body, mm.uav_mass_kg / body.mass)
    _offset_coms(model, robot, mm)
    if mm.ee_payload_kg:
        fr = model.frames[robot.ee_frame]
        model.appendBodyToJoint(fr.parentJoint, pin.Inertia(
            mm.ee_payload_kg, fr.placement.translation.copy(), np.zeros((3, 3))),
            pin.SE3.Identity())
    return replace(robot, model=model)


def _offset_coms(model: pin.Model, robot: RobotModel, mm: Any) -> None:
    """Move the CoM of each arm body in ``link_com_offset_m`` by its offset (m, joint frame;
    the rotational inertia about the CoM kept), in ``model``."""
    for i, d in (mm.link_com_offset_m or {}).items():
        jid = robot.arm[i].joint_id
        b = model.inertias[jid]
        model.inertias[jid] = pin.Inertia(b.mass, b.lever + np.asarray(d, float),
                                          b.inertia.copy())


def _check_indices(mm: Any, n: int) -> None:
    for name in ("link_mass_scale", "link_com_offset_m", "links"):
        for i in getattr(mm, name) or {}:
            if i >= n:
                raise ParameterError(f"validation.model.{name}.{i}", i,
                                     f"an arm link index 0 .. {n - 1} ({n} arm joints)")


def model_record(scenario: Any, nominal: UamParams | RobotModel,
                 simulated: UamParams | RobotModel) -> dict[str, Any]:
    """The summary's record of both models: the mismatch as given and, for each model,
    the UAV and arm link masses (kg) and the total mass (kg)."""
    mm = scenario.validation.model
    return {"mismatch": None if mm is None else mm.model_dump(mode="json", exclude_none=True),
            "nominal": _masses(nominal), "simulated": _masses(simulated)}


def _masses(m: UamParams | RobotModel) -> dict[str, Any]:
    if isinstance(m, UamParams):
        return {"uav_mass_kg": m.uav_mass_kg,
                "link_mass_kg": [lk.mass_kg for lk in m.links],
                "link_com_m": [lk.com_m for lk in m.links],
                "total_mass_kg": m.total_mass_kg}
    inert = m.model.inertias
    return {"uav_mass_kg": float(inert[m.uav_joint].mass),
            "link_mass_kg": [float(inert[j.joint_id].mass) for j in m.arm],
            "link_com_m": [inert[j.joint_id].lever.tolist() for j in m.arm],
            "total_mass_kg": m.total_mass_kg}
