"""The QP under joint limits: where the exact method runs a joint past its limit, the QP keeps
every limit and gives up only as much zero reaction torque as the limit forces.

The shipped case ``qp/qp_egj_limits_3dof`` is the paper's Sec. 6.2 line with the wrist limited
to +-2.0 rad; the extended generalized Jacobian (``egj``) drives it to about 2.25 rad. The
same scenario runs with both methods (the ``--method`` of ``uamqp run``).

    python examples/qp_limits.py [--duration 5]
"""

from __future__ import annotations

import argparse

import numpy as np
import yaml

import uamqp


def main(argv: list[str] | None = None) -> dict[str, dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, help="task duration, s (default: the file's)")
    ap.add_argument("--qp", default="qp-proxqp", help="the QP backend (uamqp methods)")
    args = ap.parse_args(argv)

    scenario = uamqp.load_scenario("qp/qp_egj_limits_3dof")
    if args.duration:
        data = scenario.resolved()
        data["trajectory"].update(half_duration_s=args.duration / 2,
                                  accel_time_s=min(0.4, args.duration / 5))
        scenario = uamqp.load_scenario(yaml.safe_dump(data))

    out = {}
    for method in ("egj", args.qp):  # the scenario's QP options apply to any qp-<backend>
        run = uamqp.run_scenario(scenario, method=method)
        wrist = np.abs(run.sim.theta[:, 2]).max()  # simulated joint 3, rad
        s = out[method] = {**run.summary, "max_wrist_rad": float(wrist)}
        print(f"{method:<10} {run.status:<10} |q3| max {wrist:.3f} rad (limit "
              f"{run.robot.q_max[2]:.2f}), limit violation "
              f"{s['max_position_limit_violation_rad']:.3g} rad, reaction torque "
              f"{s['max_reaction_torque_Nm']:.2g} N m, steps {s.get('step_status_counts')}")
    return out


if __name__ == "__main__":
    main()
