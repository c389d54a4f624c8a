"""The compiled QP-step glue (uamqp.step_kernel: Viability, StepQpKernel) against the numpy
reference of uamqp/qp/viability.py and uamqp/qp/formulation.py: the viable box and the
step's limit violation (bit for bit), the KKT shortcut's accept/reject decision (the same on
every step; x and the residual to 1e-12), the check of a backend's answer and the status.
The reference objects are built with ``uamqp.kernel.COMPILED`` set to None (what
``UAMQP_KERNEL=numpy`` does at import). As in tests/test_kernel.py, a missing build FAILS
(tests/test_kernel.py's first test), unless ``UAMQP_KERNEL=numpy`` is set."""

from __future__ import annotations

import math
import os
from collections import Counter

import numpy as np
import pytest

from uamqp.core.result import StepStatus
from uamqp.methods import available_methods
from uamqp.qp.backends import NATIVE_BACKENDS
from uamqp.qp.formulation import Row, StepQp, backend_chain
from uamqp.qp.viability import ViabilityBounds

FORCED_NUMPY = os.environ.get("UAMQP_KERNEL", "").strip().lower() == "numpy"
pytestmark = pytest.mark.skipif(FORCED_NUMPY, reason="UAMQP_KERNEL=numpy forces the reference")


def _bounds(rng, n):
    q_min = rng.uniform(-2.0, -0.2, n)
    q_max = rng.uniform(0.2, 2.0, n)
    if rng.random() < 0.3:
        q_min[0], q_max[0] = -math.inf, math.inf  # a continuous joint
    dq_max = rng.uniform(0.5, 4.0, n)
    ddq = None if rng.random() < 0.3 else float(rng.uniform(2.0, 50.0))
    return dict(q_min=q_min, q_max=q_max, dq_max=dq_max, dt=float(rng.choice([1e-3, 1e-2])),
                margin=float(rng.choice([0.0, 0.01])), gain=float(rng.uniform(0.1, 1.0)),
                ddq_max=ddq)


def test_the_viable_box_and_violation_equal_the_reference_bit_for_bit(reference):
    """2000 random states of random limit sets (near a bound, at it, outside, too fast to
    stop, collapsed boxes): the same viable flag, reason and box (==), and the same step
    violation; list and array inputs alike."""
    rng = np.random.default_rng(5)
    seen = Counter()
    for trial in range(200):
        n = int(rng.integers(1, 8))
        kw = _bounds(rng, n)
        args = (kw.pop("q_min"), kw.pop("q_max"), kw.pop("dq_max"), kw.pop("dt"))
        ref, fast = reference(ViabilityBounds, *args, **kw), ViabilityBounds(*args, **kw)
        assert ref._k is None and fast._k is not None
        lo_f, hi_f = np.asarray(ref.lo), np.asarray(ref.hi)
        for _ in range(10):
            span = np.where(np.isfinite(hi_f - lo_f), hi_f - lo_f, 4.0)
            base = np.where(np.isfinite(lo_f), lo_f, -2.0)
            kind = rng.integers(4)
            if kind == 0:  # inside
                q = base + span * rng.uniform(0, 1, n)
            elif kind == 1:  # within a braking distance of a bound
                q = np.where(rng.random(n) < 0.5, base + 1e-4 * rng.random(n),
                             base + span - 1e-4 * rng.random(n))
            elif kind == 2:  # exactly at a bound, or a hair outside
                q = np.where(rng.random(n) < 0.5, base, base + span)
                q = q + rng.choice([0.0, 1e-13, -1e-13, 1e-3], n)
            else:  # outside
                q = base + span * rng.uniform(-0.2, 1.2, n)
            prev = ref.dq_max * rng.uniform(-1.1, 1.1, n)
            for q_in, p_in in ((q.tolist(), prev.tolist()), (q, prev)):
                l0, u0, l1, u1 = (np.full(n, np.nan) for _ in range(4))
                v0, why0 = ref.box(q_in, p_in, l0, u0)
                v1, why1 = fast.box(q_in, p_in, l1, u1)
                assert (v1, why1) == (v0, why0)
                np.testing.assert_array_equal(l1, l0)
                np.testing.assert_array_equal(u1, u0)
            seen[v0] += 1
            dq = np.clip(prev + rng.normal(size=n) * 0.5, l0 - 0.01, u0 + 0.01)
            assert (fast.step_violation(q.tolist(), dq.tolist(), prev.tolist())
                    == ref.step_violation(q.tolist(), dq.tolist(), prev.tolist()))
            if trial % 4 == 0:
                assert fast.is_viable(q.tolist(), prev.tolist()) == v0
    assert seen[True] > 300 and seen[False] > 300, seen


def test_the_compiled_box_rejects_wrong_arrays_by_name():
    """The kernel reads arrays through numpy's C struct: a wrong length, dtype, byte order
    or a read-only output is a ValueError naming the argument, never a silent misread."""
    fast = ViabilityBounds([-1.0, -1.0], [1.0, 1.0], [1.0, 1.0], 1e-3)
    lo, hi = np.zeros(2), np.zeros(2)
    with pytest.raises(ValueError, match="q: expected 2"):
        fast.box([0.0], [0.0, 0.0], lo, hi)
    with pytest.raises(ValueError, match="lower: dtype must be float64"):
        fast.box([0.0, 0.0], [0.0, 0.0], np.zeros(2, int), hi)
    with pytest.raises(ValueError, match="upper: dtype must be float64"):
        fast.box([0.0, 0.0], [0.0, 0.0], lo, np.zeros(2, ">f8"))
    ro = np.zeros(2)
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="upper: the array is not writeable"):
        fast.box([0.0, 0.0], [0.0, 0.0], lo, ro)
    with pytest.raises(ValueError, match="lower: expected shape"):
        fast.box([0.0, 0.0], [0.0, 0.0], np.zeros(3), hi)


ROW_SETS = {
    "track": [Row("track", "hard", 1e6)] * 3,
    "track+hard": [Row("track", "hard", 1e6)] * 3 + [Row("torque", "hard", 1e4)] * 2,
    "track+soft": [Row("track", "hard", 1e6)] * 3 + [Row("torque", "soft", 0.0, quad=5.0)] * 2,
    "bounded": ([Row("track", "hard", 1e6)] * 2 + [Row("torque", "bounded", 1e4, beta=0.3)]
                + [Row("torque", "hard", 1e4)] + [Row("torque", "bounded", 1e4, beta=0.0)]),
    "mixed": ([Row("torque", "soft", 0.0, quad=3.0), Row("track", "hard", 1e6),
               Row("torque", "bounded", 1e4, beta=0.3), Row("track", "hard", 1e6),
               Row("actuator", "bounded", 1e8, beta=0.5), Row("torque", "hard", 1e4)]),
    "soft only": [Row("torque", "soft", 0.0, quad=2.0)] * 2,
}


def _case(rng, n, m, kind):
    """A step whose shortcut is meant to be accepted (``wide``) or rejected by the box, the
    multipliers (rows that cannot all hold), the bounded rows or a G row."""
    A = rng.normal(size=(m, n))
    r = 0.02 * rng.normal(size=m)
    lo, hi = np.full(n, -2.0), np.full(n, 2.0)
    c = rng.normal(size=n) * 0.01 if rng.random() < 0.5 else np.zeros(n)
    G = h = None
    if kind == "box":
        j = int(rng.integers(n))
        lo[j], hi[j] = 0.0, 1e-6
        r = r * 50.0
    elif kind == "lambda":  # nearly dependent rows asked to disagree: huge multipliers
        if m >= 2:
            A[1] = A[0] + 1e-7 * rng.normal(size=n)
            r[1] = r[0] + 0.5
    elif kind == "bounded":
        r = r * 200.0
    elif kind == "G":
        G = rng.normal(size=(2, n))
        h = np.array([-0.05, np.inf])
    elif kind == "G inactive":
        G = rng.normal(size=(3, n))
        h = np.array([10.0, 10.0, np.inf])
    return A, r, lo, hi, c, G, h


def _qp(rows, n, w, backend="daqp", shortcut=True, max_ineq=0):
    return StepQp(n, rows, w, backend_chain(NATIVE_BACKENDS[backend], fallback=False),
                  shortcut=shortcut, max_ineq=max_ineq)


def _same_answer(a1, a0, A):
    """The same decision, status and reason; dq and the residual to 1e-12 + eps kappa(A)
    for a backend's answer (DAQP 0.11.0 compiled into the kernel against the daqp wheel's
    build of the same sources: their rounding differs, 2.5e-10 at kappa 5e7) or, for the
    shortcut's Cholesky of the normal matrix A_e W^-1 A_e^T, to 1e-12 + eps kappa(A)^2 (both
    implementations are backward stable; their rounding differs by the squared condition
    number)."""
    tol = 1e-12 + 1e-16 * np.linalg.cond(A) ** (2 if a0.shortcut else 1)
    assert (a1.shortcut, a1.status, a1.reason, a1.backend, a1.source) == (
        a0.shortcut, a0.status, a0.reason, a0.backend, a0.source)
    if a0.dq is None:
        assert a1.dq is None
        return
    np.testing.assert_allclose(a1.dq, a0.dq, rtol=0, atol=tol * (1 + np.abs(a0.dq).max()))
    np.testing.assert_allclose(a1.residual, a0.residual, rtol=0,  # NaN where r is NaN
                               atol=tol * (1 + np.nanmax(np.abs(a0.residual))))


@pytest.mark.parametrize("rows", ROW_SETS)
def test_the_shortcut_check_and_status_equal_the_reference(rows, reference):
    """Random steps per row set (unit and non-unit W, c_dq, G rows active and inactive, the
    box active, rows that cannot all hold): the KKT shortcut takes the same decision on every
    step, with dq and the residual to 1e-12; where it declines, the same problem arrays are
    written for DAQP (set_step, G rows of 2, 3 and no rows in turn), whose answer passes the
    same check with the same dq and gets the same status and reason. Both decisions and a
    relaxed status occur."""
    if "qp-daqp" not in available_methods():
        pytest.skip("daqp is not installed")
    rng = np.random.default_rng(len(rows))
    spec = ROW_SETS[rows]
    m = len(spec)
    seen, statuses = Counter(), Counter()
    for trial in range(12):
        n = int(rng.integers(max(m, 3), m + 5))
        w = np.ones(n) if trial % 2 else rng.uniform(0.5, 2.0, n)
        ref, fast = reference(_qp, spec, n, w), _qp(spec, n, w)
        assert ref._k is None and fast._k is not None
        for _ in range(25):
            kind = rng.choice(["wide", "box", "lambda", "bounded", "G", "G inactive"])
            A, r, lo, hi, c, G, h = _case(rng, n, m, kind)
            a0 = ref.solve(A, r, lo, hi, c, G, h)
            a1 = fast.solve(A, r, lo, hi, c, G, h)
            _same_answer(a1, a0, A)
            for a in ("Ad_flat", "bu", "bl", "c", "P_flat"):  # set_step: the same numbers
                np.testing.assert_array_equal(getattr(fast.problem, a), getattr(ref.problem, a))
            seen[a0.shortcut] += 1
            statuses[a0.status] += 1
    assert seen[True] >= 20 and seen[False] >= 20, seen
    if rows != "soft only":
        assert statuses[StepStatus.OPTIMAL] and (
            statuses[StepStatus.TRACKING_RELAXED] + statuses[StepStatus.TORQUE_RELAXED]), statuses


def test_a_non_c_contiguous_step_and_non_finite_input_equal_the_reference(reference):
    """A (m, n) given as a transposed view and r with NaN: the same answers (NaN rows: the
    compiled shortcut hands the step to the reference)."""
    if "qp-daqp" not in available_methods():
        pytest.skip("daqp is not installed")
    rng = np.random.default_rng(9)
    spec = ROW_SETS["mixed"]
    n = 8
    ref, fast = reference(_qp, spec, n, np.ones(n)), _qp(spec, n, np.ones(n))
    for k in range(20):
        A, r, lo, hi, c, G, h = _case(rng, n, len(spec), "wide" if k % 2 else "box")
        A = np.asfortranarray(A)
        if k == 7:
            r[2] = np.nan
        _same_answer(fast.solve(A, r, lo, hi, c, G, h), ref.solve(A, r, lo, hi, c, G, h), A)


def _set(x, i, v):
    y = x.copy()
    y[i] = v
    return y


def test_the_compiled_check_declines_what_the_reference_declines(reference):
    """Answers off the box, with rows not as claimed, non-finite or of the wrong size: the
    compiled check accepts none and the reference words the same reason; a clean answer
    and one a hair outside the box (projected) are accepted with the same dq."""
    rng = np.random.default_rng(4)
    spec = ROW_SETS["mixed"]
    m, n = len(spec), 8
    ref, fast = reference(_qp, spec, n, np.ones(n)), _qp(spec, n, np.ones(n))
    A, r = rng.normal(size=(m, n)), 0.01 * rng.normal(size=m)
    lo, hi = np.full(n, -1.0), np.full(n, 1.0)
    dq = rng.uniform(-0.5, 0.5, n)
    dq[0] = 1.0 + 5e-10  # outside by less than BOX_TOL: projected
    e = A @ np.clip(dq, lo, hi) - r
    s = np.zeros(m)  # solver order: s = s+ - s-; the bounded rows' slack is their excess
    beta = np.array([row.beta for row in spec])
    sl_c = np.where(beta > 0, np.sign(e) * np.maximum(np.abs(e) - beta, 0.0), e)
    s[:] = sl_c[fast.order]
    x = np.concatenate([dq, np.maximum(s, 0.0), np.maximum(-s, 0.0)])
    for qp in (ref, fast):
        qp._G = qp._h = None
    good0, good1 = ref._check(x, A, r, lo, hi), fast._check(x, A, r, lo, hi)
    assert not isinstance(good0, str)
    for a, b in zip(good1, good0):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
    assert good1[0][0] == 1.0
    bad = [_set(x, 1, 2.0),  # outside the box
           _set(x, n + 1, x[n + 1] + 1e-3),  # a row not as claimed
           _set(_set(x, n, -x[n + m] - 1e-3), n + m, -x[n] - 1e-3),  # s+, s- < 0, s kept
           _set(x, 2, np.inf), x[:-1]]
    for y in bad:
        why0, why1 = ref._check(y, A, r, lo, hi), fast._check(y, A, r, lo, hi)
        assert isinstance(why0, str) and why1 == why0
    G, h = np.vstack([np.eye(n)[3], np.eye(n)[4]]), np.array([dq[3] - 1e-3, np.inf])
    for qp in (ref, fast):
        qp._G, qp._h = G, h
    why0 = ref._check(x, A, r, lo, hi)
    assert isinstance(why0, str) and "G dq <= h" in why0
    assert fast._check(x, A, r, lo, hi) == why0


@pytest.mark.parametrize("name", ["spatial/arm7_qp_limits_circle", pytest.param(
    "spatial/hextilt_qp_line", marks=pytest.mark.slow)])
def test_whole_qp_plans_equal_the_reference(name, reference):
    """A whole qp-daqp plan (box, shortcut, check, status every step) with the compiled QP
    glue equals the numpy reference's: the same statuses, the same source (shortcut, warm
    set, backend) on every step, and the rates."""
    from uamqp.core.planner import plan_open_loop
    from uamqp.robot.library import robots_available
    from uamqp.runner import hover_for, make_method_for, prepare
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario

    if "hextilt" in name and not robots_available():
        pytest.skip("example-robot-data (the optional 'robots' extra) is not installed")
    if "qp-daqp" not in available_methods():
        pytest.skip("daqp is not installed")
    sc = load_scenario(resolve_scenario(name))
    robot, th0, trajectory, payload = prepare(sc)
    task, hover = sc.task_spec(), hover_for(sc, robot, th0)

    def plan():
        method = make_method_for(sc, "qp-daqp", robot, task)[0]
        return plan_open_loop(method, robot, trajectory, th0, task=task,
                              options=sc.plan_options(), hover=hover, payload=payload)

    p0, p1 = reference(plan), plan()
    assert p1.final_status == p0.final_status and p1.steps_completed == p0.steps_completed
    assert list(p1.status) == list(p0.status)
    k = p0.steps_completed
    np.testing.assert_array_equal(p1.qp_source[:k], p0.qp_source[:k])
    for a in ("q", "dtheta"):  # atol: the warm set's LUs differ by ~1e-12 per step, and the
        # open-loop plan carries it on (tests/test_kernel.py QP_PLAN_TOL)
        np.testing.assert_allclose(getattr(p1, a)[:k], getattr(p0, a)[:k], rtol=1e-9,
                                   atol=1e-9, err_msg=a)
