"""One core for every robot: the paper's planar robot on the core reproduces the outputs the
planar wing produced before it was deleted (``tests/data/planar_reference``, frozen by
``git show 69c74b7:scripts/freeze_planar_reference.py``, run on the planar path before it was
deleted), per sample, for every paper and
planar QP scenario, the Heun and closed-loop variants included.

Pinned at 1e-9 (rad, rad/s, m, kg m/s): joint angles and rates of the IK plan and of the
validation, the base pose, the EE and the model momentum; the reaction torque and the hover
inputs, which the simulator obtains from accelerations (RNEA of the replayed spline), at
1e-8 N (m); every summary figure at 1e-6 relative or 1e-9 absolute.
"""

from __future__ import annotations

import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from uamqp import load_scenario, run_scenario

DATA = Path(__file__).parent / "data" / "planar_reference"
CASES = sorted(p.stem for p in DATA.glob("*.npz"))
VARIANTS = {"heun": {"integrator": "heun"},
            "closed": {"loop": "closed", "ee_feedback_gain_per_s": 20.0}}
TOL = 1e-9
TOL_WRENCH = 1e-8


@cache
def _run(case: str):
    name, _, variant = case.replace("__", "/").partition("@")
    sc = load_scenario(name)
    if variant:
        sc = sc.model_copy(update={"ik": sc.ik.model_copy(update=VARIANTS[variant])})
    return run_scenario(sc), dict(np.load(DATA / f"{case}.npz"))


def test_every_planar_scenario_is_frozen():
    """Every paper and planar QP scenario has its frozen reference."""
    shipped = {f"{g}__{p.stem}" for g in ("paper", "qp")
               for p in (Path(__file__).parents[1] / "scenarios" / g).glob("*.yaml")}
    assert shipped <= set(CASES)


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_validation_record_equals_the_planar_wing(case):
    run, ref = _run(case)
    s = run.sim
    assert run.robot.base == "planar"
    assert s.t.shape == ref["sim_t"].shape
    np.testing.assert_allclose(s.t, ref["sim_t"], atol=1e-12)
    np.testing.assert_allclose(s.theta, ref["sim_q"], atol=TOL, rtol=0)
    np.testing.assert_allclose(s.q_base, ref["sim_base"], atol=TOL, rtol=0)
    np.testing.assert_allclose(s.ee[:, [0, 2]], ref["sim_ee"], atol=TOL, rtol=0)
    np.testing.assert_allclose(s.ee[:, 1], 0.0, atol=1e-12)
    # the planar torque is about phi = -y (docs/conventions.md)
    np.testing.assert_allclose(-s.tau[:, 1], ref["sim_tau"], atol=TOL_WRENCH, rtol=0)
    np.testing.assert_allclose(s.U[:, 0], ref["sim_U1"], atol=TOL_WRENCH, rtol=0)
    np.testing.assert_allclose(-s.U[:, 2], ref["sim_U2"], atol=TOL_WRENCH, rtol=0)
    if "dq_commanded" in ref:  # closed loop: the commands the controller sent
        np.testing.assert_allclose(run.dtheta_cmd, ref["dq_commanded"][: len(run.dtheta_cmd)],
                                   atol=TOL, rtol=0)


@pytest.mark.slow
@pytest.mark.parametrize("case", [c for c in CASES if not c.endswith("@closed")])
def test_ik_plan_equals_the_planar_wing(case):
    run, ref = _run(case)
    p = run.plan
    K = p.steps_completed
    assert K == ref["plan_t"].size
    np.testing.assert_allclose(p.q[:K], ref["plan_q"], atol=TOL, rtol=0)
    np.testing.assert_allclose(p.dtheta[:K], ref["plan_dq"], atol=TOL, rtol=0)
    h = p.h[:K]
    np.testing.assert_allclose(np.column_stack((h[:, 0], h[:, 2], -h[:, 4])),
                               ref["plan_momentum"], atol=TOL, rtol=0)
    assert list(p.status[:K]) == list(ref["plan_status"])


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_summary_equals_the_planar_wing(case):
    run, ref = _run(case)
    want = json.loads(str(ref["summary_json"]))
    got = run.metrics()
    for key, value in want.items():
        if isinstance(value, float) and math.isfinite(value):
            assert got[key] == pytest.approx(value, rel=1e-6, abs=1e-9), key
        elif isinstance(value, (str, int, dict)):
            assert got[key] == value, key
