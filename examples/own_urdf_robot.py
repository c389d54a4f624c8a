"""Run uamqp's 3-D controller on your own aerial manipulator, from its URDF, in your own loop.

The URDF's root link is the UAV (a free-flyer joint is added); every other movable joint is an
arm joint. The QP tracks a 3-D line with the reaction torque bounded on all three body axes and
every joint limit kept. The "robot" is uamqp's validation simulator; on hardware, ``q, v``
come from your estimator and ``result.dq`` goes to the joint velocity servos.

    python examples/own_urdf_robot.py [URDF EE_FRAME] [--method qp-daqp] [--duration 4]
    python examples/own_urdf_robot.py --example-robot hextilt_flying_arm_5

Without a URDF it uses the quadrotor with a 4-DOF arm that uamqp ships (no extra needed);
``--example-robot`` takes a robot of example-robot-data (pip install "uamqp-ik[robots]").
"""

from __future__ import annotations

import argparse
import sys
from importlib import resources

import numpy as np

from uamqp import (
    ClosedLoopController,
    HoverPidParams,
    PidGains,
    RobotState,
    SimulationSettings,
    TaskSpec,
    UamqpError,
    ValidationSimulator,
    balance_joints,
    example_robot,
    line_3d,
    load_urdf,
    make_method,
)


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("urdf", nargs="?", help="your URDF (default: the shipped quad_arm4)")
    ap.add_argument("ee_frame", nargs="?", default="gripper", help="its end-effector frame")
    ap.add_argument("--example-robot", help="a robot of example-robot-data instead")
    ap.add_argument("--method", default="qp-daqp", help="gj, egj, qp-<backend>, fixed-base, pink")
    ap.add_argument("--duration", type=float, default=4.0, help="task duration, s")
    args = ap.parse_args(argv)
    shipped = resources.files("uamqp.robot") / "data" / "quad_arm4.urdf"
    try:
        robot = (example_robot(args.example_robot) if args.example_robot
                 else load_urdf(args.urdf or str(shipped), args.ee_frame))
    except UamqpError as e:  # a missing extra or a bad URDF: one line, no traceback
        sys.exit(f"own_urdf_robot: {e}")
    robot = robot.with_limits({name: {"dq_max": 3.0} for name in robot.arm_names})

    if args.urdf or args.example_robot:  # your start, rad
        theta0 = np.clip(np.full(robot.n, 0.3), robot.q_min + 0.1, robot.q_max - 0.1)
    else:  # the shipped arm bent, its shoulder solved so the arm CoG hangs below the UAV's
        theta0 = balance_joints(robot, np.array([0.0, 0.5, -1.0, 0.4]), [1])
    start = RobotState(robot).update(robot.configuration(theta0))
    path = line_3d(start.ee, (0.04, 0.02, 0.02), half_duration_s=args.duration / 2,
                   accel_time_s=min(0.4, args.duration / 5))
    task = TaskSpec(position_axes="xyz", zero_torque_axes=("roll", "pitch", "yaw"))
    dt = 1e-3
    options = ({"torque_mode": "bounded", "tau_max_Nm": 0.02, "ddq_max_rad_s2": 20.0}
               if args.method.startswith("qp-") else {})
    method = make_method(args.method, robot, task, dt, options)
    ctrl = ClosedLoopController(robot, method, path, task=task, dt_s=dt,
                                ee_feedback_gain_per_s=20.0)
    # a stiff hover controller for a light UAV, with the start's static moment trimmed
    trim = tuple(float(x) for x in -(start.R_B.T @ start.com_gravity_moment))
    att = PidGains(kp=4.0, kd=0.15, ki=2.0)
    hover = HoverPidParams(z=PidGains(kp=40.0, kd=13.0, ki=10.0), roll=att, pitch=att,
                           yaw=att, torque_trim_Nm=trim)
    uam = ValidationSimulator(robot, SimulationSettings(mode="pid", dt_s=dt), hover=hover)
    statuses: dict[str, int] = {}

    def control_step(k, t, q, v, dq_applied):
        # q (nq,), v (nv,): the full Pinocchio state your estimator provides
        result = ctrl.step(t, q, v, dq_applied)
        statuses[result.status.value] = statuses.get(result.status.value, 0) + 1
        return result.dq if result.status.usable else None  # None stops the run

    ctrl.reset()
    record, steps = uam.run_closed_loop(control_step, theta0, duration_s=path.duration_s,
                                        control_dt_s=dt,
                                        desired=lambda ts: path.sample_many(ts)[0])
    m = record.metrics()
    th = record.theta
    m["max_limit_violation_rad"] = float(max(0.0, np.max(th - robot.q_max),
                                             np.max(robot.q_min - th)))
    print(f"{robot.name} ({robot.n} DOF), {args.method}: {steps} steps, statuses {statuses}")
    for key in ("max_ee_error_m", "max_reaction_torque_Nm", "max_base_dx_m",
                "max_base_tilt_rad", "max_limit_violation_rad"):
        print(f"  {key:<24} {m[key]:.3g}")
    return m


if __name__ == "__main__":
    main()
