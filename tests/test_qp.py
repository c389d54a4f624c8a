"""The core QP step (uamqp.qp.method.QpMethod) on the paper's planar robot: it reduces to EGJ /
GJ where the maths says so, backends agree, limits hold, the soft weight interpolates, the
fallback ladder is taken and recorded, and nonsense options are rejected."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from test_fast_step import textbook_rows

from uamqp.core.methods import IkMethod
from uamqp.core.planner import plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.core.tasks import PLANAR_TASK
from uamqp.errors import ParameterError, SolverNotFoundError
from uamqp.methods import (
    METHODS,
    available_methods,
    install_hint,
    is_qp,
    known_method_names,
    make_method,
)
from uamqp.qp.backends import NATIVE_BACKENDS, QpBackend
from uamqp.qp.formulation import QP_SOURCES
from uamqp.qp.method import QpMethod
from uamqp.qp.options import QpOptions
from uamqp.qp.problem import QpProblem
from uamqp.qp.viability import ROUND_TOL, ViabilityBounds
from uamqp.robot import RobotState, paper_robot
from uamqp.robot.table1 import LinkParams, UamParams
from uamqp.runner import hover_for, make_method_for, prepare, run_scenario
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

pytestmark = pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")

S6 = shipped_dir() / "paper" / "s6_egj_line.yaml"
QP_DIR = shipped_dir() / "qp"
NATIVE = ["qp-proxqp", "qp-osqp", "qp-daqp", "qp-quadprog"]


def _backend(name: str) -> str:
    if name not in available_methods():
        pytest.skip(f"{name} not installed ({install_hint(name)})")
    return name


def _scenario(path: Path, **traj):
    data = yaml.safe_load(path.read_text())
    data["trajectory"].update(traj)
    return load_scenario(yaml.safe_dump(data), methods=known_method_names())


class Tee(IkMethod):
    """Runs ``lead`` (whose answer drives the plan) and calls every ``other`` on the very
    same inputs, keeping their answers."""

    def __init__(self, lead: IkMethod, others: dict[str, IkMethod]) -> None:
        super().__init__(lead.robot, lead.task, lead.dt_s)
        self.lead, self.others = lead, others
        self.lead_dq: list[np.ndarray] = []
        self.dq: dict[str, list[np.ndarray]] = {k: [] for k in others}
        self.status: dict[str, list[StepStatus]] = {k: [] for k in others}
        self.torque: dict[str, list[float]] = {k: [] for k in others}

    def reset(self):
        self.lead.reset()
        for m in self.others.values():
            m.reset()

    def commit(self, dq):
        self.lead.commit(dq)
        for m in self.others.values():
            m.commit(dq)

    def solve(self, state, h, v_task, k_arm_target):
        res = self.lead.solve(state, h, v_task, k_arm_target)
        self.lead_dq.append(res.dq.copy())
        for k, m in self.others.items():
            r = m.solve(state, h, v_task, k_arm_target)
            self.dq[k].append(r.dq.copy())
            self.status[k].append(r.status)
            self.torque[k].append(r.torque_residual)
        return res


def _make(sc, name, robot, task, options):
    opts = dict(options)
    if METHODS[name].kind == "exact":
        opts.setdefault("singular_condition", sc.method.singular_condition)
    return make_method(name, robot, task, sc.ik.dt_s, opts)


def _tee_run(sc, lead: str, others: dict[str, tuple[str, dict]], lead_options=None) -> Tee:
    robot, q0, traj, payload = prepare(sc)
    task = sc.task_spec()
    assert task == PLANAR_TASK
    tee = Tee(_make(sc, lead, robot, task, lead_options or {}),
              {k: _make(sc, n, robot, task, o) for k, (n, o) in others.items()})
    plan = plan_open_loop(tee, robot, traj, q0, task=task, options=sc.plan_options(),
                          hover=hover_for(sc, robot, q0), payload=payload)
    assert plan.final_status == "completed"
    return tee


@pytest.fixture(scope="module")
def s6():
    return load_scenario(S6, methods=known_method_names())


# -- reduction to the paper's methods ---------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name", NATIVE)
def test_hard_mode_equals_egj_on_the_paper_line(s6, name):
    """No inequality is active on s6: hard mode (exact-penalty slacks) is the exact EGJ at
    every one of 5001 steps, which also makes every backend agree with every other to 1e-8
    rad/s. ``kkt_shortcut: false``: the backend itself solves every step; with it (the
    default) the KKT shortcut takes the equality solution, which is the same."""
    _backend(name)
    tee = _tee_run(s6, "egj", {name: (name, {"torque_mode": "hard", "kkt_shortcut": False}),
                               "fast": (name, {"torque_mode": "hard"})})
    assert len(tee.lead_dq) == 5001
    for k in (name, "fast"):
        assert all(s is StepStatus.OPTIMAL for s in tee.status[k])
        diff = np.max(np.abs(np.array(tee.dq[k]) - np.array(tee.lead_dq)))
        assert diff < 1e-8, f"{name} ({k}) differs from egj by {diff:.3e} rad/s"


@pytest.mark.slow
@pytest.mark.parametrize("name", NATIVE)
def test_without_torque_row_qp_is_the_gj_pseudo_inverse(s6, name):
    """min 1/2 |dq|^2 s.t. J_G dq = r is the Moore-Penrose solution (Eq. 8 / Eq. 26)."""
    _backend(name)
    sc = _scenario(S6, half_duration_s=1.0)
    tee = _tee_run(sc, "gj", {name: (name, {"torque_mode": "off"})})
    diff = np.max(np.abs(np.array(tee.dq[name]) - np.array(tee.lead_dq)))
    assert diff < 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("name", NATIVE)
def test_backends_agree_in_soft_and_bounded_modes(name):
    """A problem that is not the EGJ (soft / bounded torque): each backend gives the same dq
    as DAQP (active set, exact to round-off) on the same states."""
    _backend(name)
    _backend("qp-daqp")
    sc = _scenario(S6, half_duration_s=1.0)
    for opts in ({"torque_mode": "soft", "torque_weight": 10.0},
                 {"torque_mode": "bounded", "tau_max_Nm": 0.05}):
        tee = _tee_run(sc, "qp-daqp", {name: (name, {**opts, "kkt_shortcut": False})},
                       lead_options=opts)
        diff = np.max(np.abs(np.array(tee.dq[name]) - np.array(tee.lead_dq)))
        assert diff < 1e-6, f"{name} {opts}: {diff:.3e}"


@pytest.mark.slow
def test_soft_weight_sweep_moves_from_gj_to_egj(s6):
    """Per step on the same states, the torque-row residual decreases monotonically with
    the soft weight, from the GJ value (weight 0) towards EGJ's zero."""
    name = _backend("qp-daqp")
    weights = [0.0, 1e-2, 1.0, 1e2, 1e4, 1e6, 1e8]
    sc = _scenario(S6, half_duration_s=1.0)
    others = {f"w{w:g}": (name, {"torque_mode": "soft", "torque_weight": w}) for w in weights}
    others["gj"] = ("gj", {})
    tee = _tee_run(sc, "egj", others)
    tau = np.array([tee.torque[f"w{w:g}"] for w in weights])  # (weights, steps)
    assert np.all(np.diff(tau, axis=0) <= 1e-12 + 1e-9 * tau[:-1])
    np.testing.assert_allclose(tee.dq["w0"], tee.dq["gj"], atol=1e-9)
    np.testing.assert_allclose(tau[0], tee.torque["gj"], atol=1e-12)
    assert np.max(tau[0]) > 1e-6  # GJ really leaves a torque
    assert np.max(tau[-1]) < 1e-3 * np.max(tau[0])
    np.testing.assert_allclose(tee.dq["w1e+08"], tee.lead_dq, atol=1e-4)


# -- limits in the workspace-aware scenarios --------------------------------------------------


def _plan(sc, name, options=None):
    robot, q0, traj, payload = prepare(sc)
    task = sc.task_spec()
    if options is None:
        m, _ = make_method_for(sc, name, robot, task)
    else:
        m = _make(sc, name, robot, task, options)
    plan = plan_open_loop(m, robot, traj, q0, task=task, options=sc.plan_options(),
                          hover=hover_for(sc, robot, q0), payload=payload)
    K = plan.steps_completed
    qa, dq = plan.theta[:K], plan.dtheta[:K]
    viol = max(0.0, float(np.max(qa - robot.q_max)), float(np.max(robot.q_min - qa)),
               float(np.max(np.abs(dq) - robot.dq_max)))
    return plan, viol


WORKSPACE = sorted(p.name for p in QP_DIR.glob("*.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("scenario", WORKSPACE)
def test_limits_hold_where_egj_violates_them(scenario):
    sc = load_scenario(QP_DIR / scenario, methods=known_method_names())
    plan_e, viol_e = _plan(sc, "egj", {})
    assert plan_e.final_status != "completed" or viol_e > 1e-3, "egj should break a limit"
    name = _backend(sc.method.name)
    plan_q, viol_q = _plan(sc, name)
    assert plan_q.final_status == "completed"
    assert viol_q <= 1e-9
    assert np.all(np.isin(plan_q.status[:plan_q.steps_completed],
                          ["optimal", "torque_relaxed", "tracking_relaxed"]))


# -- one QP per step: statuses from the answer, no chatter -------------------------------------

THETA_S6 = np.array([0.6, -1.7333, 1.0266])


def _state(n=3, links=None, options=None, backend="qp-daqp"):
    """A QP method and a (state, momentum, v, k_arm target) of the s6 start state, moving."""
    params = UamParams(links=tuple(links or (LinkParams(),) * n))
    robot = paper_robot(params, "planar")
    name = _backend(backend)
    m = make_method(name, robot, PLANAR_TASK, 1e-3, options or {})
    m.reset()
    st = RobotState(robot).update(robot.configuration(THETA_S6))
    return m, st, np.zeros(6), np.array([0.02, 0.012]), st.arm_gravity_moment * 1e-3


def test_feasible_step_is_optimal_with_tight_residuals():
    m, st, h, v, target = _state()
    assert isinstance(m, QpMethod)
    r = m.solve(st, h, v, target)
    assert r.status is StepStatus.OPTIMAL and r.info["qp_fallback"] == 0.0
    assert QP_SOURCES[int(r.info["qp_source"])] == "shortcut"
    assert np.isnan(r.info["qp_iterations"])  # no backend was called
    assert r.tracking_residual < 1e-12 and r.torque_residual < 1e-12
    assert r.limit_violation == 0.0


def test_infeasible_hard_step_relaxes_torque_then_tracking():
    """Statuses follow from the one QP's answer: a blocked joint 3 leaves no room for zero
    torque (torque_relaxed, tracking exact: w_track >> w_tau); all joints nearly blocked,
    the EE cannot follow (tracking_relaxed), the box still kept."""
    links = (LinkParams(), LinkParams(), LinkParams(q_min_rad=0.9266, q_max_rad=1.1266))
    m, st, h, v, target = _state(links=links, options={"position_margin_rad": 0.0999})
    r = m.solve(st, h, v, target)
    assert r.status is StepStatus.TORQUE_RELAXED and r.status.usable
    assert r.tracking_residual < 1e-12 and r.torque_residual > 1e-9
    assert r.limit_violation == 0.0
    slow = (LinkParams(dq_max_rad_s=1e-3),) * 3
    m, st, h, v, target = _state(links=slow)
    r = m.solve(st, h, v, target)
    assert r.status is StepStatus.TRACKING_RELAXED
    assert r.tracking_residual > 1e-3 and np.max(np.abs(r.dq)) <= 1e-3 + 1e-12


def test_relaxed_answer_is_the_least_torque_under_exact_tracking():
    """On the torque-relaxed step the exact penalty gives the smallest |f dq - b| the box and
    the tracking rows allow: a brute-force scan of the tracking line inside the box finds
    nothing smaller."""
    links = (LinkParams(), LinkParams(), LinkParams(q_min_rad=0.9266, q_max_rad=1.1266))
    m, st, h, v, target = _state(links=links, options={"position_margin_rad": 0.0999})
    r = m.solve(st, h, v, target)
    rows = m.rows
    A, rhs = rows.J, v - rows.drift
    f, b = rows.F[0], rows.torque_rhs(target)[0]
    z = np.linalg.svd(A)[2][-1]  # null space of the tracking rows (n = 3)
    p = np.linalg.lstsq(A, rhs, rcond=None)[0]
    best = np.inf
    for s in np.linspace(-50, 50, 200001):
        x = p + s * z
        if np.all(x >= m.lower - 1e-12) and np.all(x <= m.upper + 1e-12):
            best = min(best, abs(f @ x - b))
    assert np.isfinite(best)
    assert r.torque_residual <= best + 1e-9


class _Garbage(QpBackend):
    """A backend that says 'solved' with a NaN answer."""

    name = "garbage"

    def solve(self):
        return np.full(self.problem.n, np.nan), "solved"


def _recording(m: QpMethod) -> list:
    """Keep every QpAnswer of ``m``'s StepQp (its backend and reason)."""
    answers = []
    solve = m.qp.solve

    def rec(*args, **kw):
        ans = solve(*args, **kw)
        answers.append(ans)
        return ans

    m.qp.solve = rec
    return answers


def test_garbage_answer_is_never_a_step():
    """An unchecked answer is never a step: with the fallback the exact dense backend
    answers (recorded), without it the step fails with the reason."""
    _backend("qp-daqp")
    _, st, h, v, target = _state()
    robot = st.robot
    opts = QpOptions(kkt_shortcut=False)  # the backend answers every step
    ok = QpMethod(robot, PLANAR_TASK, 1e-3, opts, _Garbage, "qp-garbage")
    ok.reset()
    answers = _recording(ok)
    r = ok.solve(st, h, v, target)
    assert r.status is StepStatus.OPTIMAL and r.info["qp_fallback"] == 1.0
    assert QP_SOURCES[int(r.info["qp_source"])] == "fallback"  # never counted as garbage's
    assert np.isfinite(r.dq).all() and r.torque_residual < 1e-9
    assert answers[0].backend == "daqp"
    assert "garbage: not finite" in answers[0].reason
    bad = QpMethod(robot, PLANAR_TASK, 1e-3, opts, _Garbage, "qp-garbage", fallback=False)
    bad.reset()
    r = bad.solve(st, h, v, target)
    assert r.status is StepStatus.FAILED and not r.status.usable
    assert "no backend gave a checked answer" in r.reason
    assert "garbage: not finite" in r.reason


def _flips(x: np.ndarray, threshold: float = 0.05) -> int:
    """Sign changes between values whose magnitude exceeds ``threshold``."""
    big = x[np.abs(x) > threshold]
    return int(np.count_nonzero(np.diff(np.sign(big)) != 0))


# torque-row sign flips above 0.05 N m allowed per scenario (in the IK's rows); the old
# ladder gave 28 on qp_egj_limits_3dof in the validation simulator
FLIPS = {"qp_3dof_same_task.yaml": 1, "qp_4dof_zero_torque.yaml": 0,
         "qp_egj_limits_3dof.yaml": 1, "qp_load_limits.yaml": 0}


@pytest.mark.slow
@pytest.mark.parametrize("scenario", WORKSPACE)
def test_no_chatter_and_acceleration_within_its_limit(scenario):
    """Every commanded rate change stays within ddq_max dt (no bound dropped), and the
    reaction torque in the IK's rows moves continuously: sign flips above 0.05 N m held."""
    sc = load_scenario(QP_DIR / scenario, methods=known_method_names())
    _backend(sc.method.name)
    robot, q0, traj, payload = prepare(sc)
    task = sc.task_spec()
    m, _ = make_method_for(sc, sc.method.name, robot, task)
    taus: list[float] = []
    solve = m.solve

    def record(*args):
        res = solve(*args)
        taus.append(res.info.get("torque_pitch", np.nan) / sc.ik.dt_s)  # N m
        return res

    m.solve = record
    plan = plan_open_loop(m, robot, traj, q0, task=task, options=sc.plan_options(),
                          hover=hover_for(sc, robot, q0), payload=payload)
    assert plan.final_status == "completed"
    assert np.isfinite(taus).all()
    dq = plan.dtheta[:plan.steps_completed - 1]
    ddq = sc.method.options.get("ddq_max_rad_s2")
    if ddq is not None:
        rate_change = np.abs(np.diff(np.vstack([np.zeros(robot.n), dq]), axis=0))
        assert np.max(rate_change) <= ddq * sc.ik.dt_s + 1e-9
    assert _flips(np.array(taus)) <= FLIPS[scenario]



def test_max_iter_null_is_each_backends_own_cap_and_a_number_reaches_it():
    """``max_iter`` null (the default) is the backend's own cap (ProxQP 30, OSQP 400); a
    number is the cap of every iterative backend as given. ProxQP solves cold (its
    equality-constrained guess) with that cap (docs/qp.md, "ProxQP starts cold")."""
    assert QpOptions.from_mapping({}, 3).max_iter is None
    assert QpOptions.from_mapping({"max_iter": 7}, 3).max_iter == 7
    own = {"proxqp": 30, "osqp": 400}
    for name, cls in NATIVE_BACKENDS.items():
        if f"qp-{name}" not in available_methods():
            continue
        p = QpProblem(2, 1, 0)
        p.set_objective([1.0, 0.0, 0.0, 1.0], [0.0, 0.0])
        p.A[:] = [[1.0, 1.0]]
        p.b[:] = p.bl[2:3] = [1.0]
        p.lower[:], p.upper[:] = -10.0, 10.0
        assert cls(p).max_iter == own.get(name), name
        assert cls(p, 7).max_iter == 7, name
        if name == "proxqp":
            from proxsuite import proxqp

            be = cls(p)
            x, why = be.solve()
            assert why == "solved" and np.allclose(x, [0.5, 0.5])
            assert be.qp.settings.max_iter == 30
            assert be.qp.settings.initial_guess == (
                proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS)

# -- validation of options and names ----------------------------------------------------------


@pytest.mark.parametrize("options, key", [
    ({"torque_weight": -1.0}, "torque_weight"),
    ({"torque_weight": float("nan")}, "torque_weight"),
    ({"weights": [1.0, 0.0, 1.0]}, "weights[1]"),
    ({"weights": [1.0, 1.0]}, "weights"),
    ({"tau_max_Nm": 0.0}, "tau_max_Nm"),
    ({"position_gain": 1.5}, "position_gain"),
    ({"ddq_max_rad_s2": -3.0}, "ddq_max_rad_s2"),
    ({"torque_mode": "medium"}, "torque_mode"),
    ({"max_iter": 0}, "max_iter"),
    ({"tracking_weight": 1.0}, "tracking_weight"),
    ({"use_velocity_limits": 1}, "use_velocity_limits"),
    ({"kkt_shortcut": "yes"}, "kkt_shortcut"),
    ({"torque_mode": {"pitch": "firm"}}, "torque_mode.pitch"),
    ({"tracking_penalty": 0.0}, "tracking_penalty"),
])
def test_nonsense_options_are_rejected(options, key):
    with pytest.raises(ParameterError) as e:
        QpOptions.from_mapping(options, 3)
    assert e.value.field == f"method.options.{key}"
    assert "expected" in str(e.value)
    # ...and the registry rejects them the same way when the method is made
    with pytest.raises(ParameterError) as e:
        make_method(_backend("qp-daqp"), paper_robot(UamParams.table1(3), "planar"),
                    PLANAR_TASK, 1e-3, options)
    assert e.value.field == f"method.options.{key}"


def test_bad_joint_limits_are_rejected():
    with pytest.raises(ParameterError, match="q_min"):
        ViabilityBounds(np.array([0.0, 1.0]), np.array([1.0, 0.5]), np.ones(2), 1e-3)
    with pytest.raises(ParameterError, match="position_margin_rad"):
        ViabilityBounds(np.array([0.0]), np.array([0.1]), np.ones(1), 1e-3, margin=0.05)
    with pytest.raises(ParameterError, match="dq_max"):
        ViabilityBounds(np.array([0.0]), np.array([1.0]), np.zeros(1), 1e-3)
    with pytest.raises(ParameterError):
        LinkParams(q_min_rad=1.0, q_max_rad=0.0)
    # a margin that leaves a paper joint no range is named when the QP is made
    narrow = paper_robot(UamParams(links=(LinkParams(), LinkParams(),
                                          LinkParams(q_min_rad=0.9, q_max_rad=1.1))), "planar")
    with pytest.raises(ParameterError, match="position_margin_rad"):
        make_method(_backend("qp-daqp"), narrow, PLANAR_TASK, 1e-3,
                    {"position_margin_rad": 0.15})


def test_names_are_explicit_and_uninstalled_ones_give_a_hint():
    names = [k for k in METHODS if is_qp(k)]
    assert "qp" not in names and set(NATIVE) <= set(names)
    assert set(NATIVE) & set(available_methods())
    assert set(names) <= set(known_method_names())
    robot = paper_robot(UamParams(), "planar")
    missing = [n for n in names if n not in available_methods()]
    if missing:
        with pytest.raises(SolverNotFoundError, match="pip install"):
            make_method(missing[0], robot)
    with pytest.raises(SolverNotFoundError):
        make_method("qp", robot)


def _braking_rates(d: np.ndarray, u: float, dt: float, gain: float) -> np.ndarray:
    """v_brake(d) of docs/qp.md, vectorised: the largest rate that braking at u per step
    stops within gain * d."""
    gd = gain * np.maximum(d, 0.0)
    if np.isinf(u):
        return gd / dt
    with np.errstate(invalid="ignore"):
        m = np.floor((np.sqrt(1.0 + 8.0 * gd / (u * dt)) - 1.0) / 2.0)
        v = gd / ((m + 1.0) * dt) + u * m / 2.0
    return np.where(np.isinf(gd), np.inf, v)


def numpy_box(theta, dq_prev, robot, dt, margin, gain, ddq_max):
    """The viable box of docs/qp.md in numpy:

        max(-dq_max, dq_prev - u, -v_brake(q - lo)) <= dq <= min(dq_max, dq_prev + u,
                                                                 v_brake(hi - q))

    lo, hi = q_min + margin, q_max - margin, u = ddq_max dt (inf without one); returns
    (lower, upper, viable)."""
    lo, hi = robot.q_min + margin, robot.q_max - margin
    u = np.inf if ddq_max is None else ddq_max * dt
    up = _braking_rates(hi - theta, u, dt, gain)
    dn = -_braking_rates(theta - lo, u, dt, gain)
    upper = np.minimum(np.minimum(robot.dq_max, dq_prev + u), up)
    lower = np.maximum(np.maximum(-robot.dq_max, dq_prev - u), dn)
    inside = (theta >= lo - ROUND_TOL) & (theta <= hi + ROUND_TOL)
    return lower, upper, bool(np.all(inside) and np.all(lower <= upper + ROUND_TOL))


@pytest.mark.parametrize("ddq_max", [None, 20.0])
def test_core_qp_box_is_the_numpy_viability_box(ddq_max):
    """The box the core QpMethod solves in (read after a step on random states, with the
    previous rates committed) equals the numpy form of docs/qp.md built from the robot's
    limits and the options."""
    rng = np.random.default_rng(7)
    robot = paper_robot(UamParams.table1(3), "planar")
    opts = {"torque_mode": "hard"} if ddq_max is None else {"ddq_max_rad_s2": ddq_max}
    m = make_method(_backend("qp-daqp"), robot, PLANAR_TASK, 1e-3, opts)
    m.reset()
    o = m.options
    n = robot.n
    st = RobotState(robot)
    checked = 0
    for _ in range(50):
        theta = rng.uniform(-2.8, 2.8, n)
        dq_prev = rng.uniform(-0.5, 0.5, n)
        m.commit(dq_prev)
        st.update(robot.configuration(theta))
        r = m.solve(st, np.zeros(6), np.array([0.01, 0.0]), st.arm_gravity_moment * 1e-3)
        lo, hi, viable = numpy_box(theta, dq_prev, robot, 1e-3, o.position_margin_rad,
                                   o.position_gain, ddq_max)
        assert r.status.usable == viable, r.reason
        if viable:  # (a non-viable joint gets the per-step code's recovery box)
            checked += 1
            np.testing.assert_allclose(m.lower, lo, rtol=0, atol=1e-12)
            np.testing.assert_allclose(m.upper, hi, rtol=0, atol=1e-12)
            assert np.all(r.dq >= lo - 1e-9) and np.all(r.dq <= hi + 1e-9)
        else:
            assert "limits not viable" in r.reason
    assert checked >= 25


# sign flips above 0.05 N m of the validation simulator's reaction torque (the old ladder:
# 28 on qp_egj_limits_3dof). The two left there are the braking transient at t = 1.61 s
# (joint 3's braking bound takes over: the commanded acceleration steps by up to 2 ddq_max,
# which this acceleration-level limit allows) and the return of the torque through zero
# at t = 2.7-3.7 s.
VALIDATED_FLIPS = {"qp_egj_limits_3dof.yaml": 2, "qp_4dof_zero_torque.yaml": 0}


@pytest.mark.slow
@pytest.mark.parametrize("scenario", sorted(VALIDATED_FLIPS))
def test_validated_reaction_torque_does_not_chatter(scenario):
    sc = load_scenario(QP_DIR / scenario, methods=known_method_names())
    _backend(sc.method.name)
    run = run_scenario(sc)
    assert run.status == "completed"
    tau = -run.sim.tau[:, 1]  # the planar phi-sense torque
    assert _flips(tau) <= VALIDATED_FLIPS[scenario]
    np.testing.assert_allclose(run.sim.tau[:, [0, 2]], 0.0, atol=1e-9)  # planar: pitch only
    if scenario == "qp_egj_limits_3dof.yaml":  # total variation: 23 N m with the old ladder
        assert np.abs(tau).max() > 0.05  # the limits really cost torque: not vacuous
        assert float(np.sum(np.abs(np.diff(tau)))) < 8.0


class _Noisy(QpBackend):
    """An 'iterative' backend: DAQP's answer plus 1e-6 noise, reported as not converged."""

    name = "noisy"
    iterative = True

    def __init__(self, problem, max_iter=200):
        super().__init__(problem, max_iter)
        from uamqp.qp.backends import DaqpBackend

        self.inner = DaqpBackend(problem, max_iter)
        self.rng = np.random.default_rng(3)

    def solve(self):
        x, _ = self.inner.solve()
        return x + 1e-6 * self.rng.standard_normal(x.size), "max iterations"


@pytest.mark.parametrize("links, options", [
    ((LinkParams(),) * 3, {}),  # every row held, no bound active
    ((LinkParams(), LinkParams(), LinkParams(q_min_rad=0.9266, q_max_rad=1.1266)),
     {"position_margin_rad": 0.0999}),  # joint 3 at its bound, torque row relaxed
])
def test_polish_recovers_the_exact_answer_from_an_inexact_iterate(links, options):
    """An iterative backend's inexact iterate is polished on its active set into the exact
    optimum (the KKT conditions checked), without the fallback backend."""
    _backend("qp-daqp")
    opts = QpOptions.from_mapping({**options, "kkt_shortcut": False}, 3)
    exact, st, h, v, target = _state(links=links, options={**options, "kkt_shortcut": False})
    ref = exact.solve(st, h, v, target)
    m = QpMethod(st.robot, PLANAR_TASK, 1e-3, opts, _Noisy, "qp-noisy")
    m.reset()
    r = m.solve(st, h, v, target)
    assert r.status is ref.status and r.info["qp_fallback"] == 0.0
    assert QP_SOURCES[int(r.info["qp_source"])] == "polish"
    assert QP_SOURCES[int(ref.info["qp_source"])] == "backend"
    assert np.isfinite(ref.info["qp_iterations"]) and ref.info["qp_iterations"] >= 1
    np.testing.assert_allclose(r.dq, ref.dq, rtol=0, atol=1e-12)


def test_core_qp_rows_equal_the_numpy_reference():
    """The rows the core QpMethod solves (tracking J* dq = v - drift, zero torque f dq = b)
    equal the textbook np.linalg form of the planar equations (tests/test_fast_step.py),
    at the s6 start and on random moving states."""
    m, st, h, v, target = _state()
    rng = np.random.default_rng(11)
    for k in range(20):
        if k:
            st.update(np.r_[rng.normal(size=2) * 0.1, rng.normal() * 0.2,
                            rng.uniform(-2.5, 2.5, 3)])
            h = np.zeros(6)
            h[[0, 2, 4]] = rng.normal(size=3) * 0.1
            target = np.array([0.0, rng.normal() * 0.01, 0.0])
        m.solve(st, h, v, target)
        J_G, rhs, f, b, _, _ = textbook_rows(st, h, v, target)
        rows = m.rows
        np.testing.assert_allclose(rows.A, np.vstack([J_G, f]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.r_[v - rows.drift, rows.torque_rhs(target)],
                                   np.r_[rhs, b], rtol=0, atol=1e-12)
