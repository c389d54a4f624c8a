"""One dense QP over the joint velocities dq (rad/s), with fixed dimensions:

    minimise    1/2 dq^T P dq + c^T dq
    subject to  A dq = b                  (m_eq rows: tracking, maybe the torque row)
                l <= C dq <= u            (m_in rows: the bounded torque row)
                lower <= dq <= upper      (joint limits, a box)

Each level of the fallback ladder (docs/qp.md) has its own :class:`QpProblem` with fixed
m_eq and m_in, so a backend can build its workspace once and only update numbers. Arrays are
preallocated and filled in place every step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class QpProblem:
    """Dense QP data (module docstring); every array has a fixed shape."""

    P: np.ndarray
    c: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray  # noqa: E741 (the usual name)
    u: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def zeros(cls, n: int, m_eq: int, m_in: int) -> QpProblem:
        return cls(P=np.zeros((n, n)), c=np.zeros(n), A=np.zeros((m_eq, n)), b=np.zeros(m_eq),
                   C=np.zeros((m_in, n)), l=np.zeros(m_in), u=np.zeros(m_in),
                   lower=np.zeros(n), upper=np.zeros(n))

    @property
    def n(self) -> int:
        return self.c.size

    @property
    def m_eq(self) -> int:
        return self.b.size

    @property
    def m_in(self) -> int:
        return self.l.size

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
            A, b = self.A, self.b
        return qpsolvers.Problem(self.P, self.c, G, h, A, b, self.lower, self.upper)
