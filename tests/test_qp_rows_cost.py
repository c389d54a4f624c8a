"""The extra rows' glue of the QP step (issue 18, Performance): the fast finite checks keep
their contract (a non-finite G or a NaN h raises by name, an overflowing sum of finite
entries and h = +inf do not), a limit's rows passed as they are give the answer of the
stacked path, and the actuator rows named by a relaxed step follow the rows' residuals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uamqp.errors import ParameterError
from uamqp.methods import available_methods
from uamqp.qp.backends import DaqpBackend
from uamqp.qp.formulation import Row, StepQp

pytestmark = pytest.mark.skipif("qp-daqp" not in available_methods(), reason="no daqp")


def _qp(n=3):
    rows = [Row("track", "hard", 1e4) for _ in range(2)]
    return StepQp(n, rows, np.ones(n), [DaqpBackend], shortcut=True)


A = np.array([[1.0, 0.2, 0.0], [0.0, 1.0, 0.3]])
R = np.array([0.5, -0.2])
LO, UP = -np.ones(3), np.ones(3)


@pytest.mark.parametrize("where", ["G", "h"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_G_or_a_nan_h_raises_by_name(where, value):
    G, h = np.array([[1.0, 0.0, 0.0]]), np.array([0.3])
    (G if where == "G" else h)[0, ...] = value
    qp = _qp()
    if where == "h" and value == math.inf:  # an unused row: allowed, and it binds nothing
        ans = qp.solve(A, R, LO, UP, None, G, h)
        np.testing.assert_allclose(ans.dq, qp.solve(A, R, LO, UP).dq, atol=1e-14)
        return
    if where == "h" and value == -math.inf:  # finite-only test is G's; h = -inf: infeasible
        assert qp.solve(A, R, LO, UP, None, G, h).dq is None
        return
    with pytest.raises(ParameterError, match="qp.G, qp.h"):
        qp.solve(A, R, LO, UP, None, G, h)


def test_finite_entries_whose_sum_overflows_are_accepted():
    """sum(G) = inf with every entry finite: the exact test runs and accepts them (a row
    far from binding)."""
    G = np.array([[1e308, 1e308, 0.0], [-1e308, -1e308, 0.0]])
    h = np.full(2, np.finfo(float).max)
    with np.errstate(over="ignore"):
        assert not math.isfinite(G.sum())
    with np.errstate(over="ignore"):
        ans = _qp().solve(A, R, LO, UP, None, G, h)
    assert ans.dq is not None


def test_one_limit_passed_as_is_equals_the_stacked_rows():
    """The rows of one limit go to the QP as they are; the same rows split over two limits
    are stacked: both give the same answer (a binding row)."""
    from uamqp.qp.method import QpMethod

    G = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    h = np.array([0.1, 0.05])

    class Fixed:
        def __init__(self, G, h):
            self.G, self.h = G, h

        def compute_qp_inequalities(self, state, rows, dt, torque_rhs=None):
            return self.G, self.h

        def reset(self):
            pass

        def commit(self, dq):
            pass

    m = QpMethod.__new__(QpMethod)  # only the stacking of _inequalities is used
    m.dt_s, m.row_limits = 1e-3, [Fixed(G, h)]
    G1, h1, k1 = m._inequalities(None, None, None)
    assert G1 is G and h1 is h
    assert k1 == [(0, 0), (0, 1)]  # keyed by limit and row (g_keys; no pair names here)
    m.row_limits = [Fixed(G[:1], h[:1]), Fixed(G[1:], h[1:])]
    G2, h2, k2 = m._inequalities(None, None, None)
    assert k2 == [(0, 0), (1, 0)]
    np.testing.assert_array_equal(G2, G)
    np.testing.assert_array_equal(h2, h)
    qp = _qp()
    a1 = qp.solve(A, R, LO, UP, None, G1, h1)
    qp.reset()  # a cold DAQP again (a warm start would only agree to round-off)
    a2 = qp.solve(A, R, LO, UP, None, G2, h2)
    assert G1[0] @ a1.dq == pytest.approx(h[0], abs=1e-12)  # the row binds
    np.testing.assert_array_equal(a1.dq, a2.dq)
