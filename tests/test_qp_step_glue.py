"""The QP step's per-step buffers (issue 15 item 1): a non-finite input on a used row fails
the step by name on both the all-rows and the selected-rows path, and the next finite step is
solved as if the bad one had not happened; results never alias the step's buffers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uamqp.core.result import StepStatus
from uamqp.core.tasks import PLANAR_TASK
from uamqp.methods import available_methods, make_method
from uamqp.robot import RobotState, paper_robot

THETA = np.array([0.6, -1.7, 1.0])
pytestmark = pytest.mark.skipif("qp-daqp" not in available_methods(), reason="no daqp")


def _setup(options):
    robot = paper_robot(base="planar")
    m = make_method("qp-daqp", robot, PLANAR_TASK, 1e-3, options)
    m.reset()
    st = RobotState(robot).update(robot.configuration(THETA))
    return m, st, np.zeros(6), np.array([0.02, 0.012]), st.arm_gravity_moment * 1e-3


@pytest.mark.parametrize("options", [{}, {"torque_mode": "off"}], ids=["all_rows", "ee_rows"])
@pytest.mark.parametrize("bad", ["h", "v_task", "k_target"])
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_a_non_finite_input_fails_by_name_and_the_next_step_is_clean(options, bad, value):
    m, st, h, v, k = _setup(options)
    ref = m.solve(st, h, v, k)
    assert ref.status is StepStatus.OPTIMAL
    args = {"h": h.copy(), "v_task": v.copy(), "k_target": k.copy()}
    args[bad][0] = value
    res = m.solve(st, args["h"], args["v_task"], args["k_target"])
    if bad == "k_target" and options:  # the torque row is not used: nothing non-finite used
        assert res.status is StepStatus.OPTIMAL
        np.testing.assert_array_equal(res.dq, ref.dq)
    else:
        assert res.status is StepStatus.FAILED and not res.status.usable
        assert "qp-daqp: non-finite rows" in res.reason
        assert np.array_equal(res.dq, np.zeros(3)) and math.isnan(res.info["qp_source"])
    again = m.solve(st, h, v, k)  # same state, dq_prev unchanged (nothing committed)
    assert again.status is StepStatus.OPTIMAL
    np.testing.assert_array_equal(again.dq, ref.dq)
    assert again.tracking_residual == ref.tracking_residual
    assert again.info == ref.info


def test_results_do_not_alias_the_step_buffers():
    m, st, h, v, k = _setup({})
    first = m.solve(st, h, v, k)
    kept = (first.dq.copy(), first.base_rate.copy(), dict(first.info))
    m.commit(first.dq)
    second = m.solve(st, h, 3.0 * v, k)
    assert not np.array_equal(second.dq, kept[0])
    np.testing.assert_array_equal(first.dq, kept[0])
    np.testing.assert_array_equal(first.base_rate, kept[1])
    assert first.info == kept[2]
