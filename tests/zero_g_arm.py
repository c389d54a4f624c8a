"""The test robot of the blow-up cases: a UAV + 3-joint arm (yaw, pitch, pitch) with 3 rad/s
velocity limits in zero gravity, and an EE path running 0.6 m past its reach (the user-loop
case of issue 15; tests/test_blowup_status.py, test_fast_path.py, test_fast_control.py)."""

from __future__ import annotations

import numpy as np

import uamqp
from uamqp.robot.state import RobotState

LIMIT = 3.0  # rad/s, every joint
THETA0 = (0.3, -0.6, 0.5)  # rad, the start posture


def arm3(base: str = "free_flyer") -> uamqp.RobotModel:
    axes = ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (0.0, -1.0, 0.0))  # yaw, then pitch, pitch
    links = tuple(uamqp.LinkSpec3D(axis=axis, offset_xyz_m=(0.0, 0.0, -length), mass_kg=0.3,
                                   com_xyz_m=(0.0, 0.0, -0.06), inertia_kgm2=(2e-4,) * 3,
                                   dq_max=LIMIT)
                  for axis, length in zip(axes, (0.0, 0.15, 0.15)))
    spec = uamqp.ParametricUam(links=links, ee_xyz_m=(0.0, 0.0, -0.12), uav_mass_kg=2.0,
                               uav_inertia_kgm2=(0.05, 0.05, 0.08), gravity_mps2=0.0,
                               name="arm3_zero_g")
    return uamqp.build_parametric(spec, base)


def past_the_reach(robot: uamqp.RobotModel):
    """(q0, the EE path from the start posture's EE, 0.6 m out and 0.3 m up in 3 s)."""
    q0 = robot.configuration(np.array(THETA0))
    ee0 = RobotState(robot).update(q0).ee
    return q0, uamqp.line_3d(ee0, (0.6, 0.0, 0.3), half_duration_s=1.5, accel_time_s=0.3)
