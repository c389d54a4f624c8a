"""Blow-ups get a named status (issue 15, item 4): a step whose rates exceed a joint's velocity
limit is ``rate_limit_exceeded`` (the exact methods never clip), one whose rates are not finite
or above 10x a limit is ``diverged`` (not usable), and the closed-loop controller stops there.
The user-loop case: a UAV + 3-joint arm (3 rad/s limits) driven past its reach on a
zero-gravity kinematic plant, where ``gj`` used to report ``solved`` while |dq| grew to 1e8."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from zero_g_arm import LIMIT, arm3, past_the_reach

import uamqp
from uamqp.core.result import DIVERGENCE_FACTOR, RateCheck, StepResult, StepStatus
from uamqp.robot.state import RobotState


def result(dq) -> StepResult:
    return StepResult(dq=np.asarray(dq, dtype=float), base_rate=np.ones(6),
                      status=StepStatus.SOLVED)


# -- RateCheck ---------------------------------------------------------------------------------
def test_within_the_limits_the_status_stays_and_the_ratio_is_recorded():
    res = RateCheck([2.0, 4.0], ["a", "b"]).mark(result([1.0, -3.0]), "gj")
    assert res.status is StepStatus.SOLVED and res.reason == ""
    assert res.rate_ratio == pytest.approx(0.75)


def test_above_a_limit_names_the_joint_and_the_value_and_keeps_the_rates():
    res = RateCheck([2.0, 4.0], ["shoulder", "elbow"]).mark(result([1.0, -6.0]), "gj")
    assert res.status is StepStatus.RATE_LIMIT_EXCEEDED and res.status.usable
    assert "elbow" in res.reason and "-6 rad/s" in res.reason and "1.5x" in res.reason
    np.testing.assert_array_equal(res.dq, [1.0, -6.0])  # never clipped
    assert res.rate_ratio == pytest.approx(1.5)


def test_more_than_ten_times_a_limit_diverges_and_is_not_usable():
    res = RateCheck([2.0, 4.0], ["shoulder", "elbow"]).mark(
        result([2.0 * DIVERGENCE_FACTOR * 1.01, 0.0]), "egj")
    assert res.status is StepStatus.DIVERGED and not res.status.usable
    assert "shoulder" in res.reason and "diverged" in res.reason
    assert not res.dq.any() and not res.base_rate.any()
    assert res.info["diverged_max_abs_rate"] == pytest.approx(20.2)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_rates_diverge_even_without_limits(bad):
    res = RateCheck([math.inf, math.inf], ["a", "b"]).mark(result([0.1, bad]), "gj")
    assert res.status is StepStatus.DIVERGED and "joint b" in res.reason
    assert np.isfinite(res.dq).all()


def test_an_unusable_step_is_left_as_it_is():
    res = result([100.0, 0.0])
    res.status = StepStatus.SINGULAR
    assert RateCheck([1.0, 1.0], ["a", "b"]).mark(res, "gj").status is StepStatus.SINGULAR


@pytest.mark.parametrize("dq", [[1.0, -3.0], [1.0, -6.0], [30.0, 0.0], [0.1, math.nan]])
def test_a_callers_rate_list_marks_like_the_rates_themselves(dq):
    """mark(res, name, dq_list) with the caller's res.dq.tolist() (the QP's per-step path)
    sets the same status, ratio and reason as mark(res, name)."""
    check = RateCheck([2.0, 4.0], ["shoulder", "elbow"])
    plain, given = check.mark(result(dq), "gj"), result(dq)
    given = check.mark(given, "gj", given.dq.tolist())
    assert (given.status, given.reason) == (plain.status, plain.reason)
    assert given.rate_ratio == plain.rate_ratio or math.isnan(plain.rate_ratio)
    np.testing.assert_array_equal(given.dq, plain.dq)


def test_the_qp_tolerance_does_not_flag_a_rate_on_its_limit():
    res = RateCheck([4.0], ["a"]).mark(result([4.0 * (1 + 1e-9)]), "qp-daqp")
    assert res.status is StepStatus.SOLVED


# -- every exact method marks, never clips -------------------------------------------------------
@pytest.mark.parametrize("name", ["gj", "egj", "trolley", "fixed-base"])
def test_exact_methods_report_rate_limit_exceeded_with_the_unclipped_rates(name):
    robot = arm3("planar")
    task = uamqp.TaskSpec.default_for("planar")
    method = uamqp.make_method(name, robot, task, 1e-3)
    state = RobotState(robot).update(robot.configuration(np.array([0.4, -0.9, 0.7])))
    slow = method.solve(state, np.zeros(6), np.array([0.01, 0.0]), np.zeros(3))
    assert slow.status is StepStatus.SOLVED and slow.rate_ratio < 1
    # the rows are linear in v_task (zero momentum): scale into (1, 10) x the limit
    scale = 3.0 / slow.rate_ratio
    fast = method.solve(state, np.zeros(6), np.array([0.01 * scale, 0.0]), np.zeros(3))
    assert fast.status is StepStatus.RATE_LIMIT_EXCEEDED, fast.reason
    np.testing.assert_allclose(fast.dq, slow.dq * scale, rtol=1e-9)
    assert fast.rate_ratio == pytest.approx(3.0)
    assert f"{name}: joint" in fast.reason


# -- the user's own loop ------------------------------------------------------------------------
def user_loop(method_name: str, steps: int = 3000):
    """gj in a zero-gravity kinematic plant, the EE path running 0.6 m past the arm's reach."""
    robot = arm3()
    task = uamqp.TaskSpec.default_for(robot.base)
    dt = 1e-3
    q, path = past_the_reach(robot)
    method = uamqp.make_method(method_name, robot, task, dt)
    ctrl = uamqp.ClosedLoopController(robot, method, path, task=task, dt_s=dt)
    ctrl.reset()
    v = np.zeros(robot.nv)
    seen = []
    for k in range(steps):
        res = ctrl.step(k * dt, q, v)
        seen.append(res)
        if not res.status.usable:
            return ctrl, seen, q, v
        v = np.zeros(robot.nv)
        v[: robot.nb], v[6:] = res.base_rate, res.dq
        q = pin.integrate(robot.model, q, v * dt)
    return ctrl, seen, q, v


def test_the_user_loop_case_ends_with_a_named_status_not_solved():
    ctrl, seen, q, v = user_loop("gj")
    statuses = [r.status for r in seen]
    # never "solved" with a rate above a limit
    for r in seen:
        if r.status is StepStatus.SOLVED:
            assert np.abs(r.dq).max() <= LIMIT * (1 + 1e-6)
    assert StepStatus.RATE_LIMIT_EXCEEDED in statuses
    last = seen[-1]
    assert last.status in (StepStatus.DIVERGED, StepStatus.SINGULAR), last.status
    if last.status is StepStatus.DIVERGED:
        assert ctrl.stopped is last and "diverged" in last.reason
        again = ctrl.step(len(seen) * 1e-3, q, v)  # the controller stays stopped
        assert again.status is StepStatus.DIVERGED and "stopped at t" in again.reason
        assert not again.dq.any()
        ctrl.reset()
        assert ctrl.stopped is None


def test_a_qp_with_velocity_limits_never_exceeds_them_on_the_same_case():
    _, seen, _, _ = user_loop("qp-daqp")
    assert all(r.status is not StepStatus.RATE_LIMIT_EXCEEDED for r in seen)
    assert all(r.status is not StepStatus.DIVERGED for r in seen)
    assert max(np.abs(r.dq).max() for r in seen) <= LIMIT * (1 + 1e-6)
