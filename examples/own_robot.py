"""Run uamqp's controller on your own arm, from Python, in your own control loop.

A 4-link arm with non-identical links (build it from your CAD numbers), zero reaction torque
held by the QP with joint limits, the EE tracking a line. The "robot" here is uamqp's
validation simulator; on hardware, ``measured_state()`` would come from your estimator and
``result.dq`` would go to the joint velocity servos.

    python examples/own_robot.py [--method qp-daqp] [--duration 5]
"""

from __future__ import annotations

import argparse

import numpy as np

from uamqp.ik.closed_loop import ClosedLoopController
from uamqp.methods import make_method
from uamqp.model import (
    LinkParams,
    UamConfiguration,
    UamParams,
    balanced_last_joint,
    build_uam_model,
)
from uamqp.simulation import SimulationSettings, ValidationSimulator
from uamqp.trajectories import LineTrajectory


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="qp-daqp", help="any name from `uamqp methods`")
    ap.add_argument("--duration", type=float, default=5.0, help="task duration, s")
    args = ap.parse_args(argv)

    links = (LinkParams(mass_kg=0.6, inertia_kgm2=4e-4, length_m=0.12, com_m=0.05),
             LinkParams(mass_kg=0.5, inertia_kgm2=3e-4, length_m=0.12, com_m=0.06),
             LinkParams(mass_kg=0.4, inertia_kgm2=2e-4, length_m=0.10, com_m=0.05,
                        q_min_rad=-2.0, q_max_rad=2.0),
             LinkParams(mass_kg=0.3, inertia_kgm2=1e-4, length_m=0.08, com_m=0.04))
    params = UamParams(uav_mass_kg=3.5, uav_inertia_kgm2=0.3, mount_z_m=-0.05, links=links)
    uam = build_uam_model(params)
    q0 = balanced_last_joint(uam, [0.5, -1.4, 1.2])  # arm CoG below the UAV CoG
    ee0 = UamConfiguration(uam).update(uam.neutral(q0)).ee.copy()
    path = LineTrajectory(start=ee0, displacement=(0.06, 0.04), T_half=args.duration / 2)

    dt = 1e-3
    method = make_method(args.method, uam, dt, extra={"torque_mode": "hard"}
                         if args.method.startswith("qp-") else None)
    ctrl = ClosedLoopController(uam, method, path, dt_s=dt, ee_feedback_gain_per_s=50.0)
    ctrl.reset()
    robot = ValidationSimulator(params, SimulationSettings(mode="pid"))
    statuses: dict[str, int] = {}

    def control_step(k, t, state, q_arm, dq_applied):
        # state = (x, z, phi, x', z', phi', PID integrators): what your estimator provides.
        result = ctrl.step(t, state[:3], state[3:6], q_arm, dq_applied)
        statuses[result.status.value] = statuses.get(result.status.value, 0) + 1
        return result.dq if result.status.usable else None  # None stops the run

    record, steps = robot.run_closed_loop(control_step, q0, duration_s=path.duration_s,
                                          control_dt_s=dt,
                                          desired=lambda ts: path.sample_many(ts)[0])
    m = record.metrics()
    qmin = np.array([lk.q_min_rad for lk in links])
    qmax = np.array([lk.q_max_rad for lk in links])
    m["max_limit_violation_rad"] = float(max(0.0, np.max(record.q - qmax),
                                             np.max(qmin - record.q)))
    print(f"{args.method}: {steps} steps, statuses {statuses}")
    for key in ("max_ee_error_m", "max_reaction_torque_Nm", "max_base_dx_m",
                "max_base_phi_rad", "max_limit_violation_rad"):
        print(f"  {key:<24} {m[key]:.3g}")
    return m


if __name__ == "__main__":
    main()
