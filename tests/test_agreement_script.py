"""scripts/qp_backend_agreement.py's limit check and ratio table (the figures docs/qp.md
quotes come from them)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

_PATH = Path(__file__).resolve().parents[1] / "scripts" / "qp_backend_agreement.py"
_spec = importlib.util.spec_from_file_location("qp_backend_agreement", _PATH)
agree = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(agree)

ROBOT = SimpleNamespace(q_min=np.array([-1.0, -2.0]), q_max=np.array([1.0, 2.0]),
                        dq_max=np.array([0.5, 0.5]))
DT = 1e-3


def _plan(theta, dtheta):
    return SimpleNamespace(theta=np.asarray(theta, float), dtheta=np.asarray(dtheta, float))


def test_a_plan_inside_every_limit_is_ok():
    dq = np.full((4, 2), 0.01)  # from rest: 10 rad/s^2 on the first step
    th = np.cumsum(dq * DT, axis=0)
    assert agree.limit_excess(ROBOT, _plan(th, dq), 4, DT, 20.0) == "ok"


@pytest.mark.parametrize("which", ["q", "dq", "ddq"])
def test_each_limit_broken_is_named_with_its_excess(which):
    th, dq = np.zeros((3, 2)), np.zeros((3, 2))
    if which == "q":
        th[1, 0] = 1.0 + 1e-3
    elif which == "dq":
        dq[1:, 1] = -0.5 - 2e-3  # the first step from rest also breaks ddq: asked without it
    else:
        dq[1, 0] = 0.03  # 30 rad/s^2 against 20: +50 %
    got = agree.limit_excess(ROBOT, _plan(th, dq), 3, DT, None if which == "dq" else 20.0)
    assert got == {"q": "q+1e-03", "dq": "dq+2e-03", "ddq": "ddq+5e-01"}[which]


def test_the_ratio_table_divides_by_daqp_and_counts_the_long_steps():
    summary = [("a", {"qp-daqp": (10.0, 0), "qp-osqp": (25.0, 3)})]
    lines = agree.ratio_table(summary, ["qp-osqp"]).splitlines()
    assert lines[1] == "| scenario | osqp | steps > 1 ms (osqp) |"
    assert lines[-1] == "| a | 2.5 | 3 |"
