"""The closed loop inside your own control loop: your state estimate in, joint rates out.

Every 1 ms your loop hands the controller the measured state (the full Pinocchio ``q``,
``v``) and the rates last applied; it returns a :class:`uamqp.StepResult` whose ``dq`` goes
to the joint velocity servos. Here uamqp's validation simulator plays the robot (it calls
``control_step``); on hardware your estimator and servos take its place. The robot is the
paper's 3-DOF arm on a free-flying UAV, with zero reaction torque about all three axes.

    python examples/own_loop.py [--method egj] [--duration 4]
"""

from __future__ import annotations

import argparse

import uamqp


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="egj", help="any name from `uamqp methods`")
    ap.add_argument("--duration", type=float, default=4.0, help="task duration, s")
    args = ap.parse_args(argv)

    robot = uamqp.paper_robot(base="free_flyer")  # Table 1, 3 links, quaternion attitude
    theta0 = uamqp.balanced_last_joint(robot, [0.6, -1.7333])  # arm CoG below the UAV CoG
    ee0 = uamqp.RobotState(robot).update(robot.configuration(theta0)).ee
    path = uamqp.line_3d(ee0, (0.08, 0.0, 0.05), half_duration_s=args.duration / 2,
                         accel_time_s=min(0.4, args.duration / 5))
    task = uamqp.TaskSpec(position_axes="xz", zero_torque_axes=("pitch",))
    dt = 1e-3
    method = uamqp.make_method(args.method, robot, task, dt)
    ctrl = uamqp.ClosedLoopController(robot, method, path, task=task, dt_s=dt,
                                      ee_feedback_gain_per_s=50.0)
    ctrl.reset()
    statuses: dict[str, int] = {}

    def control_step(k, t, q, v, dq_applied):  # your 1 kHz loop body
        result = ctrl.step(t, q, v, dq_applied)
        statuses[result.status.value] = statuses.get(result.status.value, 0) + 1
        return result.dq if result.status.usable else None  # else result.reason says why

    sim = uamqp.ValidationSimulator(robot, uamqp.SimulationSettings(mode="pid", dt_s=dt))
    record, steps = sim.run_closed_loop(control_step, theta0, duration_s=path.duration_s,
                                        control_dt_s=dt,
                                        desired=lambda ts: path.sample_many(ts)[0])
    m = record.metrics()
    print(f"{args.method}: {steps} steps, statuses {statuses}")
    for key in ("max_ee_error_m", "max_reaction_torque_Nm", "max_base_dx_m"):
        print(f"  {key:<24} {m[key]:.3g}")
    return {**m, "steps": steps, "statuses": statuses}


if __name__ == "__main__":
    main()
