"""The warm set (uamqp/qp/formulation.py StepQp._warm, _remember, commit): past a declined
KKT shortcut, the last taken step's active set is solved exactly and accepted only as a KKT
point of the step's QP, so it is *the* optimum, the point any backend reaches.

- On slowly varying step sequences (bounds reached and left, rows relaxed and held, G rows,
  a G row that comes and goes)
  every step equals a run with the shortcut and warm set off (DAQP on every step) to 1e-8
  rad/s with the same status (a relaxed row's weight 1e6 enters the KKT right-hand side,
  whose rounding reaches 1.3e-9 on these draws); the warm set answers most steps past the
  shortcut, and the backend the rest (the steps whose active set changed).
- The compiled kernel takes the same decisions as the numpy reference (the same source on
  every step, dq to 1e-9: the two LUs round differently, 2.3e-10 measured).
- Only a step taken (``commit``) sets the warm set; ``reset`` drops it; with
  ``shortcut=False`` it is never used.
"""

from __future__ import annotations

import numpy as np
import pytest

from uamqp import kernel
from uamqp.core.result import StepStatus
from uamqp.errors import ParameterError
from uamqp.qp import formulation
from uamqp.qp.backends import NATIVE_BACKENDS
from uamqp.qp.formulation import BACKEND, SHORTCUT, WARM_SET, Row, StepQp, backend_chain

ROW_SETS = {
    "track+hard": [Row("track", "hard", 1e6)] * 3 + [Row("torque", "hard", 1e4)] * 2,
    "bounded": ([Row("track", "hard", 1e6)] * 2 + [Row("torque", "bounded", 1e4, beta=0.05)]
                + [Row("torque", "hard", 1e4)]),
    "soft": [Row("torque", "soft", 0.0, quad=2.0)] * 2 + [Row("track", "hard", 1e6)] * 2,
}
N = 6


def _qp(rows, shortcut=True, compiled=True, monkeypatch=None, max_ineq=0, exchanges=None):
    """A StepQp with DAQP alone; ``exchanges``: WARM_EXCHANGES for it (None: the default)."""
    keep = formulation.WARM_EXCHANGES
    if exchanges is not None:
        formulation.WARM_EXCHANGES = exchanges
    if not compiled:
        monkeypatch.setattr(kernel, "COMPILED", None)
    try:
        q = StepQp(N, rows, np.ones(N), backend_chain(NATIVE_BACKENDS["daqp"], fallback=False),
                   shortcut=shortcut, max_ineq=max_ineq)
    finally:
        formulation.WARM_EXCHANGES = keep
        if not compiled:
            monkeypatch.undo()
    return q


def _steps(seed, m, k=240, with_g=False):
    """k consecutive steps of one smooth motion: rows, targets and box drift slowly, so the
    active set (joints at a bound, relaxed rows, a G row) holds for runs of steps and
    changes now and then; ``with_g`` "varying": a second G row, far from binding, on every
    third tenth of the motion."""
    rng = np.random.default_rng(seed)
    A0, A1 = rng.normal(size=(m, N)), 0.2 * rng.normal(size=(m, N))
    r0, r1 = 0.4 * rng.normal(size=m), 0.6 * rng.normal(size=m)
    w = rng.uniform(0.5, 2.0, m)
    g0, g1 = rng.normal(size=N), 0.3 * rng.normal(size=N)
    for t in np.linspace(0.0, 2.0 * np.pi, k):
        A = A0 + A1 * np.sin(t)
        r = r0 + r1 * np.sin(w * t)
        lo = -0.3 - 0.1 * np.cos(t + np.arange(N))
        up = 0.25 + 0.1 * np.sin(t + 2.0 * np.arange(N))
        if with_g == "varying" and int(10 * t) % 3 == 0:  # a second, far row now and then
            yield (A, r, lo, up, np.vstack([g0 + g1 * np.cos(t), g1]),
                   np.array([0.02, 10.0]))
        elif with_g:
            yield A, r, lo, up, np.vstack([g0 + g1 * np.cos(t)]), np.array([0.02])
        else:
            yield A, r, lo, up, None, None


def _run(q, steps):
    out = []
    for A, r, lo, up, G, h in steps:
        ans = q.solve(A, r, lo, up, None, G, h)
        assert ans.dq is not None, ans.reason
        q.commit()
        out.append(ans)
    return out


@pytest.mark.parametrize("rows", sorted(ROW_SETS))
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("with_g", [False, "varying"])
def test_warm_set_answers_are_the_optimum(rows, seed, with_g):
    m = len(ROW_SETS[rows])
    warm = _run(_qp(ROW_SETS[rows], max_ineq=2), list(_steps(seed, m, with_g=with_g)))
    ref = _run(_qp(ROW_SETS[rows], shortcut=False, max_ineq=2),
               list(_steps(seed, m, with_g=with_g)))
    src = [a.source for a in warm]
    assert all(a.source == BACKEND for a in ref)  # the reference never skips the backend
    for k, (a, b) in enumerate(zip(warm, ref)):
        assert a.status == b.status, k
        np.testing.assert_allclose(a.dq, b.dq, rtol=0, atol=1e-8, err_msg=f"step {k}")
    past = [s for s in src if s != SHORTCUT]
    # a held G row of a step with another number of G rows is not carried over: fewer
    share = 0.7 if with_g else 0.8
    assert past.count(WARM_SET) >= share * len(past) > 0, (rows, seed, np.bincount(src))
    assert BACKEND in src  # the active set changed on some steps: the backend answered them
    assert any(a.status != StepStatus.OPTIMAL for a, s in zip(warm, src) if s == WARM_SET) or (
        rows != "track+hard")  # relaxed rows are answered on the warm set too


@pytest.mark.parametrize("rows,with_g", [("bounded", False), ("soft", False),
                                         ("track+hard", True), ("bounded", True),
                                         ("bounded", "varying")])
def test_compiled_warm_set_takes_the_reference_decisions(rows, with_g, monkeypatch):
    if kernel.COMPILED is None:
        pytest.skip("the compiled kernel is not built")
    m = len(ROW_SETS[rows])
    a = _run(_qp(ROW_SETS[rows], max_ineq=2), list(_steps(3, m, with_g=with_g)))
    b = _run(_qp(ROW_SETS[rows], compiled=False, monkeypatch=monkeypatch, max_ineq=2),
             list(_steps(3, m, with_g=with_g)))
    assert [x.source for x in a] == [x.source for x in b]
    assert [x.source for x in a].count(WARM_SET) > 20
    for k, (x, y) in enumerate(zip(a, b)):
        np.testing.assert_allclose(x.dq, y.dq, rtol=0, atol=1e-9, err_msg=f"step {k}")


def _two_sets():
    """One tracking row dq_1 + dq_2 + dq_3 = 1 and two boxes: joint 1 at its upper bound in
    the first step's optimum, joint 2 in the second's (neither is the shortcut's)."""
    A = np.zeros((1, N))
    A[0, :3] = 1.0
    r = np.array([1.0])
    lo = np.full(N, -1.0)
    up1, up2 = np.ones(N), np.ones(N)
    up1[0] = up2[1] = 0.1
    return (A, r, lo, up1), (A, r, lo, up2)


@pytest.mark.parametrize("compiled", [True, False])
def test_only_a_taken_step_sets_the_warm_set(compiled, monkeypatch):
    if compiled and kernel.COMPILED is None:
        pytest.skip("the compiled kernel is not built")
    q = _qp([Row("track", "hard", 1e6)], compiled=compiled, monkeypatch=monkeypatch,
            exchanges=0)  # the set as it was remembered, not exchanged (below)
    p1, p2 = _two_sets()
    first = q.solve(*p1)
    assert first.source == BACKEND
    assert first.dq[0] == 0.1 and abs(first.dq[1] - 0.45) < 1e-9
    q.commit()
    assert q.solve(*p1).source == WARM_SET
    q.commit()
    assert q.solve(*p2).source == BACKEND  # not taken:
    assert q.solve(*p1).source == WARM_SET  # the warm set is still the first step's
    q.commit()
    q.solve(*p2)
    q.commit()  # taken: the second step's set
    assert q.solve(*p2).source == WARM_SET
    ans = q.solve(*p1)
    assert ans.source == BACKEND and ans.dq[0] == 0.1
    q.commit()
    q.reset()  # drops it
    assert q.solve(*p1).source == BACKEND


@pytest.mark.parametrize("compiled", [True, False])
def test_no_warm_set_without_the_shortcut(compiled, monkeypatch):
    if compiled and kernel.COMPILED is None:
        pytest.skip("the compiled kernel is not built")
    q = _qp([Row("track", "hard", 1e6)], shortcut=False, compiled=compiled,
            monkeypatch=monkeypatch)
    p1, _ = _two_sets()
    for _ in range(3):
        assert q.solve(*p1).source == BACKEND
        q.commit()


@pytest.mark.parametrize("compiled", [True, False])
def test_the_exchange_moves_the_set_to_the_new_optimum(compiled, monkeypatch):
    """From the first step's set (joint 1 at its upper bound) the second step's optimum (joint
    2 there instead) is two primal-dual exchanges away: joint 1, fixed at its new bound 1.0,
    has a multiplier of the wrong sign (freed; joint 2 is inside the box then), and on the
    set with no joint fixed joint 2 leaves the box (fixed). With fewer exchanges allowed the
    backend answers. From the shortcut's set it is one exchange."""
    if compiled and kernel.COMPILED is None:
        pytest.skip("the compiled kernel is not built")
    p1, p2 = _two_sets()
    ref = _qp([Row("track", "hard", 1e6)], shortcut=False, compiled=compiled,
              monkeypatch=monkeypatch).solve(*p2)
    for k in (0, 1, 2):
        q = _qp([Row("track", "hard", 1e6)], compiled=compiled, monkeypatch=monkeypatch,
                exchanges=k)
        assert q.solve(*p1).source == BACKEND  # no set yet
        q.commit()
        ans = q.solve(*p2)
        assert ans.source == (WARM_SET if k == 2 else BACKEND), k
        np.testing.assert_allclose(ans.dq, ref.dq, rtol=0, atol=1e-12)
        assert ans.dq[1] == 0.1 and abs(ans.dq[0] - 0.45) < 1e-9
    q = _qp([Row("track", "hard", 1e6)], compiled=compiled, monkeypatch=monkeypatch)
    A, r, lo, _ = p1
    assert q.solve(A, 0.1 * r, lo, p1[3]).source == SHORTCUT  # inside the box: the shortcut
    q.commit()
    ans = q.solve(*p2)  # joint 2 reaches its bound: from the shortcut's set, one exchange
    assert ans.source == WARM_SET
    np.testing.assert_allclose(ans.dq, ref.dq, rtol=0, atol=1e-12)


def test_exchanges_change_who_answers_not_the_answer():
    """With and without the exchanges every step is the same optimum (1e-9 rad/s) with the
    same status; the exchanges answer some of the steps the backend answered without them
    (none more: a rejected exchange leaves the step to the backend)."""
    calls = {}
    for rows in sorted(ROW_SETS):
        m = len(ROW_SETS[rows])
        for seed in (5, 6):
            steps = list(_steps(seed, m, with_g=True))
            a = _run(_qp(ROW_SETS[rows], max_ineq=2), steps)
            b = _run(_qp(ROW_SETS[rows], max_ineq=2, exchanges=0), steps)
            for k, (x, y) in enumerate(zip(a, b)):
                assert x.status == y.status, (rows, seed, k)
                np.testing.assert_allclose(x.dq, y.dq, rtol=0, atol=1e-9,
                                           err_msg=f"{rows} {seed} step {k}")
            calls[rows, seed] = ([x.source for x in a].count(BACKEND),
                                 [x.source for x in b].count(BACKEND))
    assert all(n_a <= n_b for n_a, n_b in calls.values()), calls
    assert sum(n_a for n_a, _ in calls.values()) < 0.8 * sum(n_b for _, n_b in calls.values())


def _moving_g_row():
    """Two steps whose binding G row (dq_1 <= 0.05, at index 0) comes back at index 1 behind a
    new, far row: the same limit at another index."""
    A = np.zeros((1, N))
    A[0, :3] = 1.0
    r, lo, up = np.array([0.3]), np.full(N, -1.0), np.ones(N)
    g = np.zeros(N)
    g[0] = 1.0
    far = np.zeros(N)
    far[3] = 1.0
    return ((A, r, lo, up, None, g[None, :], np.array([0.05])),
            (A, r, lo, up, None, np.vstack([far, g]), np.array([10.0, 0.05])))


@pytest.mark.parametrize("compiled", [True, False])
def test_g_keys_carry_a_held_row_to_its_new_index(compiled, monkeypatch):
    """With keys the held row is found at its new index and the set is the optimum at once
    (no exchange needed); without them (and without exchanges) there is no set to try."""
    if compiled and kernel.COMPILED is None:
        pytest.skip("the compiled kernel is not built")
    s1, s2 = _moving_g_row()
    ref = _qp([Row("track", "hard", 1e6)], shortcut=False, max_ineq=2, compiled=compiled,
              monkeypatch=monkeypatch).solve(*s2)
    q = _qp([Row("track", "hard", 1e6)], max_ineq=2, compiled=compiled,
            monkeypatch=monkeypatch, exchanges=0)
    first = q.solve(*s1, g_keys=("g",))
    assert first.source == BACKEND and abs(first.dq[0] - 0.05) < 1e-12
    q.commit()
    ans = q.solve(*s2, g_keys=("far", "g"))
    assert ans.source == WARM_SET
    np.testing.assert_allclose(ans.dq, ref.dq, rtol=0, atol=1e-12)
    q = _qp([Row("track", "hard", 1e6)], max_ineq=2, compiled=compiled,
            monkeypatch=monkeypatch, exchanges=0)
    q.solve(*s1)
    q.commit()
    assert q.solve(*s2).source == BACKEND  # rows by index, another count: no set


def test_g_keys_are_checked():
    s1, _ = _moving_g_row()
    q = _qp([Row("track", "hard", 1e6)], max_ineq=2)
    with pytest.raises(ParameterError, match="g_keys"):
        q.solve(*s1, g_keys=("a", "b"))
    s2 = _moving_g_row()[1]
    with pytest.raises(ParameterError, match="distinct"):
        q.solve(*s2, g_keys=("a", "a"))
