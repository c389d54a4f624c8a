"""Cost of the actuator rows per step beside the QP step without them (issue 18, Performance).

Plans a spatial scenario (default the 7-DOF arm's limited circle with servos, qp-daqp) with
the actuator rows of the QP (``joint_effort_limits``: the joint-effort and the static-torque
rows, and with ``--tau-rate`` the reaction-torque rate rows; uamqp.qp.actuators), the
efforts ``--effort-Nm`` on every arm joint the model gives none (0: the model's only), and
on every state also runs the same QP step without them, the two back to back in alternating
order (scripts/profile_collision_rows.py's timing). Prints medians and p90 in us and the
ratio of medians (timings on a shared machine: only the ratio means anything).

    python scripts/profile_actuator_rows.py [--scenario S.yaml] [--effort-Nm 0.7]
        [--tau-rate 20] [--rounds 3]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from profile_collision_rows import timed_plan

from uamqp import load_scenario, make_method
from uamqp.methods import known_method_names
from uamqp.runner import prepare

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario",
                    default=str(ROOT / "scenarios/spatial/arm7_qp_limits_circle_servos.yaml"))
    ap.add_argument("--effort-Nm", type=float, default=0.7,
                    help="effort of every joint the model gives none (0: the model's only)")
    ap.add_argument("--tau-rate", type=float, default=None, help="tau_rate_max_Nm_s")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario(args.scenario, methods=known_method_names())
    robot, th0, traj, payload = prepare(sc)
    if args.effort_Nm > 0:  # 0: the model's efforts only
        robot = robot.with_limits({j.name: {"effort_Nm": args.effort_Nm} for j in robot.arm
                                   if not math.isfinite(j.effort_Nm)})
    base = {k: v for k, v in dict(sc.method.options).items()
            if k not in ("joint_effort_limits", "tau_rate_max_Nm_s")}
    rows = dict(base, joint_effort_limits=True)
    if args.tau_rate is not None:
        rows["tau_rate_max_Nm_s"] = args.tau_rate
    name, task, dt = sc.method.name, sc.task_spec(), sc.ik.dt_s
    case = (sc, robot, th0, traj, payload)
    plain_us, with_us, st_with = [], [], []
    backend_us = {"plain": [0.0], "with": [0.0]}
    for _ in range(args.rounds):
        plain_m, with_m = (make_method(name, robot, task, dt, o) for o in (base, rows))
        for key, m in (("plain", plain_m), ("with", with_m)):
            timed_backend(m, backend_us[key])
        timed_plan(*case, plain_m, with_m, plain_us, with_us, st_with)
    plain, with_ = np.array(plain_us), np.array(with_us)
    named = sum(("joint torque" in s) or ("torque rate" in s) for s in st_with)
    print(f"{sc.name}, {name}: {args.rounds} x {len(plain) // args.rounds} steps each, "
          f"actuator options {sorted(set(rows) - set(base))}; steps naming an actuator row "
          f"{named}")
    for label, x in (("QP step without rows", plain), ("QP step with rows   ", with_)):
        print(f"{label}: median {np.median(x):7.1f} us, p90 {np.percentile(x, 90):7.1f} us")
    print(f"ratio of medians: step with / without rows {np.median(with_) / np.median(plain):.2f}")
    extra = (with_.sum() - plain.sum()) / len(plain)
    back = (backend_us["with"][0] - backend_us["plain"][0]) / len(plain)
    print(f"mean extra per step {extra:.1f} us, of which the backend solving the larger QP "
          f"{back:.1f} us ({backend_us['with'][0] / len(with_):.1f} vs "
          f"{backend_us['plain'][0] / len(plain):.1f} us per step)")


def timed_backend(method, total_us: list) -> None:
    """Adds the wall time of every call of ``method``'s first backend to ``total_us[0]``."""
    be = method.qp.backends[0]
    solve = be.solve

    def timed():
        t0 = time.perf_counter()
        out = solve()
        total_us[0] += (time.perf_counter() - t0) * 1e6
        return out

    be.solve = timed


if __name__ == "__main__":
    main()
