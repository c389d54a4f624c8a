"""The polish (StepQp's exact solve on an active set, used to refine quadprog's answer and to
certify the iterative backends') must never accept a point that is not the QP's optimum.

A collision damper whose distance gradient vanishes (a pair at d_s whose witness points do
not move with the arm rates) gives a row G_i ~ 1e-14 with h_i ~ 0. Read as "held", it made
the KKT system of the polish numerically singular: LAPACK returned a point off the optimum
with a multiplier of -1.9e14 that passed the sign test, and qp-quadprog's refined answer
differed from DAQP's by up to 0.096 rad/s (arm7_rotor_strike with 25 mm capsules). The
strictly convex QP has one optimum, so every backend must give it.
"""

from __future__ import annotations

import numpy as np
import pytest

from uamqp.methods import available_methods
from uamqp.qp.backends import NATIVE_BACKENDS
from uamqp.qp.formulation import Row, StepQp, backend_chain


def _solve(backend: str, A, r, lo, hi, G, h):
    rows = [Row("track", "hard", 1e6)] * 3 + [Row("torque", "hard", 1e4)] * 3
    q = StepQp(A.shape[1], rows, np.ones(A.shape[1]),
               backend_chain(NATIVE_BACKENDS[backend], fallback=False), shortcut=False)
    return q.solve(A, r, lo, hi, None, G, h)


@pytest.mark.parametrize("backend", ["quadprog", "proxqp", "osqp"])
def test_a_vanishing_inequality_row_does_not_fool_the_polish(backend):
    """200 random steps with two nearly dependent torque rows (one relaxes) and a G row of
    norm 1e-14 at h = 1e-17 beside a real one: every answer a backend gives equals DAQP's
    (before the fix: off by up to 1.1 rad/s on all three)."""
    for name in ("qp-daqp", f"qp-{backend}"):
        if name not in available_methods():
            pytest.skip(f"{name} not installed")
    rng = np.random.default_rng(3)
    n = 7
    lo, hi = np.full(n, -1.0), np.full(n, 1.0)
    compared = 0
    for _ in range(200):
        A, r = rng.normal(size=(6, n)), 0.1 * rng.normal(size=6)
        A[5] = A[4] + 1e-3 * rng.normal(size=n)
        tiny = np.zeros(n)
        tiny[rng.integers(n)] = 1e-14 * rng.normal()
        G, h = np.vstack([rng.normal(size=n), tiny]), np.array([0.5, 1e-17])
        ref = _solve("daqp", A, r, lo, hi, G, h)
        got = _solve(backend, A, r, lo, hi, G, h)
        if ref.dq is None or got.dq is None:  # no answer here: the method's fallback (DAQP)
            continue  # answers (quadprog: "inconsistent" on the 1e-14 row; OSQP uncertified)
        assert got.status is ref.status
        assert np.max(np.abs(got.dq - ref.dq)) <= 1e-6
        compared += 1
    assert compared >= 100  # quadprog 113, OSQP 110, ProxQP 200 of the 200 steps
