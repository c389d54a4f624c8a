"""Profile the QP step: median / p99 of build and solve per backend, with the KKT shortcut
(``kkt_shortcut``) on and off, on a planar scenario (QpMethod) and on the 7-DOF spatial
line (QpMethod.solve, excluding RobotState.update), plus the bare backend call on the
last step's numbers (the floor) and how often the shortcut answered.

    python scripts/profile_qp_step.py [--planar S.yaml] [--spatial S.yaml] [--methods ...]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from uamqp.core.methods import CORE_METHODS, make_method
from uamqp.core.planner import plan_open_loop
from uamqp.ik.planner import plan_open_loop
from uamqp.methods import available_methods, known_method_names, make_method, register_core_methods
from uamqp.runner import prepare
from uamqp.scenarios import load_scenario
from uamqp.runner import core_task, hover_for, prepare

register_core_methods()  # the qp-<backend> names of the core registry

ROOT = Path(__file__).resolve().parent.parent


def _planar(sc, name, opts):
    uam, q0, traj, payload = prepare(sc)
    m = make_method(name, uam, sc.ik.dt_s, sc.exact_options(), opts)
    plan = plan_open_loop(m, uam, traj, q0, options=sc.plan_options(), hover=sc.hover_params(),
                          payload=payload)
    return m, plan, plan.steps_completed


def _spatial(sc, name, opts):
    robot, th0, traj, payload = prepare(sc)
    m = make_method(name, robot, core_task(sc), sc.ik.dt_s, opts)
    plan = plan_open_loop(m, robot, traj, th0, options=sc.plan_options(),
                               hover=hover_for(sc, robot, th0), payload=payload)
    return m, plan, plan.steps_completed


def _bare(m, reps: int = 2000) -> float:
    be = m.qp.backends[0]
    be.solve()
    t0 = time.perf_counter()
    for _ in range(reps):
        be.solve()
    return (time.perf_counter() - t0) / reps * 1e6


def _row(label, m, plan, K, shortcut_hits=None):
    b = np.asarray(plan.build_time_s[:K]) * 1e6
    s = np.asarray(plan.solve_time_s[:K]) * 1e6
    tot = b + s
    bare = _bare(m) if hasattr(m, "qp") else float("nan")
    st, c = np.unique(plan.status[:K], return_counts=True)
    counts = ", ".join(f"{k} {v}" for k, v in zip(st, c))
    print(f"{label:26s} {np.median(b):7.1f} {np.median(s):7.1f} {np.median(tot):7.1f} "
          f"{np.percentile(tot, 99):7.1f} {bare:7.1f}   {counts}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--planar", default=str(ROOT / "scenarios/paper/s6_egj_line.yaml"))
    ap.add_argument("--spatial", default=str(ROOT / "scenarios/spatial/arm7_egj_line.yaml"))
    ap.add_argument("--methods", default="qp-daqp,qp-quadprog,qp-proxqp,qp-osqp")
    a = ap.parse_args()
    print(f"{platform.processor() or platform.machine()}, python {platform.python_version()}")
    head = (f"{'method':26s} {'build':>7s} {'solve':>7s} {'step':>7s} {'p99':>7s} "
            f"{'bare':>7s}   statuses   (us, medians; bare = backend.solve() alone)")
    for kind, path, run, names in (("planar", a.planar, _planar, available_methods()),
                                   ("spatial", a.spatial, _spatial, list(CORE_METHODS))):
        sc = load_scenario(Path(path), methods=known_method_names())
        base = dict(sc.method.options) if sc.method.name.startswith("qp-") else {}
        print(f"\n{kind}: {Path(path).name}\n{head}")
        ref = "egj"
        m, plan, K = run(sc, ref, {})
        m, plan, K = run(sc, ref, {})
        _row(ref, m, plan, K)
        for name in a.methods.split(","):
            if name not in names:
                continue
            for fast in (True, False):
                opts = {**base, "kkt_shortcut": fast}
                run(sc, name, opts)  # warm-up
                m, plan, K = run(sc, name, opts)
                _row(f"{name} shortcut={'on' if fast else 'off'}", m, plan, K)


if __name__ == "__main__":
    main()
