"""Cost of the collision rows per step beside the QP step without them (issue 18, Performance).

Plans a spatial scenario (default the 7-DOF line, qp-daqp) with the velocity-damper rows of
a hexarotor body with six rotor disks (tests/test_collision.py's geometry), capsules of
25 mm on the arm and a ground plane (uamqp.qp.collision.CollisionLimit as a row limit of the
step), and on every state also runs the same QP step without them, the two back to back
in alternating order (a change of the machine's load hits both). Records the wall time of
the whole step (``method.solve``: rows, build and solve) of both and the time of the
collision rows alone. Prints medians and p90 in us and the ratios of medians (timings on a
shared machine: only the ratios mean anything).

    python scripts/profile_collision_rows.py [--scenario S.yaml] [--method qp-daqp] [--rounds 3]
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


def timed_plan(sc, robot, th0, traj, payload, plain, with_rows, plain_us: list,
               with_us: list, status: list) -> None:
    """Plan ``sc`` with ``with_rows`` driving; on every state the QP step sees, also the step
    of ``plain`` (committed with the driver's dq, so both see the same history), the two
    timed back to back in alternating order; appends wall times (us) and the statuses."""
    solve_w, solve_p, commit_w = with_rows.solve, plain.solve, with_rows.commit

    def timed(state, *rest):
        first = len(with_us) % 2 == 0
        if not first:
            t0 = time.perf_counter()
            solve_p(state, *rest)
            plain_us.append((time.perf_counter() - t0) * 1e6)
        t0 = time.perf_counter()
        out = solve_w(state, *rest)
        with_us.append((time.perf_counter() - t0) * 1e6)
        if first:
            t0 = time.perf_counter()
            solve_p(state, *rest)
            plain_us.append((time.perf_counter() - t0) * 1e6)
        status.append(out.reason if out.reason else out.status.value)
        return out

    def commit(dq):
        commit_w(dq)
        plain.commit(dq)

    with_rows.solve, with_rows.commit = timed, commit
    plain.reset()
    plan_open_loop(with_rows, robot, traj, th0, task=sc.task_spec(), options=sc.plan_options(),
                   hover=hover_for(sc, robot, th0), payload=payload)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/spatial/arm7_egj_line.yaml"))
    ap.add_argument("--method", default="qp-daqp")
    ap.add_argument("--influence-m", type=float, default=0.05)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario(args.scenario, methods=known_method_names())
    robot, th0, traj, payload = prepare(sc)
    case = (sc, robot, th0, traj, payload)
    cm = CollisionModel.from_robot(robot, q0=robot.configuration(th0), uav=UAV,
                                   link_radius_m=0.025, ground_z_m=-1.0)
    limit = CollisionLimit(cm, influence_m=args.influence_m, safety_m=0.01)
    rows_fn, rows_us, n_rows = limit.compute_qp_inequalities, [], []

    def rows_timed(*a, **k):
        t0 = time.perf_counter()
        out = rows_fn(*a, **k)
        rows_us.append((time.perf_counter() - t0) * 1e6)
        n_rows.append(0 if out is None else len(out.h))
        return out

    limit.compute_qp_inequalities = rows_timed
    plain_us, with_us, st_with = [], [], []
    for _ in range(args.rounds):
        timed_plan(*case, make_method(args.method, robot, sc.task_spec(), sc.ik.dt_s, {}),
                   make_method(args.method, robot, sc.task_spec(), sc.ik.dt_s, {},
                               row_limits=(limit,)), plain_us, with_us, st_with)
    plain, with_, rows = (np.array(x) for x in (plain_us, with_us, rows_us))
    named = sum("collision" in s for s in st_with)
    print(f"{sc.name}, {args.method}: {args.rounds} x {len(plain) // args.rounds} steps each, "
          f"{len(cm.pairs)} pairs checked, {len(cm.excluded)} excluded; collision rows per "
          f"step median {int(np.median(n_rows))} (max {max(n_rows)}), steps naming a pair "
          f"{named}")
    for label, x in (("QP step without rows", plain), ("QP step with rows   ", with_),
                     ("collision rows alone", rows)):
        print(f"{label}: median {np.median(x):7.1f} us, p90 {np.percentile(x, 90):7.1f} us")
    print(f"ratio of medians: step with / without rows {np.median(with_) / np.median(plain):.2f}"
          f", rows alone / step without {np.median(rows) / np.median(plain):.2f}")


if __name__ == "__main__":
    main()
