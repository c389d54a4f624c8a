"""ProxQP's initial guess and iteration cap on the hierarchy levels of real backend steps.

Plans each scenario with ``qp-proxqp`` (open loop, its own options), records every level
problem the hierarchy hands to ProxQP (the problem's arrays as solved), then replays each
level's sequence of problems in one persistent ``proxsuite.proxqp.dense.QP`` per level, the
way the backend does (``update`` then ``solve``), once per setting:

* ``warm``: WARM_START_WITH_PREVIOUS_RESULT, cap 200 (the backend before issue 15's cold start);
* ``cold``: EQUALITY_CONSTRAINED_INITIAL_GUESS at each cap of ``--caps`` (the backend now: 30);
* ``converged``: a fresh QP warm-started from the converged x, y, z of the same problem (cold
  first, cap 200; proxsuite 0.8.0 takes no box multipliers in a warm start), on every problem
  whose cold solve converged: how many iterations ProxQP needs from its own optimum;
* ``converged, box as rows``: the same with the box passed as the last rows of C instead of
  proxsuite's box, so that the warm start holds every multiplier;
* ``last x, y, z, box as rows``: the box as rows, each solve warm-started (WARM_START, cap 30)
  from the last solve's x, y, z of the same level (the first from zero).

Per setting: solve time (us; median, p90, p99, max), iterations (median, p99) and the
fraction of solves that end PROXQP_SOLVED. Every other setting is the backend's
(``ProxQpBackend.configure``, the same call). Timings are noisy on a shared machine:
compare the rows of one call.

    python scripts/proxqp_cold_start.py [--scenarios spatial/arm7_rotor_strike,...]
        [--caps 200,30]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np
from proxsuite import proxqp

from uamqp.core.planner import plan_open_loop
from uamqp.qp.backends import ProxQpBackend
from uamqp.runner import hover_for, make_method_for, prepare
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

SCENARIOS = ("spatial/qp_egj_limits_3dof_rate", "spatial/hextilt_rotor_strike",
             "spatial/arm7_rotor_strike")
GUESS = proxqp.InitialGuess


def capture(name: str) -> list[list[dict]]:
    """The level problems ProxQP solved while planning ``name``, one list per level (per
    backend object: one per hierarchy level and G-row room)."""
    levels: dict[int, list[dict]] = defaultdict(list)
    alive = []  # the backends seen (an id is not reused while they live)
    solve = ProxQpBackend.solve

    def record(backend):
        alive.append(backend)
        p = backend.problem
        me, mi = p.m_eq, p.m_in
        levels[id(backend)].append(dict(
            H=p.P.copy(), g=p.c.copy(), A=p.A.copy() if me else None,
            b=p.b.copy() if me else None, C=p.C.copy() if mi else None,
            l=p.l.copy() if mi else None, u=p.u.copy() if mi else None,
            l_box=p.lower.copy(), u_box=p.upper.copy()))
        return solve(backend)

    sc = load_scenario(shipped_dir() / f"{name}.yaml")
    robot, th0, traj, payload = prepare(sc)
    task = sc.task_spec()
    m, _ = make_method_for(sc, "qp-proxqp", robot, task)
    ProxQpBackend.solve = record
    try:
        plan_open_loop(m, robot, traj, th0, task=task, options=sc.plan_options(),
                       hover=hover_for(sc, robot, th0), payload=payload)
    finally:
        ProxQpBackend.solve = solve
    return list(levels.values())


def new_qp(prob: dict, guess, cap: int):
    """A dense QP with the backend's settings, ``guess`` and ``cap``, initialised on prob."""
    n = prob["H"].shape[0]
    me = 0 if prob["A"] is None else prob["A"].shape[0]
    mi = 0 if prob["C"] is None else prob["C"].shape[0]
    qp = proxqp.dense.QP(n, me, mi, True)
    ProxQpBackend.configure(qp.settings, cap, guess)  # the backend's own settings
    qp.init(**prob, compute_preconditioner=False)
    return qp


def timed(qp, *guess) -> tuple[float, int, bool]:
    t = time.perf_counter()
    qp.solve(*guess)
    dt = time.perf_counter() - t
    info = qp.results.info
    return dt * 1e6, int(info.iter), info.status == proxqp.QPSolverOutput.PROXQP_SOLVED


def replay(seq: list[dict], guess, cap: int) -> list[tuple[float, int, bool]]:
    """Each problem of one level in turn, in one persistent QP (update, then solve)."""
    qp = new_qp(seq[0], guess, cap)
    out = [timed(qp)]
    for prob in seq[1:]:
        qp.update(**prob)
        out.append(timed(qp))
    return out


def from_converged(seq: list[dict]) -> list[tuple[float, int, bool]]:
    """Each problem warm-started in a fresh QP from its own converged x, y, z (inequality
    part: proxsuite takes no box multipliers), where the cold solve converged."""
    out = []
    for prob in seq:
        cold = new_qp(prob, GUESS.EQUALITY_CONSTRAINED_INITIAL_GUESS, 200)
        if not timed(cold)[2]:
            continue
        res = cold.results
        mi = 0 if prob["C"] is None else prob["C"].shape[0]
        warm = new_qp(prob, GUESS.WARM_START, 200)
        out.append(timed(warm, res.x.copy(), res.y.copy(), res.z[:mi].copy()))
    return out


def as_rows(prob: dict) -> dict:
    """``prob`` with its box passed as the last rows of C (l_box <= x <= u_box), no box."""
    n = prob["H"].shape[0]
    rows = prob["C"] is not None
    out = {k: prob[k] for k in ("H", "g", "A", "b")}
    out["C"] = np.vstack([prob["C"], np.eye(n)]) if rows else np.eye(n)
    big = 1e20  # finite stand-ins for infinite bounds (the backends' _BIG)
    lo = np.concatenate([prob["l"], prob["l_box"]]) if rows else prob["l_box"]
    up = np.concatenate([prob["u"], prob["u_box"]]) if rows else prob["u_box"]
    out["l"], out["u"] = np.maximum(lo, -big), np.minimum(up, big)
    return out


def new_rows_qp(prob: dict, guess, cap: int):
    """:func:`new_qp` of a problem of :func:`as_rows` (no box)."""
    n, C = prob["H"].shape[0], prob["C"]
    me = 0 if prob["A"] is None else prob["A"].shape[0]
    qp = proxqp.dense.QP(n, me, C.shape[0], False)
    ProxQpBackend.configure(qp.settings, cap, guess)
    qp.init(**prob, compute_preconditioner=False)
    return qp


def converged_rows(seq: list[dict]) -> list[tuple[float, int, bool]]:
    """:func:`from_converged` with the box as rows: the warm start holds every multiplier."""
    out = []
    for prob in map(as_rows, seq):
        cold = new_rows_qp(prob, GUESS.EQUALITY_CONSTRAINED_INITIAL_GUESS, 200)
        if not timed(cold)[2]:
            continue
        res = cold.results
        warm = new_rows_qp(prob, GUESS.WARM_START, 200)
        out.append(timed(warm, res.x.copy(), res.y.copy(), res.z.copy()))
    return out


def from_last(seq: list[dict], cap: int) -> list[tuple[float, int, bool]]:
    """The box as rows; each problem of one level in one persistent QP, warm-started from
    the last solve's x, y, z (the first from zero)."""
    seq = [as_rows(p) for p in seq]
    qp = new_rows_qp(seq[0], GUESS.WARM_START, cap)
    out, last = [], ()
    for k, prob in enumerate(seq):
        if k:
            qp.update(**prob)
        out.append(timed(qp, *last))
        res = qp.results
        last = (res.x.copy(), res.y.copy(), res.z.copy())
    return out


def row(label: str, runs: list[tuple[float, int, bool]]) -> str:
    t = np.array([r[0] for r in runs])
    it = np.array([r[1] for r in runs])
    ok = np.mean([r[2] for r in runs])
    q = np.percentile
    return (f"{label:22s} {len(runs):6d} {np.median(t):7.0f} {q(t, 90):7.0f} {q(t, 99):7.0f} "
            f"{t.max():7.0f} {np.median(it):6.0f} {q(it, 99):6.0f} {ok:7.3f}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--caps", default="200,30", help="cold-start iteration caps")
    a = ap.parse_args(argv)
    seqs = [s for name in a.scenarios.split(",") for s in capture(name)]
    print(f"{sum(len(s) for s in seqs)} level solves of {a.scenarios}")
    print(f"{'setting':22s} {'solves':>6s} {'med':>7s} {'p90':>7s} {'p99':>7s} {'max':>7s} "
          f"{'itmed':>6s} {'it99':>6s} {'solved':>7s}   (us)")
    warm = [r for s in seqs for r in replay(s, GUESS.WARM_START_WITH_PREVIOUS_RESULT, 200)]
    print(row("warm, cap 200", warm))
    for cap in (int(c) for c in a.caps.split(",")):
        cold = [r for s in seqs for r in replay(s, GUESS.EQUALITY_CONSTRAINED_INITIAL_GUESS, cap)]
        print(row(f"cold, cap {cap}", cold))
    print(row("converged, cap 200", [r for s in seqs for r in from_converged(s)]))
    print(row("converged, box as rows", [r for s in seqs for r in converged_rows(s)]))
    print(row("last x, y, z, box rows", [r for s in seqs for r in from_last(s, 30)]))


if __name__ == "__main__":
    main()
