"""Freeze the planar wing's outputs (run once, before the planar wing is deleted).

Every paper and planar QP scenario, run through today's planar path (``uamqp.runner``'s
planar half: ``uamqp.ik`` planner + ``uamqp.simulation.ValidationSimulator``), saved per
sample under ``tests/data/planar_reference/<name>.npz``: the IK plan (t, model configuration
x z phi q1..qn, commanded rates, momentum, step status) and the validation record
(t, joints, base x z phi, EE, U1, U2, reaction torque), with the summary metrics
as JSON. The one-core tests pin the core to these arrays at 1e-9.

    python scripts/freeze_planar_reference.py
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from uamqp.runner import run_scenario
from uamqp.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "data" / "planar_reference"
CASES = {f"{d}/{p.stem}": (p, {}) for d in ("paper", "qp")
         for p in sorted((ROOT / "scenarios" / d).glob("*.yaml"))}
CASES["paper/s6_egj_line@heun"] = (ROOT / "scenarios/paper/s6_egj_line.yaml",
                                   {"integrator": "heun"})
CASES["paper/s5_gj3_line@heun"] = (ROOT / "scenarios/paper/s5_gj3_line.yaml",
                                   {"integrator": "heun"})
CASES["paper/s6_egj_line@closed"] = (ROOT / "scenarios/paper/s6_egj_line.yaml",
                                     {"loop": "closed", "ee_feedback_gain_per_s": 20.0})


def _jsonable(m):
    out = {}
    for k, v in m.items():
        if isinstance(v, (np.floating, np.integer)):
            v = v.item()
        out[k] = v
    return out


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for key, (path, ik) in CASES.items():
        sc = load_scenario(path)
        if ik:
            sc = sc.model_copy(update={"ik": sc.ik.model_copy(update=ik)})
        run = run_scenario(sc)
        s, p = run.sim, run.plan
        arrays = dict(sim_t=s.t, sim_q=s.q, sim_base=s.base, sim_ee=s.ee,
                      sim_U1=s.U1, sim_U2=s.U2, sim_tau=s.tau_reaction)
        if p is None:
            arrays["dq_commanded"] = run.dq_commanded
        if p is not None:
            K = max(p.steps_completed, 1)
            arrays.update(plan_t=p.t[:K], plan_q=p.q[:K], plan_dq=p.dq[:K],
                          plan_momentum=p.momentum[:K],
                          plan_status=np.asarray(p.status[:K], dtype="U24"))
        summary = _jsonable(run.metrics())
        for k in ("ik_time_s", "validation_time_s"):
            summary.pop(k, None)
        summary = {k: v for k, v in summary.items() if "time" not in k and "_us" not in k}
        arrays["summary_json"] = np.array(json.dumps(summary, default=str))
        name = key.replace("/", "__")
        np.savez_compressed(OUT / f"{name}.npz", **arrays)
        print(f"{key}: {run.status}, max EE error {summary['max_ee_error_m']:.3g} m, "
              f"max |tau| {summary['max_reaction_torque_Nm']:.3g} N m")


if __name__ == "__main__":
    main()
