"""The planner's compiled whole step (``compiled_loop``: one kernel call per run of Euler
steps of gj, egj and the QPs without limit objects) against the step-by-step route it
replaces (``fast_path=False``): the same plan on every shipped scenario (1e-10 for the exact
methods; 1e-8 for the QPs, whose base rate the step-by-step route forms with numpy's
rounding), the same statuses and reasons where the kernel hands a step back (a rate past its
limit, a singular posture, a blow-up), the same progress calls, and None wherever it does
not apply. The step-by-step route is itself pinned to the numpy reference by
tests/test_kernel.py."""

from __future__ import annotations

import os

import numpy as np
import pytest
from zero_g_arm import THETA0, arm3, past_the_reach

import uamqp
from uamqp import kernel
from uamqp.core.planner import PlanOptions, compiled_loop, plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.robot.library import robots_available
from uamqp.robot.state import RobotState

pytestmark = pytest.mark.skipif(
    os.environ.get("UAMQP_KERNEL", "").strip().lower() == "numpy",
    reason="UAMQP_KERNEL=numpy forces the reference (no compiled step)")
TOL = dict(rtol=1e-10, atol=1e-12)
EXAMPLE_ROBOTS = ("hextilt", "borinot")


def _shipped() -> list[str]:
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario, shipped_names

    return [n for n in shipped_names()
            if load_scenario(resolve_scenario(n)).method.name != "trolley"]


def _setup(name: str, **plan):
    from uamqp.runner import hover_for, make_method_for, prepare
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario

    if any(r in name for r in EXAMPLE_ROBOTS) and not robots_available():
        pytest.skip("example-robot-data (the optional 'robots' extra) is not installed")
    sc = load_scenario(resolve_scenario(name))
    robot, th0, trajectory, payload = prepare(sc)
    task, hover = sc.task_spec(), hover_for(sc, robot, th0)
    opts = PlanOptions(**{**vars(sc.plan_options()), **plan})

    def run(fast: bool, progress=None):
        method = make_method_for(sc, sc.method.name, robot, task)[0]
        return plan_open_loop(method, robot, trajectory, th0, task=task, options=opts,
                              hover=hover, payload=payload, fast_path=fast, progress=progress)

    def compiled() -> bool:  # the compiled whole step applies to this run
        method = make_method_for(sc, sc.method.name, robot, task)[0]
        return payload is None and method.compiled_step(RobotState(robot)) is not None
    return run, compiled, sc.method.name


def assert_same_plan(a, b, tol=TOL) -> None:
    assert (a.final_status, a.reason, a.steps_completed) == (
        b.final_status, b.reason, b.steps_completed)
    assert list(a.status) == list(b.status)
    k = a.steps_completed
    for f in ("q", "theta", "dtheta", "h", "ee_model", "ee_des", "tracking_residual",
              "torque_residual", "condition", "qp_source"):
        np.testing.assert_allclose(getattr(a, f)[:k], getattr(b, f)[:k], **tol, err_msg=f)
    for f in ("loop_time_s", "solve_time_s", "build_time_s"):  # every step run has a time
        assert np.isfinite(getattr(a, f)[:k]).all(), f


QP_TOL = dict(rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("name", _shipped())
def test_every_shipped_plan_equals_the_step_by_step_route(name):
    run, compiled, method = _setup(name)
    fast, ref = run(True), run(False)
    assert_same_plan(fast, ref, QP_TOL if method.startswith("qp-") else TOL)
    if method in ("qp-daqp", "qp-quadprog"):  # exact backends, the same warm starts
        k = fast.steps_completed
        np.testing.assert_array_equal(fast.qp_iterations[:k], ref.qp_iterations[:k])
    if compiled() and fast.steps_completed > 1:  # the kernel ran (its loop is faster)
        assert np.nanmedian(fast.loop_time_s) < np.nanmedian(ref.loop_time_s)


def test_an_ee_feedback_gain_is_applied_as_the_step_by_step_route_applies_it():
    run, *_ = _setup("spatial/arm7_egj_line", ee_feedback_gain_per_s=40.0)
    fast, ref = run(True), run(False)
    assert_same_plan(fast, ref)
    no_gain, *_ = _setup("spatial/arm7_egj_line")
    assert np.abs(fast.q - no_gain(True).q).max() > 1e-9  # the gain changed the plan


def test_the_progress_calls_are_the_same():
    run, *_ = _setup("paper/s6_egj_line")
    seen = {True: [], False: []}
    for fast in (True, False):
        run(fast, progress=seen[fast].append)
    assert seen[True] == seen[False]
    assert seen[True][-1] == 1.0 and len(seen[True]) > 40


@pytest.mark.parametrize("method_name", ["gj", "egj"])
def test_steps_the_kernel_hands_back_get_the_step_by_step_status(method_name):
    """A path 0.6 m past the arm's reach: solved steps, then rates past the 3 rad/s limits
    (rate_limit_exceeded, usable: the plan goes on, the kernel takes the next steps again),
    until the posture is singular or the rates blow up. Same statuses, reasons, numbers."""
    robot = arm3()
    task = uamqp.TaskSpec(position_axes="xz", zero_torque_axes=("pitch",))
    th0 = np.array(THETA0)
    _, path = past_the_reach(robot)
    plans = [plan_open_loop(uamqp.make_method(method_name, robot, task, 1e-3), robot, path,
                            th0, fast_path=fast) for fast in (True, False)]
    assert_same_plan(*plans)
    statuses = set(plans[0].status[: plans[0].steps_completed + 1])
    assert StepStatus.SOLVED.value in statuses
    assert StepStatus.RATE_LIMIT_EXCEEDED.value in statuses, statuses
    assert plans[0].final_status != "completed"  # singular or diverged, named
    if method_name == "gj":  # back within the limits after some steps: the kernel resumed
        first = list(plans[0].status).index(StepStatus.RATE_LIMIT_EXCEEDED.value)
        assert StepStatus.SOLVED.value in plans[0].status[first:]


def test_it_does_not_apply_where_its_step_is_not_the_planners():
    from uamqp.core.momentum_model import MomentumModel
    from uamqp.core.planner import TaskCommand
    from uamqp.hover_pid import HoverPidParams
    from uamqp.payload import Payload, PayloadParams

    robot = uamqp.paper_robot(base="planar")
    task = uamqp.TaskSpec.default_for("planar")
    state = RobotState(robot).update(robot.configuration(np.zeros(3) + 0.3))
    model = MomentumModel(robot, HoverPidParams(), None, 0.0, state.R_B)
    path = uamqp.line_3d(state.ee, state.ee + 0.05, half_duration_s=0.5, accel_time_s=0.1)
    command = TaskCommand(task, path, 0.0, state.R_e)
    euler, heun = PlanOptions(), PlanOptions(integrator="heun")
    make = lambda m, **o: uamqp.make_method(m, robot, task, 1e-3, **o)  # noqa: E731
    for name in ("gj", "egj", "qp-daqp", "qp-quadprog", "qp-proxqp"):
        assert compiled_loop(make(name), state, model, command, euler) is not None, name
        assert compiled_loop(make(name), state, model, command, heun) is None, name
    assert compiled_loop(make("trolley"), state, model, command, euler) is None
    posture = make("qp-daqp", options={"posture_gain_per_s": 2.0})
    assert compiled_loop(posture, state, model, command, euler) is None
    loaded = MomentumModel(robot, HoverPidParams(), Payload(PayloadParams(), 9.81, 0.1), 0.0,
                           state.R_B)
    assert compiled_loop(make("egj"), state, loaded, command, euler) is None


def test_heun_and_numpy_runs_take_the_step_by_step_route(monkeypatch):
    run, *_ = _setup("paper/s6_egj_line", integrator="heun")
    assert_same_plan(run(True), run(False))
    run, *_ = _setup("paper/s6_egj_line")
    with monkeypatch.context() as m:
        m.setattr(kernel, "COMPILED", None)
        numpy_plan = run(True)
    np.testing.assert_allclose(numpy_plan.q, run(True).q, rtol=1e-10, atol=1e-10)
