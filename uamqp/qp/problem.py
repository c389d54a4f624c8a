"""One dense QP over the joint velocities dq (rad/s), with fixed dimensions:

    minimise    1/2 dq^T P dq + c^T dq
    subject to  A x = b                   (m_eq rows: tracking, hard and soft torque rows)
                l <= C x <= u             (m_in rows: bounded torque rows)
                lower <= x <= upper       (the viable joint box, slacks >= 0)

over x = [dq; s+; s-] (uamqp.qp.formulation, docs/qp.md). One :class:`QpProblem` of fixed
dimensions per method, so a backend builds its workspace once and only updates numbers.
Arrays are preallocated once and filled in place every step.

Storage is packed the way DAQP reads it, and the named arrays are views into it:

* ``Ad`` (m_eq + m_in, n) = [A; C] (``A = Ad[:m_eq]``, ``C = Ad[m_eq:]``);
* ``bu`` (n + m_eq + m_in,) = [upper; b; u] and ``bl`` = [lower; b; l] (b is stored in both:
  write it into both halves);
* ``P`` (n, n) is a view of the flat ``P_flat``; ``P_version`` counts writes of P so that
  persistent backends pass it to the solver only when it changed.
"""

from __future__ import annotations

import numpy as np


class QpProblem:
    """Dense QP data (module docstring); every array has a fixed shape."""

    def __init__(self, n: int, m_eq: int, m_in: int) -> None:
        self._n, self._me, self._mi = n, m_eq, m_in
        self.P_flat = np.zeros(n * n)
        self.P = self.P_flat.reshape(n, n)
        self.P_version = 0
        self.c = np.zeros(n)
        self.Ad_flat = np.zeros((m_eq + m_in) * n)
        self.Ad = self.Ad_flat.reshape(m_eq + m_in, n)
        self.A = self.Ad[:m_eq]
        self.C = self.Ad[m_eq:]
        self.bu = np.zeros(n + m_eq + m_in)
        self.bl = np.zeros(n + m_eq + m_in)
        self.upper = self.bu[:n]
        self.lower = self.bl[:n]
        self.b = self.bu[n:n + m_eq]
        self.u = self.bu[n + m_eq:]
        self.l = self.bl[n + m_eq:]  # noqa: E741 (the usual name)

    @classmethod
    def zeros(cls, n: int, m_eq: int, m_in: int) -> QpProblem:
        return cls(n, m_eq, m_in)

    @property
    def n(self) -> int:
        return self._n

    @property
    def m_eq(self) -> int:
        return self._me

    @property
    def m_in(self) -> int:
        return self._mi

    def set_objective(self, P_flat: list[float] | None, c: list[float]) -> None:
        """P (row-major floats; None keeps it) and c."""
        if P_flat is not None:
            self.P_flat[:] = P_flat
            self.P_version += 1
        self.c[:] = c

    def inequality_violation(self, x: np.ndarray) -> float:
        """Largest violation of the box and the two-sided rows at ``x`` (0 if feasible)."""
        v = max(0.0, float(np.max(x - self.upper)), float(np.max(self.lower - x)))
        if self.m_in:
            r = self.C @ x
            v = max(v, float(np.max(r - self.u)), float(np.max(self.l - r)))
        return v

    def equality_residual(self, x: np.ndarray) -> np.ndarray:
        return self.A @ x - self.b

    def to_qpsolvers(self):
        """This problem as a :class:`qpsolvers.Problem` (G x <= h stacks C and -C)."""
        import qpsolvers

        G = h = None
        if self.m_in:
            G = np.vstack([self.C, -self.C])
            h = np.concatenate([self.u, -self.l])
        A = b = None
        if self.m_eq:
            A, b = self.A.copy(), self.b.copy()
        return qpsolvers.Problem(self.P.copy(), self.c.copy(), G, h, A, b, self.lower.copy(),
                                 self.upper.copy())
