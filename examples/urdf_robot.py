"""Your aerial manipulator from its URDF: load it, look at it, run a task on it.

The URDF's root link is the UAV (a free-flyer joint is added; its inertial origin is the UAV
CoG); every other movable joint is an arm joint, with the URDF's limits. This uses the URDF
uamqp ships (a quadrotor with a 4-DOF arm), so it runs without any extra; pass your own.

    python examples/urdf_robot.py [URDF EE_FRAME] [--duration 2]
"""

from __future__ import annotations

import argparse
from importlib import resources

import uamqp

SHIPPED = resources.files("uamqp.robot") / "data" / "quad_arm4.urdf"

SCENARIO = """
name: my_urdf_line
model: {{urdf: "{urdf}", ee_frame: {ee}}}
initial: {{q_rad: [0.0, 0.5, -1.0, 0.4], balance_joints: [2]}}   # solve joint 2 to balance
trajectory: {{type: line, displacement_m: [0.04, 0.02, 0.02], half_duration_s: {half},
             accel_time_s: 0.2}}
task: {{position_axes: xyz, zero_torque_axes: [roll, pitch, yaw]}}   # 6 rows, 4 joints:
method: {{name: qp-proxqp, options: {{torque_mode: soft}}}}   # the QP weighs the torque rows
"""


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("urdf", nargs="?", default=str(SHIPPED), help="your URDF")
    ap.add_argument("ee_frame", nargs="?", default="gripper", help="its end-effector frame")
    ap.add_argument("--duration", type=float, default=2.0, help="task duration, s")
    args = ap.parse_args(argv)

    robot = uamqp.load_urdf(args.urdf, ee_frame=args.ee_frame)
    print(f"{robot.name}: {robot.n} arm joints, {robot.total_mass_kg:.3g} kg")
    for name, lo, hi, v in zip(robot.arm_names, robot.q_min, robot.q_max, robot.dq_max):
        print(f"  {name:<14} [{lo:+.2f}, {hi:+.2f}] rad, |dq| <= {v:.2f} rad/s")

    text = SCENARIO.format(urdf=args.urdf, ee=args.ee_frame, half=args.duration / 2)
    run = uamqp.run_scenario(uamqp.load_scenario(text))
    s = run.summary
    print(f"{run.method}: {run.status}; EE error {s['max_ee_error_m']:.2g} m, reaction "
          f"torque {s['max_reaction_torque_Nm']:.2g} N m, UAV tilt {s['max_base_tilt_rad']:.2g}"
          " rad")
    return s


if __name__ == "__main__":
    main()
