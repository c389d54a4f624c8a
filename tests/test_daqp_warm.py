"""DAQP's warm start (uamqp.qp.backends.DaqpBackend): the previous step's multipliers give
the initial active set; the answer is the cold solve's, in fewer iterations."""

import numpy as np
import pytest

pytest.importorskip("daqp")

from uamqp.qp.backends import DaqpBackend  # noqa: E402
from uamqp.qp.problem import QpProblem  # noqa: E402


def _fill(p: QpProblem, rng, shift: float) -> None:
    """A strictly convex QP with 3 equality rows and a box that binds on some joints."""
    n = p.n
    p.set_objective(np.diag(1.0 + np.arange(n)).ravel().tolist(),
                    (np.linspace(-2.0, 2.0, n) + shift).tolist())
    p.A[:] = rng.standard_normal((p.m_eq, n))
    p.b[:] = 0.1 * np.arange(p.m_eq)
    p.bl[n:] = p.b
    p.upper[:] = 0.3
    p.lower[:] = -0.3


def test_warm_solves_are_the_cold_ones_in_fewer_iterations():
    rng = np.random.default_rng(3)
    warm, cold = QpProblem(12, 3, 0), QpProblem(12, 3, 0)
    be_w = DaqpBackend(warm)
    A = rng.standard_normal((3, 12))
    for k in range(20):  # a slowly moving QP, like consecutive control steps
        for p in (warm, cold):
            _fill(p, np.random.default_rng(7), 0.01 * k)
            p.A[:] = A + 1e-3 * k
        x_w, why = be_w.solve()
        be_c = DaqpBackend(cold)  # a new backend: no multipliers, a cold solve
        x_c, why_c = be_c.solve()
        assert why == why_c == "solved"
        np.testing.assert_allclose(x_w, x_c, atol=1e-10)
        assert np.abs(x_c).max() == pytest.approx(0.3)  # the box binds: not a trivial QP
        if k:
            assert be_w.iterations < be_c.iterations, k
    be_w.reset()
    be_w.solve()
    assert be_w.iterations == be_c.iterations  # reset: cold again
