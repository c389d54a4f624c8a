"""Library objects of a spatial scenario: the :class:`~uamqp.robot.model.RobotModel` of
``model``, the initial arm coordinates of ``initial`` (with the 3-D balanced start), and the
3-D EE path of ``trajectory``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from uamqp.errors import ParameterError
from uamqp.robot.initial import balance_joints, balanced_last_joint
from uamqp.robot.model import RobotModel
from uamqp.trajectories.spatial import SpatialTrajectory, circle_3d, line_3d, load_picking_3d


def _path(base_dir: str | None, p: str) -> str:
    path = Path(p).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return str(path)


def build_robot(scenario, params=None) -> RobotModel:
    """The RobotModel of ``scenario.model`` (any source), with its joint-limit overrides;
    ``params`` (:class:`~uamqp.robot.table1.UamParams`) replaces the Table 1 model's own
    (the simulated robot of a mismatch, :mod:`uamqp.scenarios.mismatch`).

    Raises:
        ModelError: a URDF or robot package problem; ParameterError: a bad value.
    """
    from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_spec

    m, base_dir = scenario.model, scenario._base_dir
    src = m.source
    cw = None if m.counterweight is None else LinkSpec3D(**m.counterweight.model_dump(),
                                                          parent=-1)
    if src == "table1":
        params = params or scenario.uam_params()
        keys = [f"model.links.{i}" for i in range(len(params.links))] + ["model.counterweight"]
        robot = build_parametric(paper_spec(params, cw), m.base_kind, keys)
    elif src == "arm":
        inertia = (m.uav_inertia_matrix_kgm2 if m.uav_inertia_matrix_kgm2 is not None
                   else (m.uav_inertia_kgm2,) * 3)
        links = tuple(LinkSpec3D(**lk.model_dump()) for lk in m.arm) + ((cw,) if cw else ())
        spec = ParametricUam(
            links=links, ee_xyz_m=m.ee_xyz_m or (0.0, 0.0, 0.0), uav_mass_kg=m.uav_mass_kg,
            uav_inertia_kgm2=inertia,
            mount_xyz_m=(m.mount.xyz_m if m.mount else (0.0, 0.0, 0.0)),
            mount_rpy_rad=(m.mount.rpy_rad if m.mount else (0.0, 0.0, 0.0)),
            gravity_mps2=m.gravity_mps2, name=scenario.name, ee_link=len(m.arm) - 1)
        keys = [f"model.arm.{i}" for i in range(len(m.arm))] + ["model.counterweight"]
        robot = build_parametric(spec, m.base_kind, keys)
    elif src == "urdf":
        from uamqp.robot.urdf import load_urdf

        robot = load_urdf(_path(base_dir, m.urdf), m.ee_frame, name=scenario.name)
    elif src == "uav_urdf":
        from uamqp.robot.urdf import load_urdf_pair

        robot = load_urdf_pair(_path(base_dir, m.uav_urdf), _path(base_dir, m.arm_urdf),
                               mount_xyz_m=m.mount.xyz_m, mount_rpy_rad=m.mount.rpy_rad,
                               ee_frame=m.ee_frame, name=scenario.name)
    else:
        from uamqp.robot.library import example_robot

        robot = example_robot(m.example_robot)
    if src != "table1" and src != "arm":
        robot = _with_gravity(robot, m.gravity_mps2)
    if m.joint_limits:
        robot = robot.with_limits({k: v.overrides() for k, v in m.joint_limits.items()})
    return robot


def _with_gravity(robot: RobotModel, g: float) -> RobotModel:
    robot.model.gravity = pin.Motion(np.array([0.0, 0.0, -g]), np.zeros(3))
    return robot


def initial_theta(scenario, robot: RobotModel) -> np.ndarray:
    """(n,) initial arm coordinates: as given, or with the Table 1 one-angle balance (Sec. 3,
    :func:`~uamqp.robot.initial.balanced_last_joint`), or with ``balance_joints`` solved for
    the 3-D balanced start (:func:`~uamqp.robot.initial.balance_joints`); a counterweight
    starts centred.

    Raises:
        ParameterError: wrong count or outside the limits; ConfigurationError: no balance.
    """
    ini = scenario.initial
    q = np.asarray(ini.q_rad, dtype=float)
    cw = (0.0,) if scenario.model.counterweight is not None else ()
    if scenario.model.source == "table1" and ini.solve_last_for_balance:
        return balanced_last_joint(robot, q, cw)
    q = np.append(q, cw)
    if q.size != robot.n:
        raise ParameterError("initial.q_rad", list(ini.q_rad),
                             f"{robot.n} coordinates for the arm joints "
                             f"{', '.join(robot.arm_names)}")
    if ini.balance_joints:
        q = balance_joints(robot, q, [j - 1 for j in ini.balance_joints])
    lo, hi = robot.q_min, robot.q_max
    for i, (qi, a, b) in enumerate(zip(q, lo, hi)):
        if not a <= qi <= b:
            raise ParameterError(f"initial.q_rad.{i}", float(qi),
                                 f"within the limits [{a:g}, {b:g}] of {robot.arm[i].name}")
    return q


def make_spatial_trajectory(scenario, start: np.ndarray) -> SpatialTrajectory:
    """The 3-D EE path of ``scenario.trajectory`` from the initial EE position ``start`` (3,)."""
    from uamqp.scenarios.schema import CircleSpec, LineSpec

    tr = scenario.trajectory
    if isinstance(tr, LineSpec):
        return line_3d(start, tr.displacement_m, T_half=tr.half_duration_s, t_a=tr.accel_time_s)
    if isinstance(tr, CircleSpec):
        return circle_3d(start, tr.normal, tr.direction, diameter=tr.diameter_m,
                         T=tr.duration_s, t_a=tr.accel_time_s)
    payload = scenario.payload_params()
    return load_picking_3d(
        start, tr.displacement_m, T_forward=tr.forward_duration_s, t_rest_end=tr.rest_until_s,
        t_grasp=payload.grasp_time_s, t_contact_free=tr.contact_free_s, t_fast_end=tr.end_s,
        t_a=tr.accel_time_s, lift_m=payload.spring_deflection_m(scenario.model.gravity_mps2))
