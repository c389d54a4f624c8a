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
from uamqp.ik.result import StepStatus
from uamqp.methods import available_methods, known_method_names, make_method
from uamqp.model.params import LinkParams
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
    """No inequality is active on s6: hard mode is the exact EGJ at every one of 5001 steps,
    which also makes every backend agree with every other to 1e-8 rad/s. The square fast
    path is off, so the backend itself solves every step; with it on (the default) the
    square system's solution is taken and is the same."""
    _backend(name)
    tee = _tee_run(s6, "egj", {name: (name, {"torque_mode": "hard", "square_fast_path": False}),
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
        tee = _tee_run(sc, "qp-daqp", {name: (name, opts)}, lead_options=opts)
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


# -- fallback ladder ---------------------------------------------------------------------------


def _state(n=3, links=None, options=None, backend="qp-daqp"):
    """A QP method and a (cfg, momentum, v, target) of the s6 start state, moving."""
    from uamqp.model.builder import build_uam_model
    from uamqp.model.configuration import UamConfiguration
    from uamqp.model.params import UamParams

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
    assert r.status is StepStatus.OPTIMAL and r.info["qp_level"] == 0
    assert r.tracking_residual < 1e-12 and r.torque_residual < 1e-12


def test_infeasible_hard_step_relaxes_torque_then_tracking():
    # joint 3 blocked (its range is all margin but 1 mrad) -> hard zero torque infeasible
    links = (LinkParams(), LinkParams(), LinkParams(q_min_rad=0.9266, q_max_rad=1.1266))
    m, cfg, h, v, target = _state(links=links, options={"position_margin_rad": 0.0999})
    r = m.solve(cfg, h, v, target)
    assert r.status is StepStatus.TORQUE_RELAXED and r.info["qp_level"] == 1
    assert r.tracking_residual < 1e-12 and r.torque_residual > 1e-9
    assert r.limit_violation == 0.0
    assert m.last_reasons and m.last_reasons[0].startswith("level 0")
    # every joint nearly blocked: the EE cannot follow -> tracking relaxed, limits kept
    slow = (LinkParams(dq_max_rad_s=1e-3),) * 3
    m, cfg, h, v, target = _state(links=slow)
    r = m.solve(cfg, h, v, target)
    assert r.status is StepStatus.TRACKING_RELAXED and r.info["qp_level"] == 2
    assert r.tracking_residual > 1e-3 and np.max(np.abs(r.dq)) <= 1e-3 + 1e-12


class _Counting(QpBackend):
    """Wraps the daqp backend and counts its calls."""

    calls = 0

    def __init__(self, problem, max_iter=200):
        super().__init__(problem, max_iter)
        from uamqp.qp.backends import DaqpBackend

        self.inner = DaqpBackend(problem, max_iter)

    def solve(self):
        type(self).calls += 1
        return self.inner.solve()


@pytest.mark.parametrize("fast", [True, False])
def test_infeasible_square_level_0_skips_the_solver(fast):
    """n = 3, hard mode: level 0's only feasible point is outside the box -> level 1 at once,
    without a level-0 solver call, with the reason recorded; a feasible square step is
    accepted without any solver call when square_fast_path is set."""
    _backend("qp-daqp")
    links = (LinkParams(), LinkParams(), LinkParams(q_min_rad=0.9266, q_max_rad=1.1266))
    opts = QpOptions(position_margin_rad=0.0999, square_fast_path=fast)
    m = QpMethod(3, 1e-3, links, opts, _Counting, "qp-counting")
    m.reset()
    _, cfg, h, v, target = _state()
    _Counting.calls = 0
    r = m.solve(cfg, h, v, target)
    assert r.status is StepStatus.TORQUE_RELAXED and r.info["qp_level"] == 1
    assert _Counting.calls == 1  # level 1 only
    assert r.info["qp_square_precheck"] == 1.0
    assert m.last_reasons[0].startswith("level 0: infeasible (square pre-check")
    ok = QpMethod(3, 1e-3, (LinkParams(),) * 3, QpOptions(square_fast_path=fast), _Counting,
                  "qp-counting")
    ok.reset()
    _Counting.calls = 0
    r = ok.solve(cfg, h, v, target)
    assert r.status is StepStatus.OPTIMAL and r.torque_residual < 1e-12
    assert _Counting.calls == (0 if fast else 1)
    assert r.info["qp_square_precheck"] == (2.0 if fast else 0.0)


def test_infeasible_level_1_line_skips_the_solver():
    """n = 3: level 1's feasible set is the line J_G dq = r; if it misses the box (every
    joint nearly blocked) level 2 follows at once, without a level-1 solver call, with the
    reason recorded; a level 1 whose line meets the box still calls the solver."""
    _backend("qp-daqp")
    slow = (LinkParams(dq_max_rad_s=1e-3),) * 3
    m = QpMethod(3, 1e-3, slow, QpOptions(), _Counting, "qp-counting")
    m.reset()
    _, cfg, h, v, target = _state()
    _Counting.calls = 0
    r = m.solve(cfg, h, v, target)
    assert r.status is StepStatus.TRACKING_RELAXED and r.info["qp_level"] == 2
    assert _Counting.calls == 1  # level 2 only
    assert r.info["qp_square_precheck"] == 1.0 and r.info["qp_line_precheck"] == 1.0
    assert m.last_reasons[1].startswith("level 1: infeasible (line pre-check")
    assert np.max(np.abs(r.dq)) <= 1e-3 + 1e-12
    links = (LinkParams(), LinkParams(), LinkParams(q_min_rad=0.9266, q_max_rad=1.1266))
    m = QpMethod(3, 1e-3, links, QpOptions(position_margin_rad=0.0999), _Counting,
                 "qp-counting")
    m.reset()
    _Counting.calls = 0
    r = m.solve(cfg, h, v, target)
    assert r.status is StepStatus.TORQUE_RELAXED and _Counting.calls == 1
    assert r.info["qp_line_precheck"] == 0.0


class _Garbage(QpBackend):
    """A backend that says 'solved' with a NaN answer."""

    def solve(self):
        return np.full(self.problem.n, np.nan), "solved"


def test_garbage_answer_is_never_a_step():
    m, cfg, h, v, target = _state()
    bad = QpMethod(3, 1e-3, (LinkParams(),) * 3, QpOptions(square_fast_path=False), _Garbage,
                   "qp-garbage")
    bad.reset()
    r = bad.solve(cfg, h, v, target)
    assert r.status is StepStatus.FAILED and not r.status.usable
    assert len(bad.last_reasons) == 3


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
    ({"square_fast_path": "yes"}, "square_fast_path"),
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
        from uamqp.model.params import UamParams

        with pytest.raises(SolverNotFoundError, match="pip install"):
            make_method(missing[0], build_uam_model(UamParams()), 1e-3)
    with pytest.raises(SolverNotFoundError):
        make_method("qp", None, 1e-3)  # type: ignore[arg-type]


@pytest.mark.parametrize("ddq_max", [None, 20.0])
def test_float_path_equals_the_numpy_reference(ddq_max, rng=None):
    """The per-step float code in QpMethod (box and objective) equals the readable numpy
    reference in uamqp.qp.limits / uamqp.qp.tasks on random states."""
    from uamqp.qp.limits import combine_bounds
    from uamqp.qp.tasks import add_least_squares

    rng = np.random.default_rng(7)
    uam = build_uam_model_3()
    opts = {"torque_mode": "hard", "square_fast_path": False}
    if ddq_max is not None:
        opts["ddq_max_rad_s2"] = ddq_max
    m = make_method("qp-daqp" if "qp-daqp" in available_methods() else "qp-quadprog",
                    uam, 1e-3, None, opts)
    m.reset()
    n = uam.n_joints
    for _ in range(50):
        q = rng.uniform(-2.8, 2.8, n)
        dq_prev = rng.uniform(-3.0, 3.0, n)
        m.commit(dq_prev)
        lo, hi, dropped = m._bounds(q.tolist())
        ref_lo, ref_hi = np.empty(n), np.empty(n)
        ref_dropped = combine_bounds(q, m.dt, m.position, m.velocity, m.acceleration,
                                     dq_prev, ref_lo, ref_hi)
        np.testing.assert_allclose(lo, ref_lo, rtol=0, atol=1e-12)
        np.testing.assert_allclose(hi, ref_hi, rtol=0, atol=1e-12)
        assert dropped == ref_dropped
        # level 2 objective: W + tracking slack + torque penalty
        J = rng.normal(size=(2, n))
        r = rng.normal(size=2)
        f = rng.normal(size=n)
        b = float(rng.normal())
        c0 = rng.normal(size=n)
        rows = {"J": [(J[0].tolist(), float(r[0])), (J[1].tolist(), float(r[1]))],
                "f": [(f.tolist(), b)]}
        m._objective(2, rows, c0.tolist())
        P, c = m.W.copy(), c0.copy()
        for key, w in m._terms[2]:
            A, rhs = (J, r) if key == "J" else (f, b)
            add_least_squares(P, c, A, rhs, w)
        scale = max(1.0, float(np.max(np.diag(P))))
        p = m.problems[2]
        np.testing.assert_allclose(p.P, P / scale, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(p.c, c / scale, rtol=1e-12, atol=1e-12)


def build_uam_model_3():
    from uamqp.model import UamParams, build_uam_model

    return build_uam_model(UamParams.table1(3))
