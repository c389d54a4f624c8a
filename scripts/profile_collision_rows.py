"""Cost of the collision rows per step beside the QP step without them (issue 18, item 6).

Plans a spatial scenario (default the 7-DOF line, qp-daqp) and, on every state the QP
step sees, also computes the velocity-damper rows (uamqp.qp.collision.CollisionLimit:
broad phase over every pair, GJK distance and Jacobian for the pairs within d_i) of a
hexarotor body with six rotor disks (tests/test_collision.py's geometry), capsules of
25 mm on the arm and a ground plane. Prints the median and p90 of each, in us, in one
process (timings on a shared machine: only the ratio means anything).

    python scripts/profile_collision_rows.py [--scenario S.yaml] [--method qp-daqp]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from uamqp import load_scenario, make_method, plan_open_loop
from uamqp.methods import known_method_names
from uamqp.qp.collision import CollisionLimit
from uamqp.robot.collision import CollisionModel
from uamqp.runner import hover_for, prepare

ROOT = Path(__file__).resolve().parent.parent
UAV = {"body": {"type": "cylinder", "radius_m": 0.12, "length_m": 0.08},
       "rotors": [{"xyz_m": [0.3 * math.cos(a), 0.3 * math.sin(a), 0.03], "radius_m": 0.12}
                  for a in np.arange(6) * math.pi / 3]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/spatial/arm7_egj_line.yaml"))
    ap.add_argument("--method", default="qp-daqp")
    ap.add_argument("--influence-m", type=float, default=0.05)
    args = ap.parse_args()
    sc = load_scenario(args.scenario, methods=known_method_names())
    robot, th0, traj, payload = prepare(sc)
    cm = CollisionModel.from_robot(robot, q0=robot.configuration(th0), uav=UAV,
                                   link_radius_m=0.025, ground_z_m=-1.0)
    limit = CollisionLimit(cm, influence_m=args.influence_m, safety_m=0.01)
    m = make_method(args.method, robot, sc.task_spec(), sc.ik.dt_s, {})
    solve, qp_us, col_us, n_rows = m.solve, [], [], []

    def timed(state, *rest):
        out = solve(state, *rest)
        qp_us.append((out.build_time_s + out.solve_time_s) * 1e6)
        t0 = time.perf_counter()
        rows = limit.compute_qp_inequalities(state, m.rows, sc.ik.dt_s)
        col_us.append((time.perf_counter() - t0) * 1e6)
        n_rows.append(0 if rows is None else len(rows.h))
        return out

    m.solve = timed
    plan_open_loop(m, robot, traj, th0, task=sc.task_spec(), options=sc.plan_options(),
                   hover=hover_for(sc, robot, th0), payload=payload)
    qp, col = np.array(qp_us), np.array(col_us)
    print(f"{sc.name}, {args.method}: {len(qp)} steps, {len(cm.pairs)} pairs checked, "
          f"{len(cm.excluded)} excluded, rows per step median {int(np.median(n_rows))} "
          f"(max {max(n_rows)})")
    print(f"QP step (build + solve): median {np.median(qp):.1f} us, p90 "
          f"{np.percentile(qp, 90):.1f} us")
    ratio = np.median(col) / np.median(qp)
    print(f"collision rows:          median {np.median(col):.1f} us, p90 "
          f"{np.percentile(col, 90):.1f} us  (ratio of medians {ratio:.2f})")


if __name__ == "__main__":
    main()
