"""Profile the QP step on a scenario: median/p99 of build and solve per backend (the times
``uamqp bench`` reports), and the bare backend call on the same matrices (the floor).

    python scripts/profile_qp_step.py [scenario.yaml] [--fast] [--cprofile]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from pathlib import Path

import numpy as np

from uamqp.ik.planner import plan_open_loop
from uamqp.methods import available_methods, known_method_names, make_method
from uamqp.runner import prepare
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import resolve_scenario


def _plan(sc, name, opts):
    uam, q0, traj, payload = prepare(sc)
    m = make_method(name, uam, sc.ik.dt_s, sc.exact_options(), opts)
    plan = plan_open_loop(m, uam, traj, q0, options=sc.plan_options(), hover=sc.hover_params(),
                          payload=payload)
    return m, plan


def _bare(m, reps=2000):
    """Time the backend's solve() and the native call on level 0's current numbers."""
    out = {}
    for lv, be in m.backends.items():
        t = []
        for _ in range(reps):
            t0 = time.perf_counter()
            be.solve()
            t.append(time.perf_counter() - t0)
        out[lv] = np.median(t) * 1e6
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="paper/s6_egj_line")
    ap.add_argument("--fast", action="store_true", help="square_fast_path on")
    ap.add_argument("--cprofile", action="store_true")
    ap.add_argument("--methods", default="qp-daqp,qp-quadprog,qp-proxqp,qp-osqp")
    a = ap.parse_args()
    sc = load_scenario(resolve_scenario(a.scenario), methods=known_method_names())
    base = dict(sc.method.options) if sc.method.name.startswith("qp-") else {}
    base["square_fast_path"] = a.fast
    print(f"{Path(a.scenario).name}  square_fast_path={a.fast}")
    print(f"{'method':13s} {'build med':>9s} {'solve med':>9s} {'step med':>9s} {'step p99':>9s}"
          f" {'backend.solve() per level (us)':>32s}")
    for name in a.methods.split(","):
        if name not in available_methods():
            continue
        _plan(sc, name, base)  # warm-up
        if a.cprofile:
            pr = cProfile.Profile()
            pr.enable()
        m, plan = _plan(sc, name, base)
        if a.cprofile:
            pr.disable()
            pstats.Stats(pr).sort_stats("tottime").print_stats(18)
        K = plan.steps_completed
        b = np.asarray(plan.build_time_s[:K]) * 1e6
        s = np.asarray(plan.solve_time_s[:K]) * 1e6
        tot = b + s
        bare = _bare(m)
        print(f"{name:13s} {np.median(b):9.1f} {np.median(s):9.1f} {np.median(tot):9.1f} "
              f"{np.percentile(tot, 99):9.1f}   "
              + "  ".join(f"L{lv}: {v:5.1f}" for lv, v in bare.items()))


if __name__ == "__main__":
    main()
