"""The baselines people use today (issue 9, item 3): ``fixed-base`` arm IK and pink's QP IK,
as core methods, against the pseudo-inverse, the planner, the 3-D validation simulator and
the whole-body ``gj`` where physics says they must agree."""

from __future__ import annotations

import math
import sys
from dataclasses import replace

import numpy as np
import pytest
import test_core_rows as rows_tests
from test_core_planner import Line3, _balanced, _scenario

from uamqp.core.baselines import PEERS_HINT, FixedBaseIK, PinkIK, pink_model
from uamqp.core.planner import PlanOptions, plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.core.tasks import PLANAR_TASK, TaskSpec
from uamqp.errors import ParameterError, SolverNotFoundError
from uamqp.methods import METHODS, make_method
from uamqp.robot.parametric import build_parametric, paper_robot
from uamqp.robot.state import RobotState
from uamqp.simulation.validation import ValidationSimulator

HAS_PINK = "pink" in sys.modules or __import__("importlib").util.find_spec("pink") is not None
needs_pink = pytest.mark.skipif(not HAS_PINK, reason='pink missing: pip install "uamqp-ik[peers]"')
THETA7 = np.array([0.3, -0.5, 0.2, 0.8, -0.3, 0.6, 0.1])
NO_TORQUE = TaskSpec(zero_torque_axes=())


def seven_dof(uav_scale: float = 1.0):
    """The 7-DOF free flyer of the core tests; ``uav_scale`` multiplies the UAV's mass and
    inertia (a very heavy UAV barely moves)."""
    spec = rows_tests.seven_dof_spec()
    if uav_scale != 1.0:
        spec = replace(spec, uav_mass_kg=spec.uav_mass_kg * uav_scale,
                       uav_inertia_kgm2=tuple(tuple(x * uav_scale for x in row)
                                              for row in spec.uav_inertia_kgm2))
    return build_parametric(spec, "free_flyer")


def random_state(robot, rng, state):
    q = robot.configuration(rng.uniform(-1.2, 1.2, robot.n))
    if robot.base == "free_flyer":
        q[:3] = rng.normal(size=3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
    return state.update(q)


def test_registry_names():
    assert {"fixed-base", "pink"} <= set(METHODS)
    assert isinstance(make_method("fixed-base", seven_dof(), NO_TORQUE), FixedBaseIK)


# -- fixed-base -----------------------------------------------------------------------------
FB_CASES = [("paper_planar", PLANAR_TASK), ("paper_free_flyer", PLANAR_TASK),
            ("seven_dof", TaskSpec()), ("seven_dof", TaskSpec(orientation=True))]
ROBOTS = {"paper_planar": lambda: paper_robot(base="planar"),
          "paper_free_flyer": lambda: paper_robot(base="free_flyer"),
          "seven_dof": seven_dof}


@pytest.mark.parametrize("name,task", FB_CASES)
def test_fixed_base_is_the_arm_pseudo_inverse(name, task, rng, unlimited):
    """dq = (S J_em)^+ v_task at random states (any base pose, momentum ignored); base rate 0;
    residual in its own model ~0; no torque model (NaN); condition = cond_2(S J_em)."""
    robot = ROBOTS[name]()
    method = unlimited(make_method("fixed-base", robot, task))
    state = RobotState(robot)
    for _ in range(5):
        random_state(robot, rng, state)
        v = rng.normal(size=task.n_ee) * 0.1
        res = method.solve(state, rng.normal(size=6), v, rng.normal(size=3))
        J = state.J_em[task.ee_rows]
        assert res.status is StepStatus.SOLVED and res.reason == ""
        np.testing.assert_allclose(res.dq, np.linalg.pinv(J) @ v, rtol=1e-9, atol=1e-12)
        assert res.base_rate.shape == (robot.nb,) and not res.base_rate.any()
        assert res.tracking_residual < 1e-12 and math.isnan(res.torque_residual)
        assert res.condition == pytest.approx(np.linalg.cond(J), rel=1e-9)
        assert set(res.info) == {f"track_{k}" for k in task.ee_row_names}


def test_fixed_base_statuses():
    """A straight arm is singular, and so is a y row for the paper's x-z arm on a free flyer;
    more EE rows than arm DOF is insufficient_dof; a non-finite command fails; each holds the
    arm (dq = 0) and says why."""
    robot = paper_robot(base="planar")
    state = RobotState(robot).update(robot.configuration(np.zeros(3)))  # arm straight down
    res = make_method("fixed-base", robot, PLANAR_TASK).solve(
        state, np.zeros(6), np.array([0.1, 0.0]), np.zeros(3))
    assert res.status is StepStatus.SINGULAR and not res.dq.any()
    assert "method.singular_condition" in res.reason
    strict = make_method("fixed-base", robot, PLANAR_TASK,
                              options={"singular_condition": 1.01})
    state.update(robot.configuration(np.array([0.6, -1.7, 1.0])))
    res = strict.solve(state, np.zeros(6), np.array([0.1, 0.0]), np.zeros(3))
    assert res.status is StepStatus.SINGULAR and res.condition > 1.01
    ff = paper_robot(base="free_flyer")
    res = make_method("fixed-base", ff, TaskSpec()).solve(
        RobotState(ff).update(ff.configuration(np.array([0.6, -1.7, 1.0]))), np.zeros(6),
        np.array([0.1, 0.1, 0.0]), np.zeros(3))
    assert res.status is StepStatus.SINGULAR and not res.dq.any()
    five = build_parametric(rows_tests.seven_dof_spec(n=5), "free_flyer")
    pose = TaskSpec(orientation=True)
    res = make_method("fixed-base", five, pose).solve(
        RobotState(five).update(five.configuration(np.full(5, 0.3))), np.zeros(6),
        np.ones(6) * 0.01, np.zeros(3))
    assert res.status is StepStatus.INSUFFICIENT_DOF and "6 EE rows" in res.reason
    assert not res.dq.any()
    res = strict.solve(state, np.zeros(6), np.array([np.nan, 0.0]), np.zeros(3))
    assert res.status is StepStatus.FAILED and "non-finite" in res.reason


def _line7(robot, theta0):
    state = RobotState(robot).update(robot.configuration(theta0))
    return Line3(state.ee, [0.06, -0.04, 0.05], 1.0)


def test_fixed_base_plan_tracks_in_its_own_model_with_the_base_fixed():
    """On the 7-DOF line (Heun): the IK's base never moves; every step's rows are solved
    (residual < 1e-12) and the model's EE error grows < 1e-9 m per step (the integrator's
    drift, O(dt^3))."""
    robot = seven_dof()
    traj = _line7(robot, THETA7)
    plan = plan_open_loop(make_method("fixed-base", robot, NO_TORQUE), robot, traj,
                               THETA7, options=PlanOptions(integrator="heun"))
    assert plan.final_status == "completed"
    np.testing.assert_array_equal(plan.q[:, :7], np.tile(plan.q[0, :7], (len(plan.t), 1)))
    assert np.nanmax(plan.tracking_residual) < 1e-12
    err = np.linalg.norm(plan.ee_model - plan.ee_des, axis=1)
    assert np.abs(np.diff(err)).max() < 1e-9 and err.max() < 1e-7
    assert np.isnan(plan.torque_residual).all()


def test_fixed_base_misses_the_path_by_the_base_motion():
    """Replayed in the 3-D simulator (hover PID): the UAV recoils, so fixed-base IK misses the
    line by > 10x GJ's error; with the simulated arm angles on the *initial* base pose the EE
    is on the path (1e-4 m): the whole miss is the base motion it ignored."""
    robot = seven_dof()
    theta0 = _balanced(robot, THETA7, [1, 2])
    traj = _line7(robot, theta0)

    def desired(ts):
        return np.array([traj.sample(t).p for t in ts])

    sim = ValidationSimulator(robot)
    errs = {}
    for name in ("fixed-base", "gj"):
        plan = plan_open_loop(make_method(name, robot, NO_TORQUE), robot, traj,
                                   theta0)
        res = sim.run(plan.t, plan.theta, desired=desired)
        errs[name] = res.ee_error.max()
        if name == "fixed-base":
            state, fixed = RobotState(robot), []
            for th in res.theta[::20]:
                fixed.append(state.update(robot.configuration(th, plan.q[0, :7])).ee)
            miss_fixed = np.linalg.norm(np.array(fixed) - res.ee_des[::20], axis=1).max()
    assert errs["fixed-base"] > 10 * errs["gj"]
    assert errs["fixed-base"] > 3e-3  # m
    assert miss_fixed < 1e-4


# -- pink -----------------------------------------------------------------------------------
def _paper_case(base):
    sc, _, q0, _, _ = _scenario("s5_gj3_line")
    robot = paper_robot(sc.uam_params(), base)
    ee = RobotState(robot).update(robot.configuration(q0)).ee
    return robot, q0, Line3(ee, [0.1, 0.0, -0.05], 1.0), PLANAR_TASK


def _seven_case(_base=None):
    robot = seven_dof()
    return robot, THETA7, _line7(robot, THETA7), NO_TORQUE


PINK_CASES = {"paper_planar": lambda: _paper_case("planar"),
              "paper_free_flyer": lambda: _paper_case("free_flyer"),
              "seven_dof_free_flyer": _seven_case}


@needs_pink
@pytest.mark.parametrize("name", PINK_CASES)
def test_pink_tracks_in_its_own_model(name):
    """pink on the paper robot (planar base, free flyer) and the 7-DOF free flyer: every step
    optimal with finite arm rates; its EE error in its own model stays within fixed-base's
    integration drift plus the integral of its per-step residual; its base belief barely
    moves (< 0.1 % of the EE path: the UAV task penalises the base twist)."""
    robot, theta0, traj, task = PINK_CASES[name]()
    fb = plan_open_loop(make_method("fixed-base", robot, task), robot, traj, theta0)
    method = make_method("pink", robot, task)
    plan = plan_open_loop(method, robot, traj, theta0)
    assert plan.final_status == "completed"
    assert set(plan.status) == {StepStatus.OPTIMAL.value}
    assert np.isfinite(plan.dtheta).all() and np.abs(plan.dtheta).max() < 4.0
    err = np.linalg.norm(plan.ee_model - plan.ee_des, axis=1).max()
    drift = np.linalg.norm(fb.ee_model - fb.ee_des, axis=1).max()
    assert err <= 2 * drift + plan.tracking_residual.sum() * 1e-3 + 1e-7
    assert np.abs(plan.tracking_residual).max() < 1e-3 * 0.1  # < 0.1 % of the path's speed
    nqb = robot.nq - robot.n
    path = np.linalg.norm(traj.d)
    assert np.abs(plan.q[:, :nqb] - plan.q[0, :nqb]).max() < 1e-3 * path
    assert np.isnan(plan.torque_residual).all()


@needs_pink
def test_pink_commands_only_the_arm_and_returns_its_base_belief(rng):
    """dq is the arm part and base_rate the base part of pink's one velocity, whose EE twist is
    the task (pink's own model). With ``base_cost`` 0 the base twist is free: pink moves the
    EE with the base and commands almost no arm motion (< 5 % of fixed-base's; the exact QP
    optimum has ~1e-6 of it, the rest is the solver's accuracy on a Hessian of condition ~1e12
    whose base block is penalised by the 1e-12 damping alone)."""
    robot = seven_dof()
    state = RobotState(robot).update(robot.configuration(THETA7))
    v = np.array([0.05, -0.03, 0.04])
    fb = make_method("fixed-base", robot, NO_TORQUE).solve(state, np.zeros(6), v,
                                                                np.zeros(3))
    for opts in ({}, {"base_cost": 0.0}):
        method = make_method("pink", robot, NO_TORQUE, options=opts)
        conf = method.configuration
        res = method.solve(state, np.zeros(6), v, np.zeros(3))
        assert method.configuration is conf  # built once, updated per step
        assert res.status is StepStatus.OPTIMAL and res.base_rate.shape == (6,)
        full = np.concatenate((res.base_rate, res.dq))
        np.testing.assert_allclose(state.J_e[:3] @ full - v,
                                   [res.info[f"track_{k}"] for k in "xyz"], atol=1e-15)
        assert res.tracking_residual < 1e-3 * np.linalg.norm(v)
    assert np.linalg.norm(res.dq) < 5e-2 * np.linalg.norm(fb.dq)
    assert np.linalg.norm(res.base_rate[:3]) > 0.5 * np.linalg.norm(v)


@needs_pink
def test_heavy_uav_pink_fixed_base_and_gj_agree(rng):
    """A UAV 1e6 times heavier barely moves: gj's rows tend to the arm's own (J* = S (J_em -
    J_eb X), |J_eb X| ~ m_arm / m_UAV), and pink with its UAV task tends to the arm's
    min-norm. Tolerances, relative to |dq_fixed|, from first-order perturbation of the
    pseudo-inverse of J = S J_em (sigma_min its smallest singular value):
      gj:   2 |J_eb X| / sigma_min;
      pink: c_p^2 / sigma_min^2 (posture Tikhonov) + |v| dt |S J_w,m| / sigma_min (pink's
            FrameTask Jacobian Jlog6 at the one-step error (v dt, 0) tilts the position rows
            by -1/2 [v dt]x J_w, the EE angular rows J_w)."""
    robot = seven_dof(uav_scale=1e6)
    dt = 1e-3
    fb = make_method("fixed-base", robot, NO_TORQUE)
    gj = make_method("gj", robot, NO_TORQUE)
    pk = make_method("pink", robot, NO_TORQUE, dt)
    state = RobotState(robot)
    for _ in range(5):
        random_state(robot, rng, state)
        v = rng.normal(size=3) * 0.05
        a = fb.solve(state, np.zeros(6), v, np.zeros(3)).dq
        b = gj.solve(state, np.zeros(6), v, np.zeros(3)).dq
        pk.reset()  # posture target = this state: no pull in the null space
        c = pk.solve(state, np.zeros(6), v, np.zeros(3))
        J = state.J_em[:3]
        s_min = np.linalg.svd(J, compute_uv=False)[-1]
        dJ = np.linalg.norm(gj.rows.J - J, 2)
        assert dJ < 1e-4 * np.linalg.norm(J, 2)  # the base barely moves
        ref = np.linalg.norm(a)
        assert np.linalg.norm(b - a) <= 2 * dJ / s_min * ref
        tol = (pk.options.posture_cost**2 / s_min**2
               + np.linalg.norm(v) * dt * np.linalg.norm(state.J_em[3:], 2) / s_min)
        assert np.linalg.norm(c.dq - a) <= tol * ref
        assert np.linalg.norm(c.base_rate) < 1e-3 * np.linalg.norm(v)


@needs_pink
def test_pink_keeps_the_arm_limits_including_overrides():
    """pink's velocity limits come from the robot's arm limits, overrides included: with
    joint_1 limited to 0.05 rad/s pink keeps it and pays in tracking."""
    robot = seven_dof().with_limits({"joint_1": {"dq_max": 0.05}})
    m = pink_model(robot)
    assert m.velocityLimit[robot.arm[0].idx_v] == 0.05
    assert m.lowerPositionLimit[robot.arm[1].idx_q] == robot.arm[1].q_min
    assert m.upperPositionLimit[0] > 1e20  # the base is unbounded
    state = RobotState(robot).update(robot.configuration(THETA7))
    v = np.array([0.3, -0.2, 0.25])
    free = make_method("fixed-base", robot, NO_TORQUE).solve(state, np.zeros(6), v,
                                                                  np.zeros(3))
    assert abs(free.dq[0]) > 0.05
    res = make_method("pink", robot, NO_TORQUE).solve(state, np.zeros(6), v, np.zeros(3))
    assert res.status is StepStatus.OPTIMAL
    assert abs(res.dq[0]) <= 0.05 + 1e-9
    assert np.abs(res.dq).max() <= 4.0 + 1e-9


def test_pink_missing_gives_the_install_hint(monkeypatch):
    """Without pink, ``make_method("pink")`` raises SolverNotFoundError with the pip hint,
    not an ImportError traceback; fixed-base is unaffected."""
    monkeypatch.setitem(sys.modules, "pink", None)  # import pink -> ImportError
    robot = seven_dof()
    with pytest.raises(SolverNotFoundError) as info:
        make_method("pink", robot, NO_TORQUE)
    e = info.value
    assert 'pip install "uamqp-ik[peers]"' in str(e) and PEERS_HINT in e.hint
    assert e.name == "pink" and "fixed-base" in e.available and "pink" not in e.available
    assert e.__cause__ is None and (e.__context__ is None or e.__suppress_context__)
    assert isinstance(make_method("fixed-base", robot, NO_TORQUE), FixedBaseIK)


@pytest.mark.parametrize("name,opts,field", [
    ("fixed-base", {"solver": "daqp"}, "method.options.solver"),
    ("fixed-base", {"singular_condition": 0.5}, "method.options.singular_condition"),
    ("pink", {"singular_condition": 1e8}, "method.options.singular_condition"),
    ("pink", {"posture_weight": 1.0}, "method.options.posture_weight"),
    ("pink", {"posture_cost": -1.0}, "method.options.posture_cost"),
    ("pink", {"position_cost": 0.0}, "method.options.position_cost"),
    ("pink", {"base_cost": math.inf}, "method.options.base_cost"),
    ("pink", {"damping": "small"}, "method.options.damping"),
    ("pink", {"joint_limits": "yes"}, "method.options.joint_limits"),
    ("pink", {"solver": "no-such-solver"}, "method.options.solver"),
])
def test_options_are_validated(name, opts, field):
    if name == "pink" and not HAS_PINK and set(opts) <= PinkIK.option_keys:
        pytest.skip('pink missing: pip install "uamqp-ik[peers]"')
    with pytest.raises(ParameterError) as info:
        make_method(name, seven_dof(), NO_TORQUE, options=opts)
    assert info.value.field == field
    assert repr(next(iter(opts.values()))) in str(info.value)


@needs_pink
def test_pink_step_solves_the_qp_pink_builds():
    """The arm and base rates are pink's QP optimum (the same tasks through pink.build_ik,
    solved exactly), divided by dt: the wrapper adds nothing."""
    import pink

    robot = seven_dof()
    state = RobotState(robot).update(robot.configuration(THETA7))
    method = make_method("pink", robot, NO_TORQUE, options={"joint_limits": False})
    res = method.solve(state, np.zeros(6), np.array([0.05, -0.03, 0.04]), np.zeros(3))
    prob = pink.build_ik(method.configuration, method.tasks, 1e-3,
                         damping=method.options.damping, limits=[])
    x = np.linalg.solve(prob.P, -prob.q) / 1e-3
    np.testing.assert_allclose(np.concatenate((res.base_rate, res.dq)), x,
                               atol=1e-6 * np.abs(x).max())


def _closed_loop_error(robot, name, theta0, traj, gain):
    from uamqp.core.closed_loop import ClosedLoopController

    ctrl = ClosedLoopController(robot, make_method(name, robot, NO_TORQUE), traj,
                                    dt_s=1e-3, ee_feedback_gain_per_s=gain)
    ctrl.reset()

    def command(k, t, q, v, dq_prev):
        res = ctrl.step(t, q, v, dq_prev)
        return res.dq if res.status.usable else None

    res, done = ValidationSimulator(robot).run_closed_loop(
        command, theta0, duration_s=traj.duration_s, control_dt_s=1e-3,
        desired=lambda ts: np.array([traj.sample(t).p for t in ts]))
    assert done == int(round(traj.duration_s / 1e-3))
    return res.ee_error.max()


@pytest.mark.parametrize("name", ["fixed-base", pytest.param("pink", marks=needs_pink)])
def test_closed_loop_feedback_cannot_replace_the_momentum_model(name):
    """In closed loop on the measured state (EE feedback K = 10/s) a baseline's miss shrinks
    (the feedback sees the recoil), yet stays > 10x GJ's: the base velocity it ignores acts as
    a disturbance the feedback only divides by K (error ~ |J_eb v_b| / K)."""
    robot = seven_dof()
    theta0 = _balanced(robot, THETA7, [1, 2])
    traj = _line7(robot, theta0)
    base_err = _closed_loop_error(robot, name, theta0, traj, 0.0)
    fb_err = _closed_loop_error(robot, name, theta0, traj, 10.0)
    gj_err = _closed_loop_error(robot, "gj", theta0, traj, 10.0)
    assert fb_err < 0.75 * base_err
    assert fb_err > 10 * gj_err
