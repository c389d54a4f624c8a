"""placo's whole IK step on a scenario's robot: the compiled reference line of ``uamqp bench``.

placo (C++ core, Python bindings, ``placo`` 0.10.2 on PyPI) solves the same EE position task
(the scenario's path, its task axes) under the same joint position and velocity limits, with
the UAV base free and **no momentum rows** (no zero-reaction-torque row, no hover model): it
is a timing reference for a compiled IK step, not the same problem. placo pins
``pin==3.8.0`` while uamqp runs on the Pinocchio of its own environment, so the step is timed
in a separate interpreter (``--placo-python``; the current one when it imports placo) by
:mod:`uamqp.reports.placo_worker`, which imports nothing of uamqp.

The robot reaches placo as URDF text written from uamqp's own Pinocchio model
(:func:`robot_urdf`), so parametric robots, URDF pairs and one-file URDFs are all the same
bodies, joint axes, placements and limits.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from functools import cache
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from uamqp.robot.model import RobotModel
from uamqp.runner import prepare
from uamqp.scenarios import Scenario

LABEL = "placo (compiled reference)"
NOTE = "placo: same EE position task and joint limits, base free, no momentum rows"
EE_LINK = "uamqp_ee"
PLACO_HINT = ("not installed: placo 0.10.2 pins pin==3.8.0, so give it its own environment "
              "(python -m venv .placo && .placo/bin/pip install placo==0.10.2) and pass "
              "--placo-python .placo/bin/python")
WORKER = Path(__file__).with_name("placo_worker.py")
_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0), "JointModelPX": (1.0, 0.0, 0.0),
         "JointModelPY": (0.0, 1.0, 0.0), "JointModelPZ": (0.0, 0.0, 1.0)}
_TIMEOUT_S = 900.0


class NotApplicable(Exception):
    """The scenario's robot or task cannot be given to placo (the message says why)."""


def _origin(M: pin.SE3) -> str:
    xyz = " ".join(repr(float(x)) for x in M.translation)
    rpy = " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(M.rotation))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _inertial(I: pin.Inertia) -> str:
    m = max(float(I.mass), 1e-9)
    J = I.inertia
    return (f'<inertial><origin xyz="{" ".join(repr(float(x)) for x in I.lever)}" rpy="0 0 0"/>'
            f'<mass value="{m!r}"/><inertia ixx="{J[0, 0]!r}" ixy="{J[0, 1]!r}" '
            f'ixz="{J[0, 2]!r}" iyy="{J[1, 1]!r}" iyz="{J[1, 2]!r}" izz="{J[2, 2]!r}"/>'
            '</inertial>')


def _joint_axis(jm: Any) -> tuple[str, tuple[float, ...]]:
    """(URDF joint type, axis) of a one-DOF Pinocchio joint model."""
    short = jm.shortname()
    if short in _AXES:
        return ("prismatic" if short.startswith("JointModelP") else "revolute"), _AXES[short]
    if short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        kind = "prismatic" if "Prismatic" in short else "revolute"
        return kind, tuple(float(a) for a in jm.extract().axis)
    if short.startswith("JointModelRUB"):
        return "continuous", _AXES["JointModelR" + short[-1]]
    raise NotApplicable(f"joint model {short} has no URDF form here")


def robot_urdf(robot: RobotModel) -> str:
    """URDF text of ``robot``'s arm on its UAV body (free-flyer root dropped: placo adds its
    own), every joint with uamqp's limits, and the EE frame as the fixed link ``uamqp_ee``.

    Raises:
        NotApplicable: a planar base, or a joint without a one-DOF URDF form.
    """
    if robot.base != "free_flyer":
        raise NotApplicable("placo needs a free-flying base (this robot is planar)")
    m = robot.model
    arm = {j.joint_id: j for j in robot.arm}
    parts = [f'<robot name={quoteattr(robot.name)}>']
    for i in range(robot.uav_joint, m.njoints):
        parts.append(f'<link name="uamqp_body_{i}">{_inertial(m.inertias[i])}</link>')
        if i == robot.uav_joint:
            continue
        if i not in arm:
            raise NotApplicable(f"joint {m.names[i]} is not an arm joint")
        kind, axis = _joint_axis(m.joints[i])
        j = arm[i]
        lim = (f'<limit lower="{j.q_min!r}" upper="{j.q_max!r}" velocity="{j.dq_max!r}" '
               'effort="1000"/>') if kind != "continuous" else (
               f'<limit velocity="{j.dq_max!r}" effort="1000"/>')
        parts.append(f'<joint name={quoteattr(m.names[i])} type="{kind}">'
                     f'<parent link="uamqp_body_{m.parents[i]}"/>'
                     f'<child link="uamqp_body_{i}"/>{_origin(m.jointPlacements[i])}'
                     f'<axis xyz="{" ".join(repr(a) for a in axis)}"/>{lim}</joint>')
    f = m.frames[robot.ee_frame]
    parts.append(f'<link name="{EE_LINK}"/><joint name="uamqp_ee_fixed" type="fixed">'
                 f'<parent link="uamqp_body_{f.parentJoint}"/><child link="{EE_LINK}"/>'
                 f'{_origin(f.placement)}</joint></robot>')
    return "".join(parts)


def placo_case(scenario: Scenario, *, repeats: int, warmup: int, gc_off: bool
               ) -> dict[str, Any]:
    """The worker's input (module docstring of :mod:`uamqp.reports.placo_worker`).

    Raises:
        NotApplicable: planar robot, orientation task, or a joint placo cannot take.
    """
    task = scenario.task_spec()
    if task.orientation:
        raise NotApplicable("the task has orientation rows (the reference line times the "
                            "position task only)")
    robot, th0, trajectory, _ = prepare(scenario)
    urdf = robot_urdf(robot)
    q0 = robot.configuration(th0)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q0)
    pin.updateFramePlacements(robot.model, data)
    T = data.oMi[robot.uav_joint].homogeneous
    joints = {}
    for j in robot.arm:
        v = q0[j.idx_q: j.idx_q + j.nq]
        joints[j.name] = float(v[0]) if j.nq == 1 else math.atan2(float(v[1]), float(v[0]))
    dt = scenario.ik.dt_s
    n_steps = int(round(trajectory.duration_s / dt))
    targets = [np.asarray(trajectory.sample(k * dt).p, dtype=float).tolist()
               for k in range(n_steps + 1)]
    return {"urdf": urdf, "ee_frame": EE_LINK, "T_world_fbase": T.tolist(),
            "joints": joints, "velocity_limits": {j.name: float(j.dq_max) for j in robot.arm},
            "axes": task.position_axes, "targets_m": targets, "dt_s": dt,
            "ee0_m": data.oMf[robot.ee_frame].translation.tolist(),
            "repeats": repeats, "warmup": warmup, "gc_off": bool(gc_off)}


@cache
def placo_python_ok(python: str) -> bool:
    """Whether ``python`` runs and imports placo."""
    try:
        out = subprocess.run([python, "-c", "import placo"], capture_output=True,
                             timeout=120, check=False)
    except (OSError, subprocess.SubprocessError):
        return False
    return out.returncode == 0


def run_placo(case: dict[str, Any], python: str | None = None) -> dict[str, Any]:
    """The worker's answer on ``case`` (step and loop times in s per step per repeat).

    Raises:
        RuntimeError: the worker failed (its stderr's last lines in the message).
    """
    exe = python or sys.executable
    out = subprocess.run([exe, str(WORKER)], input=json.dumps(case), capture_output=True,
                         text=True, timeout=_TIMEOUT_S, check=False)
    if out.returncode != 0:
        tail = " | ".join(out.stderr.strip().splitlines()[-3:])
        raise RuntimeError(f"placo worker ({exe}) exited {out.returncode}: {tail}")
    return json.loads(out.stdout)
