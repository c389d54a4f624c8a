"""The QP step (uamqp.qp): reduces to EGJ / GJ where the maths says so, backends agree,
limits hold, the soft weight interpolates, the fallback ladder is taken and recorded, and
nonsense options are rejected."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from uamqp.errors import ParameterError, SolverNotFoundError
from uamqp.ik.methods import IkMethod
from uamqp.ik.planner import plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.methods import available_methods, known_method_names, make_method
from uamqp.robot.table1 import LinkParams
from uamqp.qp.backends import QpBackend
from uamqp.qp.controller import QpMethod
from uamqp.qp.limits import PositionLimit
from uamqp.qp.options import QpOptions
from uamqp.qp.registry import all_qp_method_names, install_hint
from uamqp.runner import prepare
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
        super().__init__(lead.n)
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
        for m in self.others.values():
            m.commit(dq)

    def solve(self, cfg, momentum, v_des, target):
        res = self.lead.solve(cfg, momentum, v_des, target)
        self.lead_dq.append(res.dq.copy())
        for k, m in self.others.items():
            r = m.solve(cfg, momentum, v_des, target)
            self.dq[k].append(r.dq.copy())
            self.status[k].append(r.status)
            self.torque[k].append(r.torque_residual)
        return res


def _tee_run(sc, lead: str, others: dict[str, tuple[str, dict]], lead_options=None) -> Tee:
    uam, q0, traj, payload = prepare(sc)
    dt = sc.ik.dt_s
    tee = Tee(make_method(lead, uam, dt, sc.exact_options(), lead_options or {}),
              {k: make_method(n, uam, dt, sc.exact_options(), o) for k, (n, o) in others.items()})
    plan = plan_open_loop(tee, uam, traj, q0, options=sc.plan_options(), hover=sc.hover_params(),
                          payload=payload)
    assert plan.final_status == "completed"
    return tee


@pytest.fixture(scope="module")
def s6():
    return load_scenario(S6, methods=known_method_names())


# -- reduction to the paper's methods ---------------------------------------------------------


@pytest.mark.parametrize("name", NATIVE)
def test_hard_mode_equals_egj_on_the_paper_line(s6, name):
    """No inequality is active on s6: hard mode (exact-penalty slacks) is the exact EGJ at
    every one of 5001 steps, which also makes every backend agree with every other to 1e-8
    rad/s. ``kkt_shortcut: false``: the backend itself solves every step; with it (the
    default) the KKT shortcut takes the equality solution, which is the same."""
    _backend(name)
    tee = _tee_run(s6, "egj", {name: (name, {"torque_mode": "hard", "kkt_shortcut": False}),
                               "fast": (name, {"torque_mode": "hard"})})
    for k in (name, "fast"):
        assert all(s is StepStatus.OPTIMAL for s in tee.status[k])
        diff = np.max(np.abs(np.array(tee.dq[k]) - np.array(tee.lead_dq)))
        assert diff < 1e-8, f"{name} ({k}) differs from egj by {diff:.3e} rad/s"


@pytest.mark.parametrize("name", NATIVE)
def test_without_torque_row_qp_is_the_gj_pseudo_inverse(s6, name):
    """min 1/2 |dq|^2 s.t. J_G dq = r is the Moore-Penrose solution (Eq. 8 / Eq. 26)."""
    _backend(name)
    sc = _scenario(S6, half_duration_s=1.0)
    tee = _tee_run(sc, "gj", {name: (name, {"torque_mode": "off"})})
    diff = np.max(np.abs(np.array(tee.dq[name]) - np.array(tee.lead_dq)))
    assert diff < 1e-8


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
    assert np.max(tau[-1]) < 1e-3 * np.max(tau[0])
    np.testing.assert_allclose(tee.dq["w1e+08"], tee.lead_dq, atol=1e-4)


# -- limits in the workspace-aware scenarios --------------------------------------------------


def _plan(sc, name, options=None):
    uam, q0, traj, payload = prepare(sc)
    m = make_method(name, uam, sc.ik.dt_s, sc.exact_options(),
                    sc.method.options if options is None else options)
    plan = plan_open_loop(m, uam, traj, q0, options=sc.plan_options(), hover=sc.hover_params(),
                          payload=payload)
    links = uam.params.links
    qmin = np.array([lk.q_min_rad for lk in links])
    qmax = np.array([lk.q_max_rad for lk in links])
    dqmax = np.array([lk.dq_max_rad_s for lk in links])
    K = plan.steps_completed
    qa, dq = plan.q_arm[:K], plan.dq[:K]
    viol = max(0.0, float(np.max(qa - qmax)), float(np.max(qmin - qa)),
               float(np.max(np.abs(dq) - dqmax)))
    return plan, viol


WORKSPACE = sorted(p.name for p in QP_DIR.glob("*.yaml"))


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


def _state(n=3, links=None, options=None, backend="qp-daqp"):
    """A QP method and a (cfg, momentum, v, target) of the s6 start state, moving."""
    from uamqp.model.builder import build_uam_model
    from uamqp.model.configuration import UamConfiguration
    from uamqp.robot.table1 import UamParams

    params = UamParams(links=tuple(links or (LinkParams(),) * n))
    uam = build_uam_model(params)
    name = _backend(backend)
    m = make_method(name, uam, 1e-3, None, options or {})
    m.reset()
    q = uam.neutral(np.array([0.6, -1.7333, 1.0266]))
    cfg = UamConfiguration(uam).update(q)
    return m, cfg, np.zeros(3), np.array([0.02, 0.012]), cfg.arm_gravity_moment * 1e-3


def test_feasible_step_is_optimal_with_tight_residuals():
    m, cfg, h, v, target = _state()
    r = m.solve(cfg, h, v, target)
    assert r.status is StepStatus.OPTIMAL and r.info["qp_fallback"] == 0.0
    assert r.tracking_residual < 1e-12 and r.torque_residual < 1e-12


def test_infeasible_hard_step_relaxes_torque_then_tracking():
    """Statuses follow from the one QP's answer: a blocked joint 3 leaves no room for zero
    torque (torque_relaxed, tracking exact: w_track >> w_tau); all joints nearly blocked,
    the EE cannot follow (tracking_relaxed), the box still kept."""
    links = (LinkParams(), LinkParams(), LinkParams(q_min_rad=0.9266, q_max_rad=1.1266))
    m, cfg, h, v, target = _state(links=links, options={"position_margin_rad": 0.0999})
    r = m.solve(cfg, h, v, target)
    assert r.status is StepStatus.TORQUE_RELAXED
    assert r.tracking_residual < 1e-12 and r.torque_residual > 1e-9
    assert r.limit_violation == 0.0
    slow = (LinkParams(dq_max_rad_s=1e-3),) * 3
    m, cfg, h, v, target = _state(links=slow)
    r = m.solve(cfg, h, v, target)
    assert r.status is StepStatus.TRACKING_RELAXED
    assert r.tracking_residual > 1e-3 and np.max(np.abs(r.dq)) <= 1e-3 + 1e-12


def test_relaxed_answer_is_the_least_torque_under_exact_tracking():
    """On the torque-relaxed step the exact penalty gives the smallest |f dq - b| the box and
    the tracking rows allow: a brute-force scan of the tracking line inside the box finds
    nothing smaller."""
    links = (LinkParams(), LinkParams(), LinkParams(q_min_rad=0.9266, q_max_rad=1.1266))
    m, cfg, h, v, target = _state(links=links, options={"position_margin_rad": 0.0999})
    r = m.solve(cfg, h, v, target)
    A, rhs = m.A[:2], m.r[:2]
    f, b = m.A[2], m.r[2]
    z = np.linalg.svd(A)[2][-1]  # null space of the tracking rows (n = 3)
    p = np.linalg.lstsq(A, rhs, rcond=None)[0]
    best = np.inf
    for s in np.linspace(-50, 50, 200001):
        x = p + s * z
        if np.all(x >= m.lower - 1e-12) and np.all(x <= m.upper + 1e-12):
            best = min(best, abs(f @ x - b))
    assert r.torque_residual <= best + 1e-9


class _Garbage(QpBackend):
    """A backend that says 'solved' with a NaN answer."""

    name = "garbage"

    def solve(self):
        return np.full(self.problem.n, np.nan), "solved"


def test_garbage_answer_is_never_a_step():
    """An unchecked answer is never a step: with the fallback the exact dense backend
    answers (recorded), without it the step fails with the reason."""
    _backend("qp-daqp")
    m, cfg, h, v, target = _state()
    opts = QpOptions(kkt_shortcut=False)  # the backend answers every step
    ok = QpMethod(3, 1e-3, (LinkParams(),) * 3, opts, _Garbage, "qp-garbage")
    ok.reset()
    r = ok.solve(cfg, h, v, target)
    assert r.status is StepStatus.OPTIMAL and r.info["qp_fallback"] == 1.0
    assert "garbage: not finite" in ok.last_reasons[0]
    bad = QpMethod(3, 1e-3, (LinkParams(),) * 3, opts, _Garbage, "qp-garbage", fallback=False)
    bad.reset()
    r = bad.solve(cfg, h, v, target)
    assert r.status is StepStatus.FAILED and not r.status.usable
    assert "no backend gave a checked answer" in r.reason


def _flips(x: np.ndarray, threshold: float = 0.05) -> int:
    """Sign changes between values whose magnitude exceeds ``threshold``."""
    big = x[np.abs(x) > threshold]
    return int(np.count_nonzero(np.diff(np.sign(big)) != 0))


# torque-row sign flips above 0.05 N m allowed per scenario (in the IK's rows); the old
# ladder gave 28 on qp_egj_limits_3dof in the validation simulator
FLIPS = {"qp_3dof_same_task.yaml": 1, "qp_4dof_zero_torque.yaml": 0,
         "qp_egj_limits_3dof.yaml": 1, "qp_load_limits.yaml": 0}


@pytest.mark.parametrize("scenario", WORKSPACE)
def test_no_chatter_and_acceleration_within_its_limit(scenario):
    """Every commanded rate change stays within ddq_max dt (no bound dropped), and the
    reaction torque in the IK's rows moves continuously: sign flips above 0.05 N m held."""
    sc = load_scenario(QP_DIR / scenario, methods=known_method_names())
    uam, q0, traj, payload = prepare(sc)
    m = make_method(_backend(sc.method.name), uam, sc.ik.dt_s, sc.exact_options(),
                    sc.method.options)
    taus: list[float] = []
    solve = m.solve

    def record(*args):
        res = solve(*args)
        taus.append(res.info.get("torque_pitch", np.nan) / sc.ik.dt_s)  # N m
        return res

    m.solve = record
    plan = plan_open_loop(m, uam, traj, q0, options=sc.plan_options(), hover=sc.hover_params(),
                          payload=payload)
    assert plan.final_status == "completed"
    dq = plan.dq[:plan.steps_completed - 1]
    ddq = sc.method.options.get("ddq_max_rad_s2")
    if ddq is not None:
        rate_change = np.abs(np.diff(np.vstack([np.zeros(uam.n_joints), dq]), axis=0))
        assert np.max(rate_change) <= ddq * sc.ik.dt_s + 1e-9
    assert _flips(np.array(taus)) <= FLIPS[scenario]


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


def test_bad_joint_limits_are_rejected():
    with pytest.raises(ParameterError, match="q_min_rad"):
        PositionLimit(np.array([0.0, 1.0]), np.array([1.0, 0.5]), 0.0, 0.5)
    with pytest.raises(ParameterError, match="position_margin_rad"):
        PositionLimit(np.array([0.0]), np.array([0.1]), 0.05, 0.5)
    with pytest.raises(ParameterError):
        LinkParams(q_min_rad=1.0, q_max_rad=0.0)


def test_names_are_explicit_and_uninstalled_ones_give_a_hint():
    names = all_qp_method_names()
    assert "qp" not in names and set(NATIVE) <= set(names)
    assert set(NATIVE) & set(available_methods())
    missing = [n for n in names if n not in available_methods()]
    if missing:
        from uamqp.model.builder import build_uam_model
        from uamqp.robot.table1 import UamParams

        with pytest.raises(SolverNotFoundError, match="pip install"):
            make_method(missing[0], build_uam_model(UamParams()), 1e-3)
    with pytest.raises(SolverNotFoundError):
        make_method("qp", None, 1e-3)  # type: ignore[arg-type]


@pytest.mark.parametrize("ddq_max", [None, 20.0])
def test_planar_box_is_the_viability_box(ddq_max):
    """The planar QpMethod's box is uamqp.qp.viability's (one implementation) and equals the
    numpy reference of uamqp.qp.limits.combine_bounds on random states."""
    from uamqp.qp.limits import combine_bounds

    rng = np.random.default_rng(7)
    uam = build_uam_model_3()
    opts = {"torque_mode": "hard"} if ddq_max is None else {"ddq_max_rad_s2": ddq_max}
    m = make_method(_backend("qp-daqp"), uam, 1e-3, None, opts)
    m.reset()
    n = uam.n_joints
    checked = 0
    for _ in range(50):
        q = rng.uniform(-2.8, 2.8, n)
        dq_prev = rng.uniform(-0.5, 0.5, n)
        lo, hi = np.empty(n), np.empty(n)
        viable, _ = m.limits.box(q.tolist(), dq_prev.tolist(), lo, hi)
        ref_lo, ref_hi = np.empty(n), np.empty(n)
        ref_viable = combine_bounds(q, m.dt, m.limits, dq_prev, ref_lo, ref_hi)
        assert viable == ref_viable
        if viable:  # (a non-viable joint gets the per-step code's recovery box)
            checked += 1
            np.testing.assert_allclose(lo, ref_lo, rtol=0, atol=1e-12)
            np.testing.assert_allclose(hi, ref_hi, rtol=0, atol=1e-12)
    assert checked >= 25


def build_uam_model_3():
    from uamqp.model import UamParams, build_uam_model

    return build_uam_model(UamParams.table1(3))


# sign flips above 0.05 N m of the validation simulator's reaction torque (the old ladder:
# 28 on qp_egj_limits_3dof). The two left there are the braking transient at t = 1.61 s
# (joint 3's braking bound takes over: the commanded acceleration steps by up to 2 ddq_max,
# which this acceleration-level limit allows) and the return of the torque through zero
# at t = 2.7-3.7 s.
VALIDATED_FLIPS = {"qp_egj_limits_3dof.yaml": 2, "qp_4dof_zero_torque.yaml": 0}


@pytest.mark.parametrize("scenario", sorted(VALIDATED_FLIPS))
def test_validated_reaction_torque_does_not_chatter(scenario):
    from uamqp.runner import run_scenario

    sc = load_scenario(QP_DIR / scenario, methods=known_method_names())
    _backend(sc.method.name)
    run = run_scenario(sc)
    assert run.status == "completed"
    tau = run.sim.tau_reaction
    assert _flips(tau) <= VALIDATED_FLIPS[scenario]
    if scenario == "qp_egj_limits_3dof.yaml":  # total variation: 23 N m with the old ladder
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
    exact, cfg, h, v, target = _state(links=links, options={**options,
                                                            "kkt_shortcut": False})
    ref = exact.solve(cfg, h, v, target)
    m = QpMethod(3, 1e-3, links, opts, _Noisy, "qp-noisy")
    m.reset()
    r = m.solve(cfg, h, v, target)
    assert r.status is ref.status and r.info["qp_fallback"] == 0.0
    np.testing.assert_allclose(r.dq, ref.dq, rtol=0, atol=1e-12)


def test_planar_rows_equal_the_numpy_reference():
    """The rows QpMethod reads from the float path equal uamqp.qp.tasks' numpy form."""
    from uamqp.qp.tasks import reaction_torque_row, tracking_rows

    m, cfg, h, v, target = _state()
    m.solve(cfg, h, v, target)
    J, rhs = tracking_rows(m.gj, v)
    f, b = reaction_torque_row(cfg, m.gj, target)
    np.testing.assert_allclose(m.A, np.vstack([J, f]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.r, np.concatenate([rhs, [b]]), rtol=0, atol=1e-15)
