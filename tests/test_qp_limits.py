"""Viability-based joint bounds (uamqp.qp.viability, docs/qp.md): the discrete braking bound
is exact, the box is never empty from a viable state, and any sequence of in-box rates keeps
position, velocity and acceleration limits forever."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uamqp.errors import ParameterError
from uamqp.qp.viability import ViabilityBounds, braking_distance, braking_rate

TOL = 1e-9


@given(d=st.floats(0.0, 5.0), A=st.floats(0.1, 500.0), dt=st.sampled_from([1e-3, 2e-3, 1e-2]),
       g=st.floats(0.05, 1.0))
def test_braking_rate_is_the_largest_rate_that_stops_in_time(d, A, dt, g):
    """S(v_brake(d)) = g d exactly, and S is increasing: a faster rate overshoots."""
    u = A * dt
    v = braking_rate(d, u, dt, g)
    assert v >= 0.0
    assert braking_distance(v, u, dt) == pytest.approx(g * d, rel=1e-9, abs=1e-15)
    assert braking_distance(v * (1 + 1e-6) + 1e-12, u, dt) > g * d


def test_braking_rate_limits():
    """No acceleration limit: g d / dt (pink's configuration limit); continuous-time limit
    sqrt(2 A d) as dt -> 0."""
    assert braking_rate(0.3, math.inf, 1e-3, 0.5) == pytest.approx(150.0)
    assert braking_rate(0.3, 20.0 * 1e-6, 1e-6) == pytest.approx(math.sqrt(2 * 20 * 0.3),
                                                                 rel=1e-4)
    assert braking_rate(-0.1, 0.02, 1e-3) == 0.0


def _simulate(vb: ViabilityBounds, q0, choices, rng_u):
    """Run random in-box rates; return the largest violation of any limit."""
    n = vb.n
    q = np.array(q0, float)
    prev = np.zeros(n)
    lo, hi = np.empty(n), np.empty(n)
    worst = 0.0
    for k in range(choices):
        viable, why = vb.box(q.tolist(), prev.tolist(), lo, hi)
        assert viable, why
        assert np.all(lo <= hi)
        s = rng_u[k % len(rng_u)]
        dq = np.where(s < 0.1, lo, np.where(s > 0.9, hi, lo + s * (hi - lo)))
        q = q + dq * vb.dt
        worst = max(worst, vb.violation(q, dq, prev))
        prev = dq
    return worst


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(1, 4), acc=st.booleans(),
       dt=st.sampled_from([1e-3, 5e-3]))
def test_random_in_box_rates_keep_every_limit_forever(seed, n, acc, dt):
    rng = np.random.default_rng(seed)
    q_min = rng.uniform(-3.0, 0.0, n)
    q_max = q_min + rng.uniform(0.2, 4.0, n)
    dq_max = rng.uniform(0.2, 8.0, n)
    margin = float(rng.uniform(0.0, 0.05))
    gain = float(rng.uniform(0.05, 1.0))
    ddq = float(rng.uniform(1.0, 100.0)) if acc else None
    vb = ViabilityBounds(q_min, q_max, dq_max, dt, margin=margin, gain=gain, ddq_max=ddq)
    q0 = rng.uniform(q_min + margin, q_max - margin)
    extremes = rng.uniform(0, 1, 4000)
    extremes[rng.uniform(0, 1, 4000) < 0.5] = rng.choice([0.0, 1.0], 4000)[:1]
    assert _simulate(vb, q0, 4000, extremes) <= TOL


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_the_box_is_never_empty_from_a_viable_state(seed):
    """Any state reached by a rate that was in the previous box has a non-empty box: the
    braking candidate max(|v| - u, 0) sign(v) lies in it."""
    rng = np.random.default_rng(seed)
    dt = 1e-3
    q_min, q_max = np.array([-1.0]), np.array([1.0])
    vb = ViabilityBounds(q_min, q_max, [5.0], dt, margin=0.01, gain=float(rng.uniform(0.1, 1)),
                         ddq_max=float(rng.uniform(1, 50)))
    lo, hi = np.empty(1), np.empty(1)
    q = [float(rng.uniform(-0.99, 0.99))]
    prev = [float(rng.uniform(-5, 5))]
    if not vb.box(q, prev, lo, hi)[0]:
        return  # not a viable state: nothing to show
    v = float(rng.uniform(lo[0], hi[0]))
    q1 = [q[0] + v * dt]
    assert vb.box(q1, [v], lo, hi)[0]
    c = math.copysign(max(abs(v) - vb.u, 0.0), v)
    assert lo[0] - 1e-12 <= c <= hi[0] + 1e-12


def test_non_viable_state_is_named_and_keeps_rate_limits():
    vb = ViabilityBounds([-1.0], [1.0], [2.0], 1e-3, margin=0.05, ddq_max=10.0,
                         names=("elbow",))
    lo, hi = np.empty(1), np.empty(1)
    viable, why = vb.box([1.2], [0.0], lo, hi)  # started outside the range
    assert not viable and "elbow" in why and "1.2" in why
    assert lo[0] <= hi[0] and hi[0] <= 0.0 and lo[0] >= -10.0 * 1e-3 - 1e-15
    viable, why = vb.box([0.9], [2.0], lo, hi)  # too fast to stop before 0.95
    assert not viable and abs(lo[0] - (2.0 - 0.01)) < 1e-12  # brakes as hard as allowed


def test_without_acceleration_limit_bounds_are_position_and_velocity():
    vb = ViabilityBounds([-1.0, -2.0], [1.0, 2.0], [3.0, 0.5], 1e-2, margin=0.0, gain=0.5)
    lo, hi = np.empty(2), np.empty(2)
    assert vb.box([0.99, 0.0], [-3.0, 0.5], lo, hi)[0]
    np.testing.assert_allclose(hi, [0.5 * 0.01 / 1e-2, 0.5])
    np.testing.assert_allclose(lo, [-3.0, -0.5])


def test_unbounded_joint_has_only_rate_limits():
    vb = ViabilityBounds([-math.inf], [math.inf], [2.0], 1e-3, ddq_max=10.0)
    lo, hi = np.empty(1), np.empty(1)
    assert vb.box([123.0], [1.0], lo, hi)[0]
    np.testing.assert_allclose([lo[0], hi[0]], [0.99, 1.01])


@pytest.mark.parametrize("kw, field", [
    ({"ddq_max": -1.0}, "method.options.ddq_max_rad_s2"),
    ({"gain": 0.0}, "method.options.position_gain"),
    ({"margin": 0.6}, "method.options.position_margin_rad"),
])
def test_bad_limits_are_named(kw, field):
    with pytest.raises(ParameterError) as e:
        ViabilityBounds([-0.5], [0.5], [1.0], 1e-3, **kw)
    assert e.value.field == field
    with pytest.raises(ParameterError, match="q_min"):
        ViabilityBounds([0.5], [0.4], [1.0], 1e-3)
    with pytest.raises(ParameterError, match="dq_max"):
        ViabilityBounds([0.0], [0.4], [0.0], 1e-3)


# -- the one QP of a step (uamqp.qp.formulation) on random data --------------------------------


def _step_qp(n, m_track, modes, backend, shortcut=False):
    from uamqp.qp.backends import NATIVE_BACKENDS
    from uamqp.qp.formulation import Row, StepQp, backend_chain

    rows = [Row("track", "hard", 1e6)] * m_track
    for mode in modes:
        rows.append(Row("torque", mode, 0.0 if mode == "soft" else 1e4,
                        quad=10.0 if mode == "soft" else 0.0,
                        beta=0.01 if mode == "bounded" else 0.0))
    return StepQp(n, rows, np.ones(n), backend_chain(NATIVE_BACKENDS[backend]),
                  shortcut=shortcut)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(3, 7))
def test_hard_rows_feasible_inside_the_box_give_the_min_norm_solution(seed, n):
    """Exact penalty: where the hard rows can hold inside the box, the QP's answer is the
    min-norm solution of the rows (no slack), from the backend and from the shortcut."""
    pytest.importorskip("daqp")
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, n))
    A = rng.normal(size=(m, n))
    r = 0.1 * rng.normal(size=m)
    x_ref = np.linalg.lstsq(A, r, rcond=None)[0]
    lo, hi = np.full(n, -10.0), np.full(n, 10.0)
    for shortcut in (False, True):
        qp = _step_qp(n, m, (), "daqp", shortcut)
        ans = qp.solve(A, r, lo, hi)
        assert ans.status.value == "optimal"
        np.testing.assert_allclose(ans.dq, x_ref, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_backends_agree_on_random_relaxed_steps(seed):
    """A tight box forces slacks: DAQP, quadprog and ProxQP (polished, or its checked
    fallback when it hits its cap) give one answer and one status."""
    for mod in ("daqp", "quadprog", "proxsuite"):
        pytest.importorskip(mod)
    rng = np.random.default_rng(seed)
    n = 4
    A = rng.normal(size=(4, n))
    r = rng.normal(size=4)
    lo, hi = -rng.uniform(0.05, 1.0, n), rng.uniform(0.05, 1.0, n)
    answers = {}
    for be in ("daqp", "quadprog", "proxqp"):
        qp = _step_qp(n, 2, ("hard", "bounded"), be)
        answers[be] = qp.solve(A, r, lo, hi)
    ref = answers["daqp"]
    assert ref.dq is not None
    for be, ans in answers.items():
        assert ans.status is ref.status, be
        np.testing.assert_allclose(ans.dq, ref.dq, atol=1e-7)
    assert np.all(ref.dq >= lo) and np.all(ref.dq <= hi)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31))
def test_the_answer_moves_continuously_as_a_bound_closes_in(seed):
    """Sweeping one joint's upper bound through the hard solution and beyond the point
    where tracking must give: the answer is Lipschitz in the bound (no jump where the
    status changes from optimal to torque_relaxed to tracking_relaxed)."""
    pytest.importorskip("daqp")
    rng = np.random.default_rng(seed)
    n = 3
    A = rng.normal(size=(3, n))
    r = 0.1 * rng.normal(size=3)
    x_star = np.linalg.solve(A, r)
    j = int(np.argmax(np.abs(x_star)))
    qp = _step_qp(n, 2, ("hard",), "daqp")
    lo = np.full(n, -5.0)
    us = np.linspace(abs(x_star[j]) + 0.05, -0.05, 801) * np.sign(x_star[j])
    prev, jumps, statuses = None, 0.0, []
    for u in us:
        hi = np.full(n, 5.0)
        lo_j = lo.copy()
        if x_star[j] > 0:
            hi[j] = u
        else:
            lo_j[j] = u
        ans = qp.solve(A, r, lo_j, hi)
        statuses.append(ans.status.value)
        if prev is not None:
            jumps = max(jumps, float(np.max(np.abs(ans.dq - prev))))
        prev = ans.dq
    step = abs(us[1] - us[0])
    # from the hard solution the sweep must relax a row (torque, or tracking directly when
    # the torque row's multiplier is the larger: e.g. seed 97050982)
    assert statuses[0] == "optimal" and any(s != "optimal" for s in statuses)
    # Lipschitz (constant of the order of cond(A)): no jump at any status change
    assert jumps <= 10.0 * np.linalg.cond(A) * step
