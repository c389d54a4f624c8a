"""DAQP 0.11.0 compiled into the kernel (``kernel.COMPILED.DaqpSolver``, src/kernel/daqp)
against the daqp wheel (``daqp.solve``, the numpy reference's backend): the same exit flag,
the same iteration count and the same answer and multipliers on every backend call of every
shipped QP scenario run with qp-daqp that calls DAQP (warm-started from the same
multipliers, a failed warm solve repeated cold, as DaqpBackend calls the wheel), and on
random problems that include infeasible ones; where DAQP fails, the same exit flag (the
iterations it took to detect a cycle are rounding's). The two are builds of the same C
sources by different compilers: their answers differ in rounding only."""

from __future__ import annotations

import os

import numpy as np
import pytest

from uamqp import kernel
from uamqp.qp.backends import DaqpBackend
from uamqp.qp.problem import QpProblem
from uamqp.robot.library import robots_available

daqp = pytest.importorskip("daqp")
pytestmark = pytest.mark.skipif(
    kernel.COMPILED is None or os.environ.get("UAMQP_KERNEL", "").strip().lower() == "numpy",
    reason="no compiled kernel (the wheel is the backend then)")
QP_SCENARIOS = ("qp/qp_3dof_same_task", "qp/qp_egj_limits_3dof",
                "qp/qp_load_limits", "spatial/arm7_qp_limits_circle",
                "spatial/arm7_qp_load_picking", "spatial/arm7_rotor_strike",
                "spatial/hextilt_qp_line", "spatial/qp_egj_limits_3dof_rate")


SOLVE = DaqpBackend.solve


def wheel_solve(p: QpProblem, lam: np.ndarray | None):
    """DaqpBackend's call of the wheel (``compiled=False``) from the multipliers ``lam``:
    (x, exitflag, iterations, multipliers)."""
    ref = DaqpBackend(p, compiled=False)
    ref._lam = lam
    x, why = SOLVE(ref)  # the class's own, also where a test has wrapped it
    return x, 1 if why == "solved" else int(why.split()[-1]), ref.iterations, ref.multipliers


def assert_same_call(p: QpProblem, lam_before, x, flag, iterations, lam_after, calls):
    """The compiled call's outcome equals the wheel's from the same warm start."""
    x0, flag0, it0, lam0 = wheel_solve(p, lam_before)
    assert flag == flag0, calls
    if flag0 != 1:  # where DAQP cycles (exit flag -2), when it notices is rounding's
        assert x is None and lam_after is None
        return
    assert iterations == it0, calls
    scale = 1.0 + np.abs(x0).max()
    np.testing.assert_allclose(x, x0, rtol=0, atol=1e-9 * scale, err_msg=str(calls))
    np.testing.assert_allclose(lam_after, lam0, rtol=0, atol=1e-9 * (1 + np.abs(lam0).max()))


@pytest.mark.parametrize("name", QP_SCENARIOS)
def test_every_daqp_call_of_a_shipped_scenario_equals_the_wheel(name, monkeypatch):
    from uamqp.core.planner import plan_open_loop
    from uamqp.methods import options_for
    from uamqp.runner import hover_for, make_method_for, prepare
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario

    if "hextilt" in name and not robots_available():
        pytest.skip("example-robot-data (the optional 'robots' extra) is not installed")
    base = load_scenario(resolve_scenario(name))
    calls = {"n": 0, "failed": 0}
    solve = DaqpBackend.solve

    def checked(self):
        assert self.compiled is not None
        lam = self.multipliers
        x, why = solve(self)
        calls["n"] += 1
        calls["failed"] += why != "solved"
        assert_same_call(self.problem, lam, x, 1 if why == "solved" else int(why.split()[-1]),
                         self.iterations, self.multipliers, calls)
        return x, why

    # the step-by-step route: every DAQP call goes through DaqpBackend.solve (the compiled
    # whole step calls the same solver from C++: tests/test_fast_path.py pins the routes)
    monkeypatch.setattr(DaqpBackend, "solve", checked)
    # where the shortcut and the warm set answer every step, DAQP on every step instead
    for extra in ({}, {"kkt_shortcut": False}):
        own = base.method.model_copy(update={
            "name": "qp-daqp", "options": {**options_for("qp-daqp", base.method.name,
                                                         base.method.options), **extra}})
        sc = base.model_copy(update={"method": own})
        robot, th0, trajectory, payload = prepare(sc)
        task = sc.task_spec()
        method = make_method_for(sc, "qp-daqp", robot, task)[0]
        plan = plan_open_loop(method, robot, trajectory, th0, task=task,
                              options=sc.plan_options(), hover=hover_for(sc, robot, th0),
                              payload=payload, fast_path=False)
        assert plan.steps_completed > 100
        if calls["n"]:
            break
    assert calls["n"] > 0, "DAQP was never called"


def _random_problem(rng, infeasible: bool) -> QpProblem:
    """The shape of the step QP: dq with weights ~1, slacks with 1e2-1e6 costs, equality
    rows, two-sided rows and a box; ``infeasible``: two equality rows that contradict."""
    n, me, mi = int(rng.integers(8, 30)), int(rng.integers(1, 5)), int(rng.integers(0, 5))
    p = QpProblem(n, me, mi)
    d = rng.uniform(0.5, 2.0, n)
    d[n // 2:] = rng.choice([1e2, 1e6], n - n // 2)
    p.set_objective(np.diag(d).ravel().tolist(),
                    (rng.normal(size=n) * rng.choice([0.0, 1.0, 1e4], n)).tolist())
    p.Ad[:] = rng.normal(size=(me + mi, n))
    p.upper[:] = rng.uniform(0.05, 1.0, n)
    p.lower[:] = -rng.uniform(0.05, 1.0, n)
    b = rng.normal(size=me)
    if infeasible and me >= 2:
        p.A[1] = p.A[0]
        b[1] = b[0] + 1.0
    p.b[:] = b
    p.bl[n:n + me] = b
    r = rng.normal(size=mi)
    p.u[:] = r + 0.1
    p.l[:] = r - 0.1
    return p


def test_random_problems_and_their_warm_starts_equal_the_wheel():
    """Feasible and infeasible problems, each solved cold, then warm from its own optimum,
    then warm after its data changed: the same flags, iterations, answers and multipliers;
    a failure drops the warm start, as DaqpBackend does."""
    rng = np.random.default_rng(11)
    flags = set()
    for trial in range(200):
        p = _random_problem(rng, infeasible=trial % 5 == 0)
        be = DaqpBackend(p)
        for change in range(3):
            lam = be.multipliers
            x, why = be.solve()
            flag = 1 if why == "solved" else int(why.split()[-1])
            flags.add(flag)
            assert_same_call(p, lam, x, flag, be.iterations, be.multipliers, (trial, change))
            if flag != 1:
                assert be.multipliers is None
            p.c[:] += 0.1 * rng.normal(size=p.n)
        be.reset()
        assert be.multipliers is None
    assert 1 in flags and len(flags) > 1, flags  # optima and failures both occurred


def test_the_solver_rejects_arrays_it_cannot_read():
    p = QpProblem(4, 1, 1)
    with pytest.raises(ValueError, match="P: expected shape"):
        kernel.COMPILED.DaqpSolver(5, 1, 1, p.P, p.c, p.Ad, p.bu, p.bl, 1e-10, -1)
    with pytest.raises(ValueError, match="not C-contiguous"):
        kernel.COMPILED.DaqpSolver(4, 1, 1, np.asfortranarray(p.P + 1.0), p.c, p.Ad, p.bu,
                                   p.bl, 1e-10, -1)
