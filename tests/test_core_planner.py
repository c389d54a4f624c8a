"""The spatial core's open-loop planner, momentum model and closed-loop controller.

The paper's 3-DOF robot on a free flyer must reproduce its planar-base run to 1e-9 (the
planar-base runs are pinned to the deleted planar wing's outputs by tests/test_one_core.py);
a free-floating 7-DOF robot keeps its momentum.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uamqp.core.closed_loop import ClosedLoopController
from uamqp.core.momentum_model import MomentumModel
from uamqp.core.planner import PlanOptions, plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.core.rows import full_velocity
from uamqp.core.tasks import PLANAR_TASK, TaskSpec
from uamqp.hover_pid import HoverPidParams, PidGains
from uamqp.methods import make_method
from uamqp.robot.parametric import build_parametric, paper_robot
from uamqp.robot.state import RobotState
from uamqp.runner import prepare
from uamqp.scenarios import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "paper"


class _Sample3:
    def __init__(self, p, v, a):
        self.p, self.v, self.a = p, v, a


class Line3:
    """p = p0 + d s(t), s a quintic from 0 to 1 over T (zero rate and acceleration at ends)."""

    def __init__(self, p0, d, T: float) -> None:
        self.p0, self.d, self.duration_s = np.asarray(p0, float), np.asarray(d, float), T

    def sample(self, t):
        u = min(max(t / self.duration_s, 0.0), 1.0)
        s = 10 * u**3 - 15 * u**4 + 6 * u**5
        ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / self.duration_s
        dds = (60 * u - 180 * u**2 + 120 * u**3) / self.duration_s**2
        return _Sample3(self.p0 + s * self.d, ds * self.d, dds * self.d)


def _pitch_quat(phi: float) -> np.ndarray:
    """Free-flyer quaternion (x, y, z, w) of the planar attitude phi (axis (0, -1, 0))."""
    return pin.Quaternion(pin.exp3(np.array([0.0, -phi, 0.0]))).coeffs()


def _pitch(quat: np.ndarray) -> float:
    R = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()
    return -float(pin.log3(R)[1])


@cache
def _scenario(name: str):
    """(scenario, planar-base robot, theta0, 3-D path, payload) of a paper case."""
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    return (sc, *prepare(sc))


@cache
def _planar_plan(name: str, integrator: str):
    sc, robot, q0, traj, payload = _scenario(name)
    method = make_method(sc.method.name, robot, PLANAR_TASK, sc.ik.dt_s)
    return plan_open_loop(method, robot, traj, q0, task=PLANAR_TASK,
                          options=PlanOptions(dt_s=sc.ik.dt_s, integrator=integrator),
                          hover=sc.hover_params(), payload=payload)


CASES = [(s, i) for s in ("s6_egj_line", "s5_gj3_line") for i in ("euler", "heun")] + [
    ("s7_egj_load", "euler")]


@pytest.mark.parametrize("name,integrator", CASES)
def test_free_flyer_equals_the_planar_base(name, integrator):
    """The paper robot on a free flyer, started in the x-z plane: joint angles and rates,
    base x, z and pitch, the momentum and the model EE equal the planar base's run to 1e-9
    at every step; y, roll and yaw stay 0 (1e-12)."""
    sc, planar, q0, traj, payload = _scenario(name)
    ref = _planar_plan(name, integrator)
    robot = paper_robot(sc.uam_params(), "free_flyer")
    method = make_method(sc.method.name, robot, PLANAR_TASK, sc.ik.dt_s)
    plan = plan_open_loop(method, robot, traj, q0, task=PLANAR_TASK,
                          options=PlanOptions(dt_s=sc.ik.dt_s, integrator=integrator),
                          hover=sc.hover_params(), payload=payload)
    assert plan.final_status == ref.final_status == "completed"
    K = plan.steps_completed
    assert K == ref.steps_completed == len(ref.t)
    assert np.abs(plan.theta - ref.theta).max() < 1e-9
    assert np.abs(plan.dtheta - ref.dtheta).max() < 1e-9
    np.testing.assert_allclose(plan.theta[1:], plan.theta[:-1] + plan.dtheta[:-1] * sc.ik.dt_s,
                               atol=1e-12)  # forward convention
    assert np.abs(plan.q[:, 0] - ref.q[:, 0]).max() < 1e-9
    assert np.abs(plan.q[:, 2] - ref.q[:, 1]).max() < 1e-9
    pitch = np.array([_pitch(qq[3:7]) for qq in plan.q])
    assert np.abs(pitch - ref.q[:, 2]).max() < 1e-9
    assert np.abs(plan.q[:, 1]).max() < 1e-12
    assert np.abs(plan.q[:, 3]).max() < 1e-12 and np.abs(plan.q[:, 5]).max() < 1e-12
    assert np.abs(plan.h - ref.h).max() < 1e-9
    np.testing.assert_allclose(plan.ee_model, ref.ee_model, atol=1e-9)


def _planar_to_core(robot, q3, v3):
    """Core (q, v) of a planar state (x, z, phi, theta) with rates (x', z', phi', theta')."""
    x, z, phi = q3[:3]
    theta, dtheta = q3[3:], v3[3:]
    if robot.base == "planar":
        return robot.configuration(theta, q3[:3]), np.array(v3, dtype=float)
    q = robot.configuration(theta, np.concatenate(((x, 0.0, z), _pitch_quat(phi))))
    R = pin.exp3(np.array([0.0, -phi, 0.0]))
    v = np.concatenate((R.T @ np.array([v3[0], 0.0, v3[1]]), (0.0, -v3[2], 0.0), dtheta))
    return q, v


@pytest.mark.parametrize("base", ["planar", "free_flyer"])
def test_hover_planar_case_is_eq2(base, rng):
    """Inside the momentum model, U1 and the phi-sense torque are Eq. 2 written out (Table 2
    gains, gravity feed-forward), and y, roll, yaw receive nothing, load included."""
    sc, _, q0, traj, payload = _scenario("s7_egj_load")
    hover = HoverPidParams()
    robot = paper_robot(sc.uam_params(), base)
    state = RobotState(robot)
    m_T, g = robot.total_mass_kg, robot.gravity_mps2
    core = MomentumModel(robot, hover, payload, z_ref_m=0.02, R_ref=np.eye(3))
    for t in (0.5, 2.5):  # before and after the grasp
        q3 = np.concatenate((rng.normal(size=3) * 0.1, q0 + rng.normal(size=3) * 0.2))
        v3 = rng.normal(size=6) * 0.3
        h3, integ2, a = rng.normal(size=3), rng.normal(size=2) * 0.1, rng.normal(size=2)
        q, v = _planar_to_core(robot, q3, v3)
        state.update(q)
        z_B, dz_B = float(state.r_B[2]), float((state.J_B @ v)[2])
        phi = q3[2]
        h6 = np.array([h3[0], 0.0, h3[1], 0.0, -h3[2], 0.0])
        integ4 = np.array([integ2[0], 0.0, -integ2[1], 0.0])
        r = core.rates(state, v, h6, integ4, t, np.array([a[0], 0.0, a[1]]))
        U1 = m_T * g - 37.0 * (z_B - 0.02) - 18.0 * dz_B - 8.0 * integ2[0]  # Eq. 2
        U2 = -40.0 * phi - 3.0 * v3[2] - 35.0 * integ2[1]  # Eq. 2, phi sense
        assert r.U1 == pytest.approx(U1, abs=1e-10)
        assert -r.tau_body[1] == pytest.approx(U2, abs=1e-10)
        assert abs(r.tau_body[0]) < 1e-12 and abs(r.tau_body[2]) < 1e-12
        np.testing.assert_allclose(r.dh[[1, 3, 5]], 0.0, atol=1e-12)
        np.testing.assert_allclose([r.dinteg[0], -r.dinteg[2]], [z_B - 0.02, phi], atol=1e-12)


def test_free_floating_gj_keeps_momentum():
    """g = 0, no thrust and no torque: the model's h stays 0 while GJ moves the 7-DOF arm;
    the EE tracks a 3-D line and the base drifts."""
    import test_core_rows as rows_tests

    robot = build_parametric(rows_tests.seven_dof_spec(gravity=0.0), "free_flyer")
    theta0 = np.array([0.3, -0.5, 0.2, 0.8, -0.3, 0.6, 0.1])
    state = RobotState(robot).update(robot.configuration(theta0))
    traj = Line3(state.ee, [0.06, -0.04, 0.05], 1.0)
    zero = PidGains(0.0, 0.0, 0.0)
    hover = HoverPidParams(z=zero, phi=zero, gravity_feedforward=False)
    task = TaskSpec(zero_torque_axes=())
    plan = plan_open_loop(make_method("gj", robot, task), robot, traj, theta0,
                               task=task, options=PlanOptions(integrator="heun"), hover=hover)
    assert plan.final_status == "completed"
    assert np.abs(plan.h).max() < 1e-12
    assert np.abs(plan.ee_model - plan.ee_des).max() < 1e-5
    assert np.linalg.norm(plan.q[-1, :3] - plan.q[0, :3]) > 1e-3  # the base moved
    assert np.abs(plan.tracking_residual).max() < 1e-10


def _balanced(robot, theta, joints):
    """theta with ``joints`` solved so that the arm CoG lies on the vertical through B (two
    conditions): the arm starts with no gravity moment about B, so zero reaction torque does
    not ask its angular momentum to grow without bound."""
    from scipy.optimize import least_squares

    state = RobotState(robot)
    th = np.array(theta, dtype=float)

    def offset(x):
        th[joints] = x
        state.update(robot.configuration(th))
        return (state.arm_com - state.r_B)[:2]

    sol = least_squares(offset, th[joints], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert np.abs(offset(sol.x)).max() < 1e-12
    return th


def _orientation_error(plan, robot):
    state = RobotState(robot)
    R0 = state.update(plan.q[0]).R_e.copy()
    return max(np.linalg.norm(pin.log3(R0 @ state.update(q).R_e.T)) for q in plan.q[::50])


def test_seven_dof_pose_and_zero_torque_in_3d():
    """Under gravity and the 3-D hover controller, on a 3-D line: GJ with the 6 pose rows
    holds the EE orientation; EGJ with 3 position + 3 torque rows holds every torque row
    (residual < 1e-10) and tracks the line; 6 pose + 3 torque rows exceed 7 DOF."""
    import test_core_rows as rows_tests

    robot = build_parametric(rows_tests.seven_dof_spec(), "free_flyer")
    theta0 = np.array([0.3, -0.5, 0.2, 0.8, -0.3, 0.6, 0.1])
    state = RobotState(robot).update(robot.configuration(theta0))
    traj = Line3(state.ee, [0.06, -0.04, 0.05], 1.0)
    pose = TaskSpec(orientation=True, zero_torque_axes=())
    opts = PlanOptions(integrator="heun", ee_feedback_gain_per_s=10.0)
    plan = plan_open_loop(make_method("gj", robot, pose), robot, traj, theta0,
                               options=opts)
    assert plan.final_status == "completed"
    assert np.abs(plan.ee_model - plan.ee_des).max() < 1e-5
    assert _orientation_error(plan, robot) < 1e-5
    theta_b = _balanced(robot, theta0, joints=[1, 2])  # the 3-D form of Sec. 3's start
    traj = Line3(state.update(robot.configuration(theta_b)).ee, [0.06, -0.04, 0.05], 1.0)
    task = TaskSpec()
    plan = plan_open_loop(make_method("egj", robot, task), robot, traj, theta_b,
                               options=opts)
    assert plan.final_status == "completed"
    assert np.nanmax(plan.torque_residual) < 1e-10
    assert np.abs(plan.ee_model - plan.ee_des).max() < 1e-5
    full = TaskSpec(orientation=True)
    plan = plan_open_loop(make_method("egj", robot, full), robot, traj, theta0)
    assert plan.final_status == "insufficient_dof" and "9 equality rows" in plan.reason


def test_plan_stops_on_insufficient_dof():
    import test_core_rows as rows_tests

    robot = build_parametric(rows_tests.seven_dof_spec(n=5), "free_flyer")
    theta0 = np.full(5, 0.3)
    state = RobotState(robot).update(robot.configuration(theta0))
    method = make_method("egj", robot, TaskSpec())
    plan = plan_open_loop(method, robot, Line3(state.ee, [0.05, 0, 0], 0.5), theta0)
    assert plan.final_status == StepStatus.INSUFFICIENT_DOF.value
    assert plan.steps_completed == 0 and "QP" in plan.reason
    assert plan.status[0] == "insufficient_dof"
    # the stopped step's scalars are recorded, every later sample's are NaN
    assert np.isfinite(plan.build_time_s[0]) and np.isfinite(plan.solve_time_s[0])
    for col in (plan.tracking_residual, plan.torque_residual, plan.condition,
                plan.build_time_s, plan.solve_time_s, plan.loop_time_s):
        assert col.shape == plan.t.shape and np.isnan(col[1:]).all()


def test_closed_loop_free_flyer_equals_the_planar_base():
    """Fed the same measured states (the planar plan around the grasp of the load task, base
    rates from its differences), the controller on a free flyer commands the planar base's
    rates (the planar controller itself is pinned to the deleted wing by test_one_core)."""
    sc, planar, q0, traj, payload = _scenario("s7_egj_load")
    ref = _planar_plan("s7_egj_load", "euler")
    dt = sc.ik.dt_s
    flyer = paper_robot(sc.uam_params(), "free_flyer")
    ctrls = [ClosedLoopController(r, make_method("egj", r, PLANAR_TASK, dt), traj,
                                  task=PLANAR_TASK, dt_s=dt, ee_feedback_gain_per_s=5.0,
                                  payload=payload) for r in (planar, flyer)]
    for c in ctrls:
        c.reset()
    k0 = int(round(payload.params.grasp_time_s / dt)) - 20
    for k in range(k0, k0 + 40):
        t = k * dt
        base_rate = (ref.q[k + 1, :3] - ref.q[k, :3]) / dt
        dq_prev = ref.dtheta[k - 1]
        out = []
        for robot, c in zip((planar, flyer), ctrls):
            q, v = _planar_to_core(robot, ref.q[k], np.concatenate((base_rate, dq_prev)))
            out.append(c.step(t, q, v, dq_prev))
        assert out[0].status.usable and out[1].status.usable
        np.testing.assert_allclose(out[1].dq, out[0].dq, atol=1e-10)


def test_full_velocity_layout():
    robot = paper_robot(base="free_flyer")
    state = RobotState(robot)
    v = full_velocity(state, np.arange(6.0), np.array([6.0, 7.0, 8.0]))
    np.testing.assert_array_equal(v, np.arange(9.0))


def test_simulator_reaction_torque_is_the_rows_prediction():
    """Replayed in the independent 3-D simulator (RK4, 1e-4 s, hover PID): the reaction
    torque under GJ is the one its zero-torque rows predict (|K_arm - K_target| / dt, the
    step's mean, compared at mid-step) to 0.5 % of its peak, and EGJ (3 + 3 rows) removes it."""
    import test_core_rows as rows_tests

    from uamqp.simulation.validation import ValidationSimulator

    robot = build_parametric(rows_tests.seven_dof_spec(), "free_flyer")
    theta0 = _balanced(robot, np.array([0.3, -0.5, 0.2, 0.8, -0.3, 0.6, 0.1]), [1, 2])
    state = RobotState(robot).update(robot.configuration(theta0))
    traj = Line3(state.ee, [0.06, -0.04, 0.05], 1.0)
    sim = ValidationSimulator(robot)
    dt = 1e-3
    gj = plan_open_loop(make_method("gj", robot, TaskSpec()), robot, traj, theta0)
    res = sim.run(gj.t, gj.theta)
    predicted = gj.torque_residual / dt
    simulated = np.interp(gj.t - 0.5 * dt, res.t, res.tau_norm)
    peak = res.tau_norm.max()
    assert peak > 0.5
    assert np.abs(predicted - simulated)[1:].max() < 5e-3 * peak
    egj = plan_open_loop(make_method("egj", robot, TaskSpec()), robot, traj, theta0,
                              options=PlanOptions(integrator="heun"))
    res = sim.run(egj.t, egj.theta)
    assert res.tau_norm.max() < 1e-5  # N m, ~1e-7 against GJ's ~0.85


@pytest.mark.parametrize("integrator, solves", [("euler", 1), ("heun", 2)])
def test_step_times_sum_the_solves_of_the_step(integrator, solves):
    """build_time_s and solve_time_s of a step are its solves' sums (Heun: predictor and
    corrector; the last sample has one solve), here of a method whose solves take 1 + 2 s."""
    import test_core_rows as rows_tests

    robot = build_parametric(rows_tests.seven_dof_spec(n=7), "free_flyer")
    theta0 = np.full(7, 0.3)
    state = RobotState(robot).update(robot.configuration(theta0))
    method = make_method("gj", robot, TaskSpec())
    solve = method.solve

    def timed(*args):
        res = solve(*args)
        res.build_time_s, res.solve_time_s = 1.0, 2.0
        return res

    method.solve = timed
    plan = plan_open_loop(method, robot, Line3(state.ee, [0.02, 0, 0], 0.05), theta0,
                          options=PlanOptions(integrator=integrator))
    assert plan.final_status == "completed"
    np.testing.assert_array_equal(plan.build_time_s[:-1], 1.0 * solves)
    np.testing.assert_array_equal(plan.solve_time_s[:-1], 2.0 * solves)
    assert (plan.build_time_s[-1], plan.solve_time_s[-1]) == (1.0, 2.0)


def test_a_non_finite_model_state_stops_the_run_failed():
    """A usable step whose base rate is not finite (a method defect the rate check cannot
    see) makes the next model state non-finite: the run stops there, status ``failed``, the
    reason naming the step, the samples after it NaN."""
    import test_core_rows as rows_tests

    robot = build_parametric(rows_tests.seven_dof_spec(n=7), "free_flyer")
    theta0 = np.full(7, 0.3)
    state = RobotState(robot).update(robot.configuration(theta0))
    method = make_method("gj", robot, TaskSpec())
    solve = method.solve
    calls = []

    def broken(*args):
        res = solve(*args)
        calls.append(1)
        if len(calls) == 4:
            res.base_rate = res.base_rate.copy()
            res.base_rate[0] = np.inf
        return res

    method.solve = broken
    plan = plan_open_loop(method, robot, Line3(state.ee, [0.02, 0, 0], 0.05), theta0)
    assert plan.final_status == StepStatus.FAILED.value
    assert "not finite after step 3" in plan.reason
    assert plan.steps_completed == 3 and plan.status[3] == "failed"
    assert np.isfinite(plan.q[:4]).all() and np.isnan(plan.q[4:]).all()
