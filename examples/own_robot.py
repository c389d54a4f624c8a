"""Run uamqp's controller on your own arm, from Python, in your own control loop.

A 4-link arm with non-identical links (build it from your CAD numbers) on the planar base,
zero reaction torque held by the QP with joint limits, the EE tracking a line. The "robot"
here is uamqp's validation simulator; on hardware, ``q, v`` would come from your estimator
and ``result.dq`` would go to the joint velocity servos.

    python examples/own_robot.py [--method qp-daqp] [--duration 5]
"""

from __future__ import annotations

import argparse

import numpy as np

import uamqp
from uamqp import LinkSpec3D, ParametricUam


def my_arm() -> uamqp.RobotModel:
    """Links along -z from the mount, joint axes along -y (the x-z plane); SI units."""
    def link(mass, length_prev, com, inertia, **limits):
        return LinkSpec3D(axis=(0.0, -1.0, 0.0), offset_xyz_m=(0.0, 0.0, -length_prev),
                          mass_kg=mass, com_xyz_m=(0.0, 0.0, -com),
                          inertia_kgm2=(inertia,) * 3, **limits)
    links = (link(0.6, 0.0, 0.05, 4e-4), link(0.5, 0.12, 0.06, 3e-4),
             link(0.4, 0.12, 0.05, 2e-4, q_min=-2.0, q_max=2.0), link(0.3, 0.10, 0.04, 1e-4))
    spec = ParametricUam(links=links, ee_xyz_m=(0.0, 0.0, -0.08), uav_mass_kg=3.5,
                         uav_inertia_kgm2=(0.3, 0.3, 0.3), mount_xyz_m=(0.0, 0.0, -0.05),
                         name="my_arm")
    return uamqp.build_parametric(spec, "planar")


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="qp-daqp", help="any name from `uamqp methods`")
    ap.add_argument("--duration", type=float, default=5.0, help="task duration, s")
    args = ap.parse_args(argv)

    robot = my_arm()
    theta0 = uamqp.balanced_last_joint(robot, [0.5, -1.4, 1.2])  # arm CoG below the UAV CoG
    ee0 = uamqp.RobotState(robot).update(robot.configuration(theta0)).ee
    path = uamqp.line_3d(ee0, (0.06, 0.0, 0.04), T_half=args.duration / 2)
    task = uamqp.TaskSpec.default_for(robot.base)  # EE x, z and zero torque about pitch
    dt = 1e-3
    options = {"torque_mode": "hard"} if args.method.startswith("qp-") else {}
    method = uamqp.make_method(args.method, robot, task, dt, options)
    ctrl = uamqp.ClosedLoopController(robot, method, path, task=task, dt_s=dt,
                                      ee_feedback_gain_per_s=50.0)
    ctrl.reset()
    sim = uamqp.ValidationSimulator(robot, uamqp.SimulationSettings(mode="pid"))
    statuses: dict[str, int] = {}

    def control_step(k, t, q, v, dq_applied):
        # q (nq,), v (nv,): the full Pinocchio state your estimator provides
        result = ctrl.step(t, q, v, dq_applied)
        statuses[result.status.value] = statuses.get(result.status.value, 0) + 1
        return result.dq if result.status.usable else None  # None stops the run

    record, steps = sim.run_closed_loop(control_step, theta0, duration_s=path.duration_s,
                                        control_dt_s=dt,
                                        desired=lambda ts: path.sample_many(ts)[0])
    m = record.metrics()
    th = record.theta
    m["max_limit_violation_rad"] = float(max(0.0, np.max(th - robot.q_max),
                                             np.max(robot.q_min - th)))
    print(f"{args.method}: {steps} steps, statuses {statuses}")
    for key in ("max_ee_error_m", "max_reaction_torque_Nm", "max_base_dx_m",
                "max_base_phi_rad", "max_limit_violation_rad"):
        print(f"  {key:<24} {m[key]:.3g}")
    return m


if __name__ == "__main__":
    main()
