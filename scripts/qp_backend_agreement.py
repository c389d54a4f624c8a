"""Every QP backend on every shipped QP scenario, in one process per call: per backend the
final status, failed steps, whether the joint limits hold on every commanded step
(position, rate and the acceleration of the commanded rates: the largest excess, or ok),
the per-step solve time (median and p99 over every step, median and p99 over the steps a
backend was called on, max; us) and how many steps exceed the 1 ms budget, who
answered each step (``info["qp_source"]``: shortcut, warm set, backend, polish, fallback), the
backend's iterations (median / p99 over the steps it was
called on) and the agreement with DAQP's run (largest |dq - dq_daqp| in rad/s over the
common steps, and how many per-step statuses differ).

    python scripts/qp_backend_agreement.py [--scenarios qp/qp_egj_limits_3dof,...]
        [--methods qp-daqp,qp-quadprog,qp-proxqp,qp-osqp] [--options key=value,...]
        [--save-dq DIR] [--compare-dq DIR]

``--save-dq DIR`` writes each run's per-step dq to DIR/<scenario>__<method>.npy;
``--compare-dq DIR`` reads them back (saved by another tree, e.g. main before a speed-up
that must not change any answer) and prints per run whether the dq are bitwise the same
and the largest |dq - dq_saved|.

Each backend plans the scenario on its own (open loop, the scenario's method options),
so a failed step ends that backend's run; timings are noisy on a shared machine, compare
only within one call.
"""

from __future__ import annotations

import argparse
import platform
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

from uamqp.core.planner import plan_open_loop
from uamqp.methods import available_methods
from uamqp.qp.formulation import QP_SOURCES as SOURCES
from uamqp.run_metrics import commanded_acceleration
from uamqp.runner import hover_for, make_method_for, prepare
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir, shipped_qp_names

SCENARIOS = tuple(shipped_qp_names())  # every shipped scenario whose method is a QP


def run(name: str, method: str, extra: dict) -> dict:
    """Plan scenario ``name`` with ``method``; per-step dq, status, solve time and info."""
    path = shipped_dir() / f"{name}.yaml"
    sc = load_scenario(path)
    if extra:
        raw = yaml.safe_load(path.read_text())
        raw["method"].setdefault("options", {}).update(extra)
        sc = load_scenario(yaml.safe_dump(raw))
    robot, th0, traj, payload = prepare(sc)
    task = sc.task_spec()
    m, opts = make_method_for(sc, method, robot, task)
    infos: list[dict] = []
    solve = m.solve

    def record(*args):
        res = solve(*args)
        infos.append(res.info)
        return res

    m.solve = record
    plan = plan_open_loop(m, robot, traj, th0, task=task, options=sc.plan_options(),
                          hover=hover_for(sc, robot, th0), payload=payload)
    K = plan.steps_completed
    return {"plan": plan, "K": K, "infos": infos[:K], "status": list(plan.status[:K]),
            "limits": limit_excess(robot, plan, K, sc.ik.dt_s, opts.get("ddq_max_rad_s2")),
            "dq": np.asarray(plan.dtheta[:K]), "solve_us": np.asarray(plan.solve_time_s[:K]) * 1e6}


LIMIT_TOL = 1e-9  # rad, rad/s, and relative for the acceleration: the viable box's BOX_TOL


def limit_excess(robot, plan, K: int, dt: float, ddq_max: float | None) -> str:
    """``ok`` if every commanded step keeps the joint limits (q within [q_min, q_max] rad,
    |dq| <= dq_max rad/s, |commanded acceleration| <= ddq_max rad/s^2) to LIMIT_TOL, else the
    largest excess of each that does not."""
    th, dth = np.asarray(plan.theta[:K]), np.asarray(plan.dtheta[:K])
    over = {"q": float(np.max(np.maximum(robot.q_min - th, th - robot.q_max), initial=0.0)),
            "dq": float(np.max(np.abs(dth) - robot.dq_max, initial=0.0))}
    if ddq_max is not None:
        acc = np.abs(commanded_acceleration(dth, dt))
        over["ddq"] = float(np.max(acc / ddq_max - 1.0, initial=0.0))
    bad = {k: v for k, v in over.items() if not v <= LIMIT_TOL}
    return "ok" if not bad else ",".join(f"{k}+{v:.0e}" for k, v in bad.items())


def _source(info: dict) -> str:
    if "qp_source" in info:
        return SOURCES[int(info["qp_source"])]
    if info.get("qp_shortcut", 0.0) > 0:  # before qp_source existed
        return "shortcut"
    return "fallback" if info.get("qp_fallback", 0.0) > 0 else "backend|polish"


def row(method: str, r: dict, ref: dict | None) -> str:
    s = r["solve_us"]
    n_failed = sum(st == "failed" for st in r["status"]) + (r["plan"].final_status == "failed")
    src = Counter(_source(i) for i in r["infos"])
    its = np.array([i.get("qp_iterations", np.nan) for i in r["infos"]], float)
    its = its[np.isfinite(its)]
    it_txt = (f"{np.median(its):5.0f} {np.percentile(its, 99):5.0f}" if its.size
              else "    -     -")
    agree = "-"
    if ref is not None and ref is not r:
        k = min(r["K"], ref["K"])
        d = float(np.max(np.abs(r["dq"][:k] - ref["dq"][:k]))) if k else float("nan")
        mism = sum(a != b for a, b in zip(r["status"][:k], ref["status"][:k]))
        agree = f"{d:.1e} {mism}"
    srcs = " ".join(f"{k[:4]}={v}" for k, v in sorted(src.items()))
    called = np.array([_source(i) not in ("shortcut", "warm_set") for i in r["infos"]], bool)
    be = (f"{np.median(s[called]):7.1f} {np.percentile(s[called], 99):7.1f}" if called.any()
          else "      -       -")
    return (f"  {method:12s} {r['plan'].final_status:10s} {r['K']:5d} {n_failed:3d} "
            f"{np.median(s):7.1f} {np.percentile(s, 99):7.1f} {be} {s.max():7.1f} "
            f"{int(np.sum(s > 1000.0)):5d}  {it_txt}  {agree:12s} {r['limits']:6s} {srcs}")


def _dq_file(folder: str, name: str, method: str) -> Path:
    return Path(folder) / f"{name.replace('/', '+')}__{method}.npy"


def compare_dq(folder: str, name: str, method: str, dq: np.ndarray) -> str:
    """Whether ``dq`` is bitwise the saved run's (``--compare-dq``), and the largest diff."""
    path = _dq_file(folder, name, method)
    if not path.exists():
        return f"    dq vs {path}: no saved run"
    ref = np.load(path)
    if ref.shape != dq.shape:
        return f"    dq vs saved: shapes differ {ref.shape} != {dq.shape}"
    same = ref.tobytes() == dq.tobytes()
    return (f"    dq vs saved: bitwise {'same' if same else 'DIFFERENT'}, max |diff| "
            f"{float(np.max(np.abs(ref - dq))) if dq.size else 0.0:.1e} rad/s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--methods", default="qp-daqp,qp-quadprog,qp-proxqp,qp-osqp")
    ap.add_argument("--options", default="", help="extra method options, key=yaml,...")
    ap.add_argument("--save-dq", default="", help="folder: save each run's per-step dq")
    ap.add_argument("--compare-dq", default="", help="folder: compare with saved dq")
    a = ap.parse_args()
    extra = {k: yaml.safe_load(v) for k, v in
             (kv.split("=", 1) for kv in a.options.split(",") if kv)}
    print(f"{platform.processor() or platform.machine()}, python {platform.python_version()}"
          f"{', options ' + str(extra) if extra else ''}")
    print(f"  {'method':12s} {'final':10s} {'steps':>5s} {'bad':>3s} {'med':>7s} {'p99':>7s} "
          f"{'medBE':>7s} {'p99BE':>7s} {'max':>7s} {'>1ms':>5s}  {'itmed':>5s} {'it99':>5s}  "
          f"{'vs daqp':12s} {'limits':6s} sources   (solve us per step; medBE, p99BE: over "
          "the steps a backend was called, i.e. neither the shortcut nor the warm set "
          "answered; bad = failed steps; vs daqp = max |dq diff| rad/s and status mismatches; "
          "limits: q, dq, ddq of the commanded steps, ok or the largest excess)")
    methods = [m for m in a.methods.split(",") if m in available_methods()]
    summary = []
    for name in a.scenarios.split(","):
        print(name)
        runs = {m: run(name, m, extra) for m in methods}
        ref = runs.get("qp-daqp")
        summary.append((name, {m: (np.percentile(r["solve_us"], 99),
                                   int(np.sum(r["solve_us"] > 1000.0))) for m, r in runs.items()}))
        for m, r in runs.items():
            print(row(m, r, ref), flush=True)
            if a.save_dq:
                Path(a.save_dq).mkdir(parents=True, exist_ok=True)
                np.save(_dq_file(a.save_dq, name, m), r["dq"])
            if a.compare_dq:
                print(compare_dq(a.compare_dq, name, m, r["dq"]), flush=True)
    if "qp-daqp" in methods and len(methods) > 1:
        print(ratio_table(summary, [m for m in methods if m != "qp-daqp"]))


def ratio_table(summary, others: list[str]) -> str:
    """Markdown: per scenario each backend's p99 (every step) over DAQP's, and the steps over
    1 ms per backend."""
    short = [m.removeprefix("qp-") for m in others]
    lines = ["", f"| scenario | {' | '.join(short)} | steps > 1 ms ({' / '.join(short)}) |",
             "|---|" + "---:|" * len(others) + "---|"]
    for name, by in summary:
        p_ref = by["qp-daqp"][0]
        ratios = " | ".join(f"{by[m][0] / p_ref:.1f}" for m in others)
        over = " / ".join(str(by[m][1]) for m in others)
        lines.append(f"| {name} | {ratios} | {over} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
