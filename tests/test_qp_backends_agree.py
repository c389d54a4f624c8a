"""Every installed QP backend on every shipped QP scenario (planar and spatial): on the same
per-step inputs (one plan driven by DAQP, every backend called on each of its steps) no step
fails, the statuses are the same and the answers agree to 1e-6 rad/s; each step says who
answered it (``info["qp_source"]``, ``info["qp_iterations"]``); general inequality rows
G dq <= h passed to the step hold and, where they bind, relax tracking (docs/qp.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from test_qp import Tee

from uamqp.core.methods import IkMethod
from uamqp.core.planner import plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.errors import ParameterError
from uamqp.methods import available_methods, install_hint
from uamqp.qp.backends import NATIVE_BACKENDS
from uamqp.qp.formulation import QP_SOURCES, Row, StepQp, backend_chain
from uamqp.robot.library import robots_available
from uamqp.runner import hover_for, make_method_for, prepare
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir, shipped_qp_names

NATIVE = ["qp-daqp", "qp-quadprog", "qp-proxqp", "qp-osqp"]
SCENARIOS = shipped_qp_names()
AGREE_RAD_S = 1e-6
LIMIT_TOL = 1e-8  # rad, rad/s: the viable box is held to BOX_TOL (1e-9) rad/s


def _installed() -> list[str]:
    names = [n for n in NATIVE if n in available_methods()]
    if "qp-daqp" not in names:
        pytest.skip(f"qp-daqp not installed ({install_hint('qp-daqp')})")
    return names


class _Tee(Tee):
    """DAQP drives the plan; every backend solves each step on the very same inputs."""

    def __init__(self, lead: IkMethod, others: dict[str, IkMethod]) -> None:
        super().__init__(lead, others)
        self.source: dict[str, list[float]] = {k: [] for k in others}
        self.reason: dict[str, list[str]] = {k: [] for k in others}
        self.violation: dict[str, list[float]] = {k: [] for k in others}

    def solve(self, state, h, v_task, k_arm_target):
        res = self.lead.solve(state, h, v_task, k_arm_target)
        for k, m in self.others.items():
            r = m.solve(state, h, v_task, k_arm_target)
            self.dq[k].append(r.dq.copy())
            self.status[k].append(r.status)
            self.source[k].append(r.info["qp_source"])
            self.reason[k].append(r.reason)
            self.violation[k].append(r.limit_violation)
        return res


def _scenario(name: str, **trajectory):
    path = shipped_dir() / f"{name}.yaml"
    if not trajectory:
        return load_scenario(path)
    data = yaml.safe_load(path.read_text())
    data["trajectory"].update(trajectory)
    return load_scenario(yaml.safe_dump(data))


def _agreement(sc) -> _Tee:
    names = _installed()
    robot, th0, traj, payload = prepare(sc)
    task = sc.task_spec()
    tee = _Tee(make_method_for(sc, "qp-daqp", robot, task)[0],
               {n: make_method_for(sc, n, robot, task)[0] for n in names})
    plan = plan_open_loop(tee, robot, traj, th0, task=task, options=sc.plan_options(),
                          hover=hover_for(sc, robot, th0), payload=payload)
    assert plan.final_status == "completed", plan.reason
    ref = np.array(tee.dq["qp-daqp"])
    ref_status = tee.status["qp-daqp"]
    for name in names:
        failed = [i for i, s in enumerate(tee.status[name]) if not s.usable]
        assert not failed, f"{name}: step {failed[0]} failed: {tee.reason[name][failed[0]]}"
        mism = [i for i, (a, b) in enumerate(zip(tee.status[name], ref_status)) if a is not b]
        assert not mism, (f"{name}: {len(mism)} statuses differ from qp-daqp's, first at step "
                          f"{mism[0]} ({tee.status[name][mism[0]]} vs {ref_status[mism[0]]})")
        diff = float(np.max(np.abs(np.array(tee.dq[name]) - ref)))
        assert diff <= AGREE_RAD_S, f"{name} differs from qp-daqp by {diff:.3e} rad/s"
        assert all(math.isfinite(s) and 0 <= s < len(QP_SOURCES) for s in tee.source[name])
        # position, velocity and acceleration limits of the commanded rates, every step
        worst = max(tee.violation[name])
        assert worst <= LIMIT_TOL, f"{name}: a step exceeds a joint limit by {worst:.3e}"
    return tee


def test_backends_agree_on_a_short_relaxing_scenario():
    """qp_egj_limits_3dof cut to 1.2 s: the joint-3 limit makes the torque row give on
    part of it, so the backends are really called (not only the KKT shortcut)."""
    tee = _agreement(_scenario("qp/qp_egj_limits_3dof", half_duration_s=1.2))
    statuses = {s for s in tee.status["qp-daqp"]}
    assert StepStatus.TORQUE_RELAXED in statuses  # not vacuous: rows relax
    assert any(QP_SOURCES[int(s)] != "shortcut" for s in tee.source["qp-daqp"])


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_every_backend_agrees_on_every_qp_scenario(name):
    if name.startswith("spatial/hextilt") and not robots_available():
        pytest.skip('example-robot-data not installed: pip install "uamqp-ik[robots]"')
    _agreement(_scenario(name))


# -- general inequality rows G dq <= h (the hook for collision dampers, torque rows) ----------


def _step(backend: str, shortcut: bool, n: int = 4) -> StepQp:
    rows = [Row("track", "hard", 1e6)] * 2 + [Row("torque", "hard", 1e4)]
    return StepQp(n, rows, np.ones(n), backend_chain(NATIVE_BACKENDS[backend], fallback=False),
                  shortcut=shortcut)


@pytest.mark.parametrize("backend", sorted(NATIVE_BACKENDS))
@pytest.mark.parametrize("shortcut", [True, False])
def test_a_passed_inequality_holds_and_relaxes_tracking_where_it_binds(backend, shortcut):
    """A slack inequality changes nothing; one that cuts tracking row 0 (G = a_0, h = r_0 -
    0.05) holds, row 0 gives exactly what G takes (residual -0.05) and the status is
    tracking_relaxed; the rows go away again on the next step without G."""
    if f"qp-{backend}" not in available_methods():
        pytest.skip(f"qp-{backend} not installed")
    rng = np.random.default_rng(1)
    n = 4
    A, r = rng.normal(size=(3, n)), 0.1 * rng.normal(size=3)
    lo, hi = np.full(n, -10.0), np.full(n, 10.0)
    qp = _step(backend, shortcut)
    free = qp.solve(A, r, lo, hi)
    assert free.status is StepStatus.OPTIMAL
    loose = qp.solve(A, r, lo, hi, G=np.eye(n)[:1], h=np.array([5.0]))
    assert loose.status is StepStatus.OPTIMAL
    np.testing.assert_allclose(loose.dq, free.dq, atol=1e-12)
    G = np.vstack([A[0], np.eye(n)[0]])
    h = np.array([r[0] - 0.05, 5.0])
    cut = qp.solve(A, r, lo, hi, G=G, h=h)
    assert cut.status is StepStatus.TRACKING_RELAXED, cut.reason
    assert np.all(G @ cut.dq <= h + 1e-10)
    np.testing.assert_allclose(cut.residual, [-0.05, 0.0, 0.0], atol=1e-9)
    again = qp.solve(A, r, lo, hi)
    np.testing.assert_allclose(again.dq, free.dq, atol=1e-12)


def test_bad_inequality_rows_are_named():
    qp = _step("daqp", True)
    A, r, lo, hi = np.ones((3, 4)), np.zeros(3), -np.ones(4), np.ones(4)
    for G, h in ((np.ones((2, 3)), np.ones(2)), (np.ones((2, 4)), np.ones(3)),
                 (np.ones((1, 4)), None), (np.full((1, 4), np.nan), np.ones(1))):
        with pytest.raises(ParameterError) as e:
            qp.solve(A, r, lo, hi, G=G, h=h)
        assert e.value.field == "qp.G, qp.h"


@pytest.mark.parametrize("backend", ["proxqp", "osqp", "quadprog"])
def test_the_certified_answer_is_daqps_on_random_steps_with_every_kind_of_active_set(backend):
    """Random steps whose optimum has joints at both bounds, bounded rows at an edge and
    inside, relaxed and soft rows, and a binding G row: the backend's certified (polished /
    refined) answer equals DAQP's to 1e-9 rad/s with the same status and G dq <= h kept; most
    steps are answered by the named backend itself (not vacuous: the polish is exercised;
    OSQP's levels converge less often, the rest is the counted fallback)."""
    if f"qp-{backend}" not in available_methods():
        pytest.skip(f"qp-{backend} not installed")
    rng = np.random.default_rng(7)
    n = 5
    rows = ([Row("track", "hard", 1e6)] * 2 + [Row("torque", "bounded", 1e4, beta=0.02)]
            + [Row("torque", "hard", 1e4), Row("torque", "soft", 0.0, quad=3.0)])
    chain = backend_chain(NATIVE_BACKENDS[backend])
    qp = StepQp(n, rows, np.linspace(1.0, 2.0, n), chain, shortcut=False, max_ineq=1)
    ref = StepQp(n, rows, np.linspace(1.0, 2.0, n),
                 backend_chain(NATIVE_BACKENDS["daqp"], fallback=False), shortcut=False,
                 max_ineq=1)
    own, kinds = 0, set()
    for _ in range(40):
        A, r = rng.normal(size=(5, n)), rng.normal(size=5)
        lo, hi = -rng.uniform(0.05, 0.6, n), rng.uniform(0.05, 0.6, n)
        G, h = rng.normal(size=(1, n)), np.array([rng.uniform(-0.1, 0.2)])
        a, b = qp.solve(A, r, lo, hi, G=G, h=h), ref.solve(A, r, lo, hi, G=G, h=h)
        assert b.dq is not None and a.dq is not None, a.reason
        assert a.status is b.status, (a.reason, b.reason)
        np.testing.assert_allclose(a.dq, b.dq, atol=1e-9)
        assert float((G @ a.dq - h)[0]) <= 1e-9 and np.all(a.dq >= lo) and np.all(a.dq <= hi)
        own += QP_SOURCES[a.source] in ("backend", "polish")
        edge = abs(abs(a.residual[2]) - 0.02) < 1e-9
        kinds |= {("lo", bool(np.any(a.dq == lo))), ("hi", bool(np.any(a.dq == hi))),
                  ("G", abs(float((G @ a.dq - h)[0])) < 1e-9), ("edge", edge),
                  ("status", a.status)}
    least = {"proxqp": 30, "osqp": 15, "quadprog": 40}[backend]  # OSQP: often the fallback
    assert own >= least, f"{backend} answered only {own} of 40 itself"
    assert {("lo", True), ("hi", True), ("G", True), ("edge", True)} <= kinds
    assert {("status", StepStatus.TRACKING_RELAXED), ("status", StepStatus.TORQUE_RELAXED)
            } & kinds
