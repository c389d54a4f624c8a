"""Run uamqp's 3-D controller on your own aerial manipulator, from its URDF, in your own loop.

The URDF's root link is the UAV (a free-flyer joint is added; its inertial origin is the UAV
CoG); every other movable joint is an arm joint. The QP tracks a 3-D line with the reaction
torque bounded on all three body axes and every joint limit kept. The "robot" here is
uamqp's 3-D validation simulator; on hardware, ``q, v`` would come from your estimator and
``result.dq`` would go to the joint velocity servos.

    python examples/own_urdf_robot.py [URDF EE_FRAME] [--method qp-daqp] [--duration 4]

Without a URDF it uses the Hextilt hexarotor of example-robot-data (pip install
"uamqp[robots]").
"""

from __future__ import annotations

import argparse

import numpy as np

from uamqp import (
    ClosedLoopController,
    HoverPidParams,
    PidGains,
    RobotState,
    SimulationSettings,
    TaskSpec,
    ValidationSimulator,
    example_robot,
    line_3d,
    load_urdf,
    make_method,
)


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("urdf", nargs="?", help="your URDF (default: the Hextilt)")
    ap.add_argument("ee_frame", nargs="?", help="its end-effector frame")
    ap.add_argument("--method", default="qp-daqp", help="gj, egj, qp-<backend>, fixed-base, pink")
    ap.add_argument("--duration", type=float, default=4.0, help="task duration, s")
    args = ap.parse_args(argv)
    if args.urdf:
        robot = load_urdf(args.urdf, args.ee_frame)
    else:
        robot = example_robot("hextilt_flying_arm_5")
    robot = robot.with_limits({name: {"dq_max": 3.0} for name in robot.arm_names})

    theta0 = np.clip(np.full(robot.n, 0.3), robot.q_min + 0.1, robot.q_max - 0.1)
    start = RobotState(robot).update(robot.configuration(theta0))
    path = line_3d(start.ee, (0.04, 0.02, 0.02), T_half=args.duration / 2, t_a=0.4)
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
