"""DAQP's warm start and equality elimination on the shipped QP scenarios: per backend call,
the median / p99 wall time (us) and iterations, for DAQP cold with its default equality
elimination (before issue 15's last round), cold without it, and warm-started from the
previous step's multipliers without it (``DaqpBackend`` now), every variant on the same
plan's steps in one process (each call's problem solved by the three in turn, the bare
``daqp.solve`` call timed), with the largest difference of the backend's answers from the
default's.

    python scripts/daqp_warm_start.py [--scenarios a,b,...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from uamqp.methods import options_for
from uamqp.qp.backends import DaqpBackend
from uamqp.runner import make_method_for, prepare
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import resolve_scenario, shipped_qp_names

VARIANTS = ("cold, eq elimination (default)", "cold, no elimination", "warm, no elimination")


def _timed(solve, *args, **kw):
    t0 = time.perf_counter()
    out = solve(*args, **kw)
    return out, time.perf_counter() - t0


def measure(name: str) -> tuple[int, list[tuple[np.ndarray, np.ndarray]], float]:
    """(calls, per variant (times us, iterations), max |x difference|) over one qp-daqp
    plan of scenario ``name``."""
    sc = load_scenario(resolve_scenario(name))
    robot, th0, trajectory, payload = prepare(sc)
    from uamqp.core.planner import plan_open_loop
    from uamqp.runner import hover_for

    m = "qp-daqp"
    own = sc.method.model_copy(update={"name": m, "options": options_for(
        m, sc.method.name, sc.method.options)})
    sc2 = sc.model_copy(update={"method": own})
    task = sc2.task_spec()
    rec: list[list[tuple[float, float]]] = [[], [], []]
    diff = [0.0]
    lam: list[np.ndarray | None] = [None]
    solve_cls = DaqpBackend.solve

    def solve(self):
        import daqp

        p = self.problem
        args = (p.P, p.c, p.Ad, p.bu, p.bl, self.sense)
        (x0, _, f0, i0), t0 = _timed(daqp.solve, *args, primal_tol=1e-10)
        (x1, _, f1, i1), t1 = _timed(daqp.solve, *args, primal_tol=1e-10, eq_reduction=-1)
        kw = {} if lam[0] is None else {"dual_start": lam[0]}
        (x2, _, f2, i2), t2 = _timed(daqp.solve, *args, primal_tol=1e-10, eq_reduction=-1,
                                     **kw)
        lam[0] = np.array(i2["lam"]) if f2 == 1 else None
        out = solve_cls(self)  # the backend's own answer drives the plan
        for k, (t, i) in enumerate(((t0, i0["iterations"]), (t1, i1["iterations"]),
                                    (t2, i2["iterations"]))):
            rec[k].append((t * 1e6, float(i)))
        if out[0] is not None and f0 == 1:
            diff[0] = max(diff[0], float(np.abs(np.asarray(out[0]) - x0).max()))
        return out

    DaqpBackend.solve = solve
    try:
        method = make_method_for(sc2, m, robot, task)[0]
        plan_open_loop(method, robot, trajectory, th0, task=task, options=sc2.plan_options(),
                       hover=hover_for(sc2, robot, th0), payload=payload)
    finally:
        DaqpBackend.solve = solve_cls
    arrs = [np.array(r).reshape(-1, 2) for r in rec]
    return len(rec[0]), [(a[:, 0], a[:, 1]) for a in arrs], diff[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default=",".join(shipped_qp_names()))
    args = ap.parse_args()
    print("per DAQP call: time median / p99 us, iterations median / p99")
    print(f"{'scenario':34s} {'calls':>6s}  " + "  ".join(f"{v:>30s}" for v in VARIANTS)
          + "  max|dx|")
    for name in args.scenarios.split(","):
        n, stats, dx = measure(name)
        if not n:
            print(f"{name:34s} {0:6d}  (the KKT shortcut answered every step)")
            continue
        cells = [f"{np.median(t):6.1f} / {np.percentile(t, 99):6.1f}, "
                 f"{np.median(i):3.0f} / {np.percentile(i, 99):3.0f}" for t, i in stats]
        print(f"{name:34s} {n:6d}  " + "  ".join(f"{c:>30s}" for c in cells) + f"  {dx:.1e}",
              flush=True)


if __name__ == "__main__":
    main()
