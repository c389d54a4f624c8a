"""The paper's exact-inverse IK methods behind one step-wise interface.

Each method maps one state to joint velocities:

    solve(cfg, momentum, v_des, arm_momentum_target) -> StepResult

where ``cfg`` is the :class:`~uamqp.model.UamConfiguration` at q_k, ``momentum`` the system
[L_x, L_z, K_B] just before the step (from a momentum model or a state estimate),
``v_des`` the commanded EE velocity (m/s) and ``arm_momentum_target`` the arm's angular
momentum about the UAV CoG that zero reaction torque requires (Eq. 33; used by ``egj``).
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from uamqp.errors import ParameterError
from uamqp.ik.floatops import dot as _dot
from uamqp.ik.generalized_jacobian import (
    GeneralizedJacobian,
    trolley_jacobian,
    zero_torque_row,  # noqa: F401  (re-exported)
    zero_torque_row_list,
)
from uamqp.ik.result import StepResult, StepStatus
from uamqp.model.configuration import UamConfiguration


@dataclass(frozen=True)
class ExactOptions:
    """Options of the exact-inverse methods.

    Attributes:
        singular_condition: a matrix whose 2-norm condition number exceeds this is treated
            as singular and the step gets status ``singular``.
    """

    singular_condition: float = 1e8

    def __post_init__(self) -> None:
        if not np.isfinite(self.singular_condition) or self.singular_condition <= 1:
            raise ParameterError("method.singular_condition", self.singular_condition,
                                 "a finite number > 1")


def _min_norm_solve(A: np.ndarray, b: np.ndarray, max_cond: float
                    ) -> tuple[np.ndarray, float]:
    """x = A^-1 b (square) or A^+ b (wide, Eq. 8), with its condition number."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    if cond > max_cond:
        return np.zeros(A.shape[1]), cond
    return Vt.T @ ((U.T @ b) / s), cond


# Below this fraction of the singular threshold the closed forms are trusted; above it (and
# for any degenerate case) the SVD decides, so singular steps are classified exactly as before.
_FAST_COND_MARGIN = 1e-3


def _cubic_root(c2: float, c1: float, c0: float, x: float) -> float:
    """Newton on x^3 - c2 x^2 + c1 x - c0 from ``x`` (monotone: from 0 to the smallest root,
    from c2 to the largest, the roots being the squared singular values)."""
    for _ in range(60):
        p = ((x - c2) * x + c1) * x - c0
        dp = (3.0 * x - 2.0 * c2) * x + c1
        if dp == 0.0:
            break
        step = p / dp
        x -= step
        if abs(step) <= 1e-10 * abs(x):  # quadratic: the next step is below rounding
            break
    return x


def _min_norm_solve_rows(A: list[list[float]], b: list[float], max_cond: float
                         ) -> tuple[list[float], float] | None:
    """:func:`_min_norm_solve` in plain floats for the shapes of the exact methods.

    Handles 2 x n (n >= 2; square by cofactors, wide by A = L Q from Gram-Schmidt on the two
    rows, x = Q^T L^-1 b, the singular values being those of the 2x2 L) and 3 x 3
    (cofactors; the condition number from the roots of the characteristic polynomial of
    A^T A, whose coefficients ||A||_F^2, ||adj A||_F^2 and det(A)^2 are formed from A
    directly). Returns None when the shape is
    not handled or the matrix is anywhere near singular: the caller then uses the SVD.
    """
    m = len(A)
    n = len(A[0])
    limit = max_cond * _FAST_COND_MARGIN
    if m == 2:
        r0, r1 = A
        b0, b1 = b
        if n == 2:
            a, c = r0
            d, e = r1
            det = a * e - c * d
            tr = a * a + c * c + d * d + e * e
            dg = a * a + c * c - d * d - e * e
            g01 = a * d + c * e
            D = det * det
        elif n > 2:
            # A = L Q (Gram-Schmidt on the two rows), L = [[l00, 0], [l10, l11]].
            g00 = g01 = 0.0
            for x, y in zip(r0, r1):
                g00 += x * x
                g01 += x * y
            if not (g00 > 0.0 and math.isfinite(g00)):
                return None
            t = g01 / g00
            w = [y - t * x for x, y in zip(r0, r1)]
            s11 = 0.0
            for y in w:
                s11 += y * y
            l00 = math.sqrt(g00)
            l10 = g01 / l00
            l11 = math.sqrt(s11)
            if not (l11 > 0.0 and math.isfinite(l11)):
                return None
            tr = g00 + l10 * l10 + s11  # singular values of L (as of A)
            dg = g00 - l10 * l10 - s11
            g01 = l00 * l10
            D = (l00 * l11) ** 2
        else:
            return None
        lmax = 0.5 * (tr + math.sqrt(dg * dg + 4.0 * g01 * g01))
        if not (D > 0.0 and lmax > 0.0 and math.isfinite(D) and math.isfinite(lmax)):
            return None
        cond = math.sqrt(lmax * lmax / D)
        if not cond <= limit:
            return None
        if n == 2:
            return [(e * b0 - c * b1) / det, (a * b1 - d * b0) / det], cond
        z0 = b0 / l00
        z1 = (b1 - l10 * z0) / l11
        c0, c1 = z0 / l00, z1 / l11  # x = z0 q0 + z1 q1, q0 = r0 / l00, q1 = w / l11
        return [c0 * x + c1 * y for x, y in zip(r0, w)], cond
    if m == 3 and n == 3:
        (a, bb, c), (d, e, f), (g, h, i) = A
        C00, C01, C02 = e * i - f * h, f * g - d * i, d * h - e * g
        C10, C11, C12 = c * h - bb * i, a * i - c * g, bb * g - a * h
        C20, C21, C22 = bb * f - c * e, c * d - a * f, a * e - bb * d
        det = a * C00 + bb * C01 + c * C02
        c2 = a * a + bb * bb + c * c + d * d + e * e + f * f + g * g + h * h + i * i
        c1 = (C00 * C00 + C01 * C01 + C02 * C02 + C10 * C10 + C11 * C11 + C12 * C12
              + C20 * C20 + C21 * C21 + C22 * C22)
        c0 = det * det
        if not (c0 > 0.0 and math.isfinite(c0) and math.isfinite(c1) and math.isfinite(c2)):
            return None
        # Frobenius bound first: cond_2 <= ||A||_F ||A^-1||_F = sqrt(c2 c1) / |det|.
        if not math.sqrt(c2 * c1) / abs(det) <= limit:
            return None
        lmax = _cubic_root(c2, c1, c0, c2)
        # The other two roots solve x^2 - (c2 - lmax) x + c0 / lmax = 0; one Newton step on
        # the cubic polishes the small one.
        sm = c2 - lmax
        pr = c0 / lmax
        lmid = 0.5 * (sm + math.sqrt(max(sm * sm - 4.0 * pr, 0.0)))
        lmin = pr / lmid if lmid > 0.0 else 0.0
        if lmin > 0.0:
            dp = (3.0 * lmin - 2.0 * c2) * lmin + c1
            if dp != 0.0:
                lmin -= (((lmin - c2) * lmin + c1) * lmin - c0) / dp
        if not (lmin > 0.0 and lmax >= lmin):
            return None
        cond = math.sqrt(lmax / lmin)
        b0, b1, b2 = b
        r = 1.0 / det
        return [(C00 * b0 + C10 * b1 + C20 * b2) * r,
                (C01 * b0 + C11 * b1 + C21 * b2) * r,
                (C02 * b0 + C12 * b1 + C22 * b2) * r], cond
    return None


def _solve_rows(A: list[list[float]], b: list[float], max_cond: float
                ) -> tuple[np.ndarray, list[float] | None, float]:
    """Fast path, else SVD: (dq array, dq floats or None if singular, condition)."""
    fast = _min_norm_solve_rows(A, b, max_cond)
    if fast is not None:
        return np.array(fast[0]), fast[0], fast[1]
    dq, cond = _min_norm_solve(np.array(A), np.array(b), max_cond)
    return dq, (dq.tolist() if cond <= max_cond else None), cond


class IkMethod(ABC):
    """One way of computing the joint velocities of a control step."""

    name: str = ""
    uses_torque_row: bool = False

    def __init__(self, n_joints: int) -> None:
        self.n = n_joints

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless by default
        """Forget any state kept between steps (called before a run); stateless by default."""

    def commit(self, dq: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Told the joint rates actually applied over the step just taken (``solve`` may be
        called more than once per step, e.g. by the Heun integrator). No-op by default."""

    @abstractmethod
    def solve(self, cfg: UamConfiguration, momentum: np.ndarray, v_des: np.ndarray,
              arm_momentum_target: float) -> StepResult:
        """Joint velocities for one step (see module docstring)."""


class TrolleyMethod(IkMethod):
    """Generalized Jacobian of the ideal trolley (Sec. 4, Eqs. 14-18): the base only moves in
    x and the x-momentum stays zero; z, phi, gravity and the PID are ignored."""

    name = "trolley"

    def __init__(self, n_joints: int, options: ExactOptions | None = None) -> None:
        super().__init__(n_joints)
        self.options = options or ExactOptions()

    def solve(self, cfg, momentum, v_des, arm_momentum_target):
        t0 = time.perf_counter()
        J_G, a = trolley_jacobian(cfg)
        rows = J_G.tolist()
        t1 = time.perf_counter()
        dq, dql, cond = _solve_rows(rows, v_des.tolist(),
                                    self.options.singular_condition)  # Eq. 18
        t2 = time.perf_counter()
        status = StepStatus.SOLVED if cond <= self.options.singular_condition \
            else StepStatus.SINGULAR
        base = np.array([float(a @ dq), 0.0, 0.0])
        return StepResult(dq=dq, base_rate=base, status=status,
                          tracking_residual=float(np.linalg.norm(J_G @ dq - v_des)),
                          build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)


class GeneralizedJacobianMethod(IkMethod):
    """Generalized Jacobian with external forces (Sec. 5): dq = J_G^-1 (v_e - J_b H_b^-1 h)
    (Eq. 26), exact inverse for n = 2, Moore-Penrose pseudo-inverse for n > 2 (Eq. 8).

    The small solves run on plain floats (:func:`_min_norm_solve_rows`), the SVD being the
    fallback near a singularity; ``tests/test_fast_step.py`` checks it against the textbook
    ``np.linalg`` version."""

    name = "gj"

    def __init__(self, n_joints: int, options: ExactOptions | None = None) -> None:
        super().__init__(n_joints)
        self.options = options or ExactOptions()
        self.gj = GeneralizedJacobian(n_joints)

    def solve(self, cfg, momentum, v_des, arm_momentum_target):
        t0 = time.perf_counter()
        gj = self.gj.update(cfg, momentum)
        v0, v1 = v_des.tolist()
        d0, d1 = gj.drift_list
        rhs = [v0 - d0, v1 - d1]
        t1 = time.perf_counter()
        dq, dql, cond = _solve_rows(gj.J_G_rows, rhs,
                                    self.options.singular_condition)  # Eq. 26
        t2 = time.perf_counter()
        if dql is None:
            return StepResult(dq=dq, base_rate=np.full(3, np.nan), status=StepStatus.SINGULAR,
                              build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)
        f, b = zero_torque_row_list(cfg, gj, arm_momentum_target)
        G0, G1 = gj.J_G_rows
        return StepResult(dq=dq, base_rate=gj.base_rate_list(dql), status=StepStatus.SOLVED,
                          tracking_residual=math.hypot(_dot(G0, dql) - rhs[0],
                                                       _dot(G1, dql) - rhs[1]),
                          torque_residual=abs(_dot(f, dql) - b),
                          build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)


class ExtendedGeneralizedJacobianMethod(IkMethod):
    """Extended generalized Jacobian (Sec. 6): the zero-reaction-torque row (Eq. 34) stacked
    under J_G (Eq. 29) and inverted; square for n = 3, min-norm for n > 3.

    As :class:`GeneralizedJacobianMethod`, on plain floats with the SVD as the fallback."""

    name = "egj"
    uses_torque_row = True

    def __init__(self, n_joints: int, options: ExactOptions | None = None) -> None:
        if n_joints < 3:
            raise ParameterError("method", "egj", "an arm with n >= 3 joints (the torque row "
                                 f"needs a redundant DOF; this arm has {n_joints})")
        super().__init__(n_joints)
        self.options = options or ExactOptions()
        self.gj = GeneralizedJacobian(n_joints)
        self.A = np.zeros((3, n_joints))
        self.rhs = np.zeros(3)

    def solve(self, cfg, momentum, v_des, arm_momentum_target):
        t0 = time.perf_counter()
        gj = self.gj.update(cfg, momentum)
        f, b = zero_torque_row_list(cfg, gj, arm_momentum_target)
        G0, G1 = gj.J_G_rows
        A = [G0, G1, f]  # Eq. 29
        v0, v1 = v_des.tolist()
        d0, d1 = gj.drift_list
        rhs = [v0 - d0, v1 - d1, b]
        t1 = time.perf_counter()
        dq, dql, cond = _solve_rows(A, rhs, self.options.singular_condition)
        t2 = time.perf_counter()
        self.A[0], self.A[1], self.A[2] = A
        self.rhs[:] = rhs
        if dql is None:
            return StepResult(dq=dq, base_rate=np.full(3, np.nan), status=StepStatus.SINGULAR,
                              build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)
        return StepResult(dq=dq, base_rate=gj.base_rate_list(dql), status=StepStatus.SOLVED,
                          tracking_residual=math.hypot(_dot(G0, dql) - rhs[0],
                                                       _dot(G1, dql) - rhs[1]),
                          torque_residual=abs(_dot(f, dql) - b),
                          build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)
