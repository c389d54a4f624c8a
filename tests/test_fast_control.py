"""The closed-loop controller's compiled step (``kernel.COMPILED.ControlStep``: measured
state, momentum, Eq. 31 and the integrated zero-torque target, v_task and the method's
compiled step in one call) against its Python step (``ClosedLoopController._fast = None``):
the same StepResult, field by field, on every step of every shipped scenario but the trolley
ones, fed the plan's own states as the measurement, with and without the applied arm rates;
the same stop where the command blows up; the Python step wherever the compiled one does not
apply (a held payload, orientation rows, the numpy reference)."""

from __future__ import annotations

import math
import os

import numpy as np
import pinocchio as pin
import pytest
from zero_g_arm import arm3, past_the_reach

import uamqp
from uamqp import kernel
from uamqp.core.closed_loop import ClosedLoopController
from uamqp.core.result import StepStatus
from uamqp.robot.library import robots_available

pytestmark = pytest.mark.skipif(
    kernel.COMPILED is None or os.environ.get("UAMQP_KERNEL", "").strip().lower() == "numpy",
    reason="no compiled kernel (the Python step is the only one)")
EXACT_TOL, QP_TOL = 1e-10, 1e-8
FIELDS = ("tracking_residual", "torque_residual", "condition", "limit_violation",
          "rate_ratio")


def _shipped() -> list[str]:
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario, shipped_names

    return [n for n in shipped_names()
            if load_scenario(resolve_scenario(n)).method.name != "trolley"]


def _setup(name: str):
    """(controller factory, measured q (K, nq), v (K, nv), the method's name) of a shipped
    scenario; ``factory.applied`` (K, n): the arm rates held over each step (the plan's)."""
    from uamqp.core.planner import plan_open_loop
    from uamqp.runner import hover_for, make_method_for, prepare
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario

    if ("hextilt" in name or "borinot" in name) and not robots_available():
        pytest.skip("example-robot-data (the optional 'robots' extra) is not installed")
    sc = load_scenario(resolve_scenario(name))
    robot, th0, trajectory, payload = prepare(sc)
    task, opts = sc.task_spec(), sc.plan_options()
    plan = plan_open_loop(make_method_for(sc, sc.method.name, robot, task)[0], robot,
                          trajectory, th0, task=task, options=opts,
                          hover=hover_for(sc, robot, th0), payload=payload)
    K = min(plan.steps_completed + 1, len(plan.q))  # and the step where the plan stopped
    while K > 1 and not np.isfinite(plan.q[K - 1]).all():
        K -= 1
    q = plan.q[:K]
    v = np.zeros((K, robot.nv))
    for k in range(1, K):
        v[k] = pin.difference(robot.model, q[k - 1], q[k]) / opts.dt_s

    def make(compiled: bool) -> ClosedLoopController:
        ctrl = ClosedLoopController(
            robot, make_method_for(sc, sc.method.name, robot, task)[0], trajectory, task=task,
            dt_s=opts.dt_s, ee_feedback_gain_per_s=opts.ee_feedback_gain_per_s,
            payload=payload)
        if not compiled:
            ctrl._fast = None
        ctrl.reset()
        return ctrl
    # the held arm rates: 90 % of the plan's (a lagging actuator; the plan's own rates are
    # v's arm entries to rounding, and replacing them would change nothing)
    make.applied = 0.9 * np.vstack([np.zeros((1, robot.n)), plan.dtheta[:K - 1]])
    return make, q, v, sc.method.name


def assert_same_result(a, b, tol: float, method: str, where) -> None:
    """The same status and reason; dq, the base rate, the residuals, the condition, the
    limit violation, the rate ratio and every info entry to ``tol``; the QP source exactly
    and the iterations exactly but for the iterative backends (not reproducible run to run)."""
    assert (a.status, a.reason) == (b.status, b.reason), where
    np.testing.assert_allclose(a.dq, b.dq, rtol=tol, atol=tol, err_msg=str(where))
    np.testing.assert_allclose(a.base_rate, b.base_rate, rtol=tol, atol=tol, err_msg=str(where))
    assert a.info.keys() == b.info.keys(), where
    pairs = [(f, getattr(a, f), getattr(b, f)) for f in FIELDS]
    pairs += [(key, a.info[key], y) for key, y in b.info.items()]
    for key, x, y in pairs:
        if key == "qp_iterations" and method in ("qp-proxqp", "qp-osqp"):
            continue
        exact = key.startswith("qp_")
        same = (math.isnan(x) and math.isnan(y)) or (
            x == y if exact else abs(x - y) <= tol * (1 + abs(y)))
        assert same, (key, x, y, where)


def run_both(make, q, v, method: str, applied: bool):
    """Both controllers over the measurements (``applied``: with the held arm rates);
    (steps taken, steps the compiled one took)."""
    fast, ref = make(True), make(False)
    tol = QP_TOL if method.startswith("qp-") else EXACT_TOL
    calls = {"n": 0}
    if fast._fast is not None:
        run = fast._fast.run

        class Counted:
            def run(self, *a):
                got = run(*a)
                calls["n"] += got is not None
                return got
        fast._fast = Counted()
    for k in range(len(q)):
        t = k * fast.dt_s
        held = make.applied[k] if applied else None
        a = fast.step(t, q[k], v[k], held)
        b = ref.step(t, q[k], v[k], held)
        assert_same_result(a, b, tol, method, k)
        if not b.status.usable:
            return k + 1, calls["n"]
    return len(q), calls["n"]


@pytest.mark.parametrize("name", _shipped())
def test_every_shipped_controller_step_equals_the_python_step(name):
    make, q, v, method = _setup(name)
    steps, taken = run_both(make, q, v, method, applied=False)
    assert steps >= 1
    ctrl = make(True)
    if ctrl._fast is not None and ctrl.payload is None and steps > 1:  # it took steps
        assert taken > 0


@pytest.mark.parametrize("name", ["spatial/arm7_qp_limits_circle", "spatial/arm7_egj_line",
                                  "paper/s6_egj_line"])
def test_the_applied_arm_rates_enter_as_in_the_python_step(name):
    make, q, v, method = _setup(name)
    steps, taken = run_both(make, q, v, method, applied=True)
    assert steps > 100 and taken > 0.9 * steps
    plain = make(True)  # the held rates changed the command
    held = make(True)
    k = steps // 2
    for i in range(k + 1):
        a = plain.step(i * plain.dt_s, q[i], v[i])
        b = held.step(i * held.dt_s, q[i], v[i], make.applied[i])
    assert np.abs(a.dq - b.dq).max() > 1e-6


@pytest.mark.parametrize("method_name", ["gj", "qp-daqp"])  # egj: 6 rows > 3 joints
def test_a_user_loop_past_the_reach_stops_as_the_python_step_stops(method_name):
    """The user's loop of tests/test_blowup_status.py (a zero-gravity kinematic plant that
    integrates the command, the path 0.6 m past the arm's reach): the same results step by
    step, the compiled step handing back the steps past the rate limits, the same stop."""
    robot = arm3()
    task = uamqp.TaskSpec.default_for(robot.base)
    dt = 1e-3
    q, path = past_the_reach(robot)
    ctrls = []
    for compiled in (True, False):
        ctrl = ClosedLoopController(robot, uamqp.make_method(method_name, robot, task, dt),
                                    path, task=task, dt_s=dt)
        if not compiled:
            ctrl._fast = None
        ctrl.reset()
        ctrls.append(ctrl)
    assert ctrls[0]._fast is not None
    v = np.zeros(robot.nv)
    statuses = []
    for k in range(3000):
        a = ctrls[0].step(k * dt, q, v)
        b = ctrls[1].step(k * dt, q, v)
        tol = QP_TOL if method_name.startswith("qp") else EXACT_TOL
        assert_same_result(a, b, tol, method_name, k)
        statuses.append(b.status)
        if not b.status.usable:
            break
        v = np.zeros(robot.nv)
        v[: robot.nb], v[6:] = b.base_rate, b.dq
        q = pin.integrate(robot.model, q, v * dt)
    assert statuses[0].usable and len(set(statuses)) > 1, set(statuses)
    if method_name == "gj":  # the exact method says it: the kernel handed these steps back
        assert StepStatus.RATE_LIMIT_EXCEEDED in statuses
    else:  # the QP keeps the limits and relaxes the tracking
        assert StepStatus.TRACKING_RELAXED in statuses


def test_where_the_compiled_step_does_not_apply_the_python_step_runs():
    make, *_ = _setup("spatial/arm7_egj_line")
    assert make(True)._fast is not None
    for name in ("spatial/arm7_qp_load_picking", "spatial/hextilt_rotor_strike"):
        make, q, v, _ = _setup(name)
        ctrl = make(True)
        if "load" in name:  # compiled before the grasp, the Python step after it
            assert ctrl._fast is not None and ctrl.payload is not None
        else:  # limit objects (the collision dampers): no compiled step
            assert ctrl._fast is None


def test_read_only_lists_and_strided_inputs_give_the_python_steps_results():
    """The measurement as a read-only array, a list, or a strided view: the compiled step
    reads it (copying what it cannot view) and gives the Python step's results."""
    make, q, v, method = _setup("spatial/arm7_qp_limits_circle")
    fast, ref = make(True), make(False)
    wide = np.zeros((len(q), 2 * q.shape[1]))
    wide[:, ::2] = q
    for k in range(300):
        qk, vk = q[k].copy(), v[k].copy()
        qk.flags.writeable = vk.flags.writeable = False
        inputs = [(qk, vk), (q[k].tolist(), v[k].tolist()), (wide[k, ::2], v[k])][k % 3]
        a = fast.step(k * fast.dt_s, *inputs)
        b = ref.step(k * ref.dt_s, q[k], v[k])
        assert_same_result(a, b, QP_TOL, method, k)
