"""The compiled polish (uamqp.step_kernel StepQpKernel.polish_x / polish_dq) against the numpy
reference of uamqp/qp/formulation.py (StepQp._polish, _polish_dq, _active_set, _cost_terms,
_kkt_solve, _multipliers_ok, _is_kkt): the same accept/reject decision on every call, the
same ``tried`` semantics (an active set is not solved twice), the polished dq to 1e-12
relative (+ eps times the KKT matrix's condition number: both LUs are backward stable, their
rounding differs), on random steps whose approximate answers read right, wrong and
ill-conditioned (dependent held rows, a vanishing G row) active sets. The reference objects
are built with ``uamqp.kernel.COMPILED`` set to None, as in tests/test_kernel_qp.py; a
missing build fails there, unless ``UAMQP_KERNEL=numpy`` is set."""

from __future__ import annotations

import os
from collections import Counter

import numpy as np
import pytest
import yaml

from uamqp import kernel
from uamqp.methods import available_methods
from uamqp.qp import formulation
from uamqp.qp.backends import NATIVE_BACKENDS
from uamqp.qp.formulation import LEVEL_POLISH_TOLS, POLISH_TOLS, Row, StepQp, backend_chain

FORCED_NUMPY = os.environ.get("UAMQP_KERNEL", "").strip().lower() == "numpy"
pytestmark = pytest.mark.skipif(FORCED_NUMPY, reason="UAMQP_KERNEL=numpy forces the reference")

ROW_SETS = {
    "track+hard": [Row("track", "hard", 1e6)] * 3 + [Row("torque", "hard", 1e4)] * 2,
    "bounded": ([Row("track", "hard", 1e6)] * 2 + [Row("torque", "bounded", 1e4, beta=0.05)]
                + [Row("torque", "hard", 1e4)] + [Row("torque", "bounded", 1e4, beta=0.0)]),
    "mixed": ([Row("torque", "soft", 0.0, quad=3.0), Row("track", "hard", 1e6),
               Row("torque", "bounded", 1e4, beta=0.03), Row("track", "hard", 1e6),
               Row("actuator", "bounded", 1e8, beta=0.05), Row("torque", "hard", 1e4)]),
    "soft": [Row("torque", "soft", 0.0, quad=2.0)] * 2 + [Row("track", "hard", 1e6)],
}


def _qp(rows, n, w, max_ineq=2):
    return StepQp(n, rows, w, backend_chain(NATIVE_BACKENDS["daqp"], fallback=False),
                  shortcut=False, max_ineq=max_ineq)


def _step(rng, n, m, kind):
    """A step with bounds active (narrow box), rows that cannot all hold (large r), nearly
    dependent rows (ill-conditioned KKT systems), G rows binding or of vanishing norm."""
    A, r = rng.normal(size=(m, n)), 0.3 * rng.normal(size=m)
    lo, hi = -rng.uniform(0.05, 0.6, n), rng.uniform(0.05, 0.6, n)
    c = 0.01 * rng.normal(size=n) if rng.random() < 0.5 else np.zeros(n)
    G = h = None
    if kind == "dependent":
        A[1] = A[0] + 10.0 ** rng.uniform(-14, -6) * rng.normal(size=n)
    elif kind == "G":
        G, h = rng.normal(size=(2, n)), np.array([rng.uniform(-0.1, 0.1), np.inf])
    elif kind == "G tiny":
        tiny = np.zeros(n)
        tiny[rng.integers(n)] = 1e-14 * rng.normal()
        G, h = np.vstack([rng.normal(size=n), tiny]), np.array([0.05, 1e-17])
    return A, r, lo, hi, c, G, h


def _x_of(q, dq, A, r):
    """[dq; s+; s-] (solver order) of dq with the rows' slacks sign(e) max(|e| - beta, 0)."""
    e = A @ dq - r
    beta = np.asarray(q._beta_c)
    s = np.sign(e) * np.maximum(np.abs(e) - beta, 0.0)
    s = s[q.order]
    return np.concatenate([dq, np.maximum(s, 0.0), np.maximum(-s, 0.0)])


class _Cond:
    """Records, per reference KKT solve K [x; lambda] = [-g; t], its condition number and
    the forward-error bound of a backward-stable solve with every entry of K and of the
    right-hand side rounded (eps |K^-1| (|K| |sol| + |rhs|), 1-norms): the relaxed rows'
    l1 = 1e6 terms in g cancel to a dq of 0.1, so the rhs's rounding dominates."""

    def __init__(self, monkeypatch):
        self.last, self.bound = 1.0, 0.0
        solve = StepQp._kkt_solve

        def spy(qp, H, g, M, t):
            K = np.block([[H, -M.T], [M, np.zeros((M.shape[0],) * 2)]])
            rhs = np.concatenate([-g, t])
            self.last = float(np.linalg.cond(K, 1))
            x, lam = solve(qp, H, g, M, t)
            if x is not None:
                n1 = np.linalg.norm
                sol = np.concatenate([x, lam])
                self.bound = 1e-16 * n1(np.linalg.inv(K), 1) * (
                    n1(K, 1) * n1(sol, 1) + n1(rhs, 1))
            return x, lam
        monkeypatch.setattr(StepQp, "_kkt_solve", spy)


def _compare(fast, ref, cond, args, stats):
    """One polish call on both, with fresh and shared ``tried`` sets: the same decision, dq
    to 1e-12 (1 + |dq|) + eps cond(K), and a second call on the same set declined by both."""
    x, A, r, lo, hi, tol, how = args
    cond.last, cond.bound = 1.0, 0.0
    if how == "x":
        t0, t1 = set(), set()
        p0 = ref._polish(x, A, r, lo, hi, tol, t0)
        p1 = fast._polish(x, A, r, lo, hi, tol, t1)
        again = (ref._polish(x, A, r, lo, hi, tol, t0), fast._polish(x, A, r, lo, hi, tol, t1))
        assert again == (None, None) and len(t0) == len(t1) == 1
    else:  # _certify's form: sl a list or an array, e given
        dq = x[:fast.n].copy()
        e = A @ dq - r
        sl = np.sign(e) * np.maximum(np.abs(e) - np.asarray(fast._beta_c), 0.0)
        sl = sl.tolist() if how == "list" else sl
        p0 = ref._polish_dq(dq, sl, e, A, r, lo, hi, tol, None)
        p1 = fast._polish_dq(dq, sl, e, A, r, lo, hi, tol, None)
    stats[p0 is not None] += 1
    assert (p1 is None) == (p0 is None), (how, tol, cond.last)
    if p0 is not None:
        atol = 1e-12 * (1.0 + np.abs(p0).max()) + cond.bound
        np.testing.assert_allclose(p1, p0, rtol=0, atol=atol)


@pytest.mark.parametrize("rows", ROW_SETS)
def test_the_compiled_polish_decides_as_the_reference(rows, monkeypatch):
    """Per row set, 240 random steps (narrow boxes, rows that cannot all hold, nearly
    dependent rows, binding and vanishing G rows; unit and non-unit W, c_dq): DAQP's exact
    answer read at every tolerance of the polish (accepted), the same answer perturbed by
    1e-8 .. 1e-2 (wrong active sets: rejected, or accepted when the set is still right), as
    x (``_polish``) and as dq with the slacks as a list or an array (``_certify``'s call),
    and the whole ``_certify`` (every level tolerance, one tried set): the compiled polish
    takes the reference's decision on every call, with dq to 1e-12 (+ the rounding bound of
    :class:`_Cond`). Both decisions occur often."""
    if "qp-daqp" not in available_methods():
        pytest.skip("daqp is not installed")
    cond = _Cond(monkeypatch)
    rng = np.random.default_rng(len(rows) + 17)
    spec = ROW_SETS[rows]
    m = len(spec)
    stats = Counter()
    for trial in range(12):
        n = int(rng.integers(max(m, 3), m + 4))
        w = np.ones(n) if trial % 2 else rng.uniform(0.5, 2.0, n)
        with monkeypatch.context() as mp:
            mp.setattr(kernel, "COMPILED", None)
            ref = _qp(spec, n, w)
        fast = _qp(spec, n, w)
        assert ref._k is None and fast._k is not None
        for _ in range(20):
            kind = rng.choice(["plain", "dependent", "G", "G tiny"])
            A, r, lo, hi, c, G, h = _step(rng, n, m, kind)
            ans = ref.solve(A, r, lo, hi, c, G, h)
            fast.solve(A, r, lo, hi, c, G, h)  # the same step's c_dq, G, h in both
            if ans.dq is None:
                continue
            x = _x_of(ref, ans.dq, A, r)
            for noise in (0.0, 1e-8, 1e-5, 1e-2):
                y = x + noise * rng.normal(size=x.size)
                y[n:] = np.maximum(y[n:], 0.0)
                for tol in sorted(set(POLISH_TOLS + LEVEL_POLISH_TOLS)):
                    how = ("x", "list", "array")[int(rng.integers(3))]
                    _compare(fast, ref, cond, (y, A, r, lo, hi, tol, how), stats)
                dq = np.clip(y[:n], lo, hi)  # _certify: every level tolerance, tried sets
                cond.bound = 0.0  # the last KKT solve is the accepted one's
                c0, c1 = ref._certify(dq, A, r, lo, hi), fast._certify(dq, A, r, lo, hi)
                assert (c1 is None) == (c0 is None)
                stats["certified"] += c0 is not None
                if c0 is not None:
                    atol = 1e-12 * (1.0 + np.abs(c0).max()) + cond.bound
                    np.testing.assert_allclose(c1, c0, rtol=0, atol=atol)
    assert stats[True] >= 200 and stats[False] >= 200 and stats["certified"] >= 100, stats


def test_the_compiled_polish_rejects_what_lapack_finds_singular(monkeypatch):
    """KKT systems of reciprocal condition from 1e-17 to 1e-9 around KKT_RCOND_MIN = 1e-13
    (two held rows a hair from dependent, 200 steps): the compiled test (Eigen's LU and its
    Hager-Higham 1-norm estimate) accepts and rejects as LAPACK's dgetrf/dgecon do, and
    rcond itself is rejected on both sides of the threshold."""
    if "qp-daqp" not in available_methods():
        pytest.skip("daqp is not installed")
    rng = np.random.default_rng(23)
    spec = [Row("track", "hard", 1e6)] * 2 + [Row("torque", "hard", 1e4)]
    n = 5
    with monkeypatch.context() as mp:
        mp.setattr(kernel, "COMPILED", None)
        ref = _qp(spec, n, np.ones(n))
    fast = _qp(spec, n, np.ones(n))
    seen = Counter()
    rconds = []
    solve = StepQp._kkt_solve

    def spy(qp, H, g, M, t):
        K = np.block([[H, -M.T], [M, np.zeros((M.shape[0],) * 2)]])
        rconds.append(1.0 / np.linalg.cond(K, 1))
        return solve(qp, H, g, M, t)
    monkeypatch.setattr(StepQp, "_kkt_solve", spy)
    for _ in range(200):
        A, r = rng.normal(size=(3, n)), 0.01 * rng.normal(size=3)
        A[1] = A[0] + 10.0 ** rng.uniform(-9, -3) * rng.normal(size=n)
        r[1] = r[0] + 1e-12 * rng.normal()
        lo, hi = np.full(n, -1.0), np.full(n, 1.0)
        x = np.zeros(n + 6)  # every row read as held, no bound active
        x[:n] = np.linalg.lstsq(A, r, rcond=None)[0]
        for qp in (ref, fast):
            qp._G = qp._h = None
            qp._c_dq[:] = 0.0
        p0 = ref._polish(x, A, r, lo, hi, 1e-7, None)
        p1 = fast._polish(x, A, r, lo, hi, 1e-7, None)
        assert (p1 is None) == (p0 is None), rconds[-1]
        seen[(p0 is not None, rconds[-1] > formulation.KKT_RCOND_MIN)] += 1
        seen["within a decade of the threshold"] += abs(np.log10(rconds[-1]) + 13.0) < 1.0
    assert seen[(False, False)] >= 20 and seen[(True, True)] >= 20, seen
    assert seen["within a decade of the threshold"] >= 20, seen


def test_non_finite_inputs_go_to_the_reference_with_tried_untouched():
    """A NaN in the answer or the rows: the kernel declines (None) and adds nothing to
    ``tried``; the reference then decides (here: not a KKT point)."""
    spec = ROW_SETS["mixed"]
    n, m = 7, len(spec)
    if "qp-daqp" not in available_methods():
        pytest.skip("daqp is not installed")
    fast = _qp(spec, n, np.ones(n))
    rng = np.random.default_rng(2)
    A, r = rng.normal(size=(m, n)), rng.normal(size=m)
    lo, hi = np.full(n, -1.0), np.full(n, 1.0)
    x = np.zeros(n + 2 * m)
    x[1] = np.nan
    tried: set = set()
    args = (A, r, lo, hi, fast._c_dq, 1e-7, tried, None, None)
    assert fast._k.polish_x(x, *args) is None and not tried
    r_nan = r.copy()
    r_nan[0] = np.nan
    assert fast._k.polish_x(np.zeros(n + 2 * m), A, r_nan, *args[2:]) is None and not tried
    assert fast._polish(x, A, r, lo, hi, 1e-7, tried) is None


@pytest.mark.parametrize("method", ["qp-quadprog",
                                    pytest.param("qp-proxqp", marks=pytest.mark.slow)])
def test_every_polish_call_of_a_whole_plan_decides_as_the_reference(method, monkeypatch):
    """On a whole plan (``spatial/arm7_qp_limits_circle``: limits active, tracking relaxed on
    some steps), each call of ``_polish`` (quadprog's refinement) and ``_certify`` (the
    iterative backends' certificate) is made by the kernel and by the reference on the same
    inputs: the same decision on every call, dq to 1e-10 relative (7e-12 observed, where a
    relaxed row's 1e6 weight cancels in g; docs/compiled-step.md)."""
    from uamqp.core.planner import plan_open_loop
    from uamqp.runner import hover_for, make_method_for, prepare
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario

    if method not in available_methods():
        pytest.skip(f"{method} is not installed")
    seen = Counter()

    def both(orig):
        def f(qp, *a):
            k, qp._k = qp._k, None
            ref = orig(qp, *a)
            qp._k = k
            got = orig(qp, *a)
            assert (got is None) == (ref is None)
            if ref is not None:
                np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10 * (1 + np.abs(ref).max()))
            seen[ref is not None] += 1
            return got
        return f
    monkeypatch.setattr(StepQp, "_certify", both(StepQp._certify))
    monkeypatch.setattr(StepQp, "_polish", both(StepQp._polish))
    # the shortcut and the warm set off: every step calls the backend (with them, 37 do)
    raw = yaml.safe_load(resolve_scenario("spatial/arm7_qp_limits_circle").read_text())
    raw["method"].setdefault("options", {})["kkt_shortcut"] = False
    sc = load_scenario(yaml.safe_dump(raw))
    robot, th0, trajectory, payload = prepare(sc)
    task = sc.task_spec()
    qp_method = make_method_for(sc, method, robot, task)[0]
    plan_open_loop(qp_method, robot, trajectory, th0, task=task, options=sc.plan_options(),
                   hover=hover_for(sc, robot, th0), payload=payload)
    assert seen[True] >= 1000, seen
