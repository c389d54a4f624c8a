"""Profile the QP step: median / p99 of build and solve per backend, with the KKT shortcut
(``kkt_shortcut``) on and off, on the planar paper scenario (the Table 1 robot on its
planar base) and on the 7-DOF spatial line, both through the one core (QpMethod.solve in
plan_open_loop, excluding RobotState.update), plus the bare backend call on the last step's
numbers (the floor) and how often the shortcut answered.

    python scripts/profile_qp_step.py [--planar S.yaml] [--spatial S.yaml] [--methods ...]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from uamqp import load_scenario, make_method, plan_open_loop
from uamqp.methods import available_methods, known_method_names
from uamqp.runner import hover_for, prepare

ROOT = Path(__file__).resolve().parent.parent


def _run(sc, name, opts):
    """Plan the scenario with method ``name``; returns (method, plan, steps, (shortcut
    answers, solves))."""
    robot, th0, traj, payload = prepare(sc)
    task = sc.task_spec()
    m = make_method(name, robot, task, sc.ik.dt_s, opts)
    solve, hits = m.solve, [0, 0]

    def counted(*args):
        out = solve(*args)
        hits[0] += out.info.get("qp_shortcut", 0.0) > 0
        hits[1] += 1
        return out

    m.solve = counted
    plan = plan_open_loop(m, robot, traj, th0, task=task, options=sc.plan_options(),
                          hover=hover_for(sc, robot, th0), payload=payload)
    return m, plan, plan.steps_completed, tuple(hits)


def _bare(m, reps: int = 2000) -> float:
    be = m.qp.backends[0]
    be.solve()
    t0 = time.perf_counter()
    for _ in range(reps):
        be.solve()
    return (time.perf_counter() - t0) / reps * 1e6


def _row(label, m, plan, K, shortcut_hits):
    b = np.asarray(plan.build_time_s[:K]) * 1e6
    s = np.asarray(plan.solve_time_s[:K]) * 1e6
    tot = b + s
    bare = _bare(m) if hasattr(m, "qp") else float("nan")
    st, c = np.unique(plan.status[:K], return_counts=True)
    counts = ", ".join(f"{k} {v}" for k, v in zip(st, c))
    hits = f"{shortcut_hits[0]}/{shortcut_hits[1]}" if hasattr(m, "qp") else "-"
    print(f"{label:26s} {np.median(b):7.1f} {np.median(s):7.1f} {np.median(tot):7.1f} "
          f"{np.percentile(tot, 99):7.1f} {bare:7.1f} {hits:>9s}   {counts}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planar", default=str(ROOT / "scenarios/paper/s6_egj_line.yaml"))
    ap.add_argument("--spatial", default=str(ROOT / "scenarios/spatial/arm7_egj_line.yaml"))
    ap.add_argument("--methods", default="qp-daqp,qp-quadprog,qp-proxqp,qp-osqp")
    a = ap.parse_args()
    print(f"{platform.processor() or platform.machine()}, python {platform.python_version()}")
    head = (f"{'method':26s} {'build':>7s} {'solve':>7s} {'step':>7s} {'p99':>7s} "
            f"{'bare':>7s} {'shortcut':>9s}   statuses   (us, medians; bare = backend.solve() "
            f"alone; shortcut = steps the KKT shortcut answered)")
    names = available_methods()
    for kind, path in (("planar", a.planar), ("spatial", a.spatial)):
        sc = load_scenario(Path(path), methods=known_method_names())
        base = dict(sc.method.options) if sc.method.name.startswith("qp-") else {}
        print(f"\n{kind}: {Path(path).name}\n{head}")
        ref, ref_opts = "egj", {"singular_condition": sc.method.singular_condition}
        _run(sc, ref, ref_opts)  # warm-up
        _row(ref, *_run(sc, ref, ref_opts))
        for name in a.methods.split(","):
            if name not in names:
                print(f"{name:26s} not installed")
                continue
            for fast in (True, False):
                opts = {**base, "kkt_shortcut": fast}
                _run(sc, name, opts)  # warm-up
                _row(f"{name} shortcut={'on' if fast else 'off'}", *_run(sc, name, opts))


if __name__ == "__main__":
    main()
