"""The paper's exact-inverse IK methods behind one step-wise interface.

Each method maps one state to joint velocities:

    solve(cfg, momentum, v_des, arm_momentum_target) -> StepResult

where ``cfg`` is the :class:`~uamqp.model.UamConfiguration` at q_k, ``momentum`` the system
[L_x, L_z, K_B] just before the step (from a momentum model or a state estimate),
``v_des`` the commanded EE velocity (m/s) and ``arm_momentum_target`` the arm's angular
momentum about the UAV CoG that zero reaction torque requires (Eq. 33; used by ``egj``).
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from uamqp.errors import ParameterError
from uamqp.ik.generalized_jacobian import GeneralizedJacobian, trolley_jacobian, zero_torque_row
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


class IkMethod(ABC):
    """One way of computing the joint velocities of a control step."""

    name: str = ""
    uses_torque_row: bool = False

    def __init__(self, n_joints: int) -> None:
        self.n = n_joints

    def reset(self) -> None:
        """Forget any state kept between steps (called before a run); stateless by default."""

    def commit(self, dq: np.ndarray) -> None:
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
        t1 = time.perf_counter()
        dq, cond = _min_norm_solve(J_G, v_des, self.options.singular_condition)  # Eq. 18
        t2 = time.perf_counter()
        status = StepStatus.SOLVED if cond <= self.options.singular_condition \
            else StepStatus.SINGULAR
        base = np.array([float(a @ dq), 0.0, 0.0])
        return StepResult(dq=dq, base_rate=base, status=status,
                          tracking_residual=float(np.linalg.norm(J_G @ dq - v_des)),
                          build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)


class GeneralizedJacobianMethod(IkMethod):
    """Generalized Jacobian with external forces (Sec. 5): dq = J_G^-1 (v_e - J_b H_b^-1 h)
    (Eq. 26), exact inverse for n = 2, Moore-Penrose pseudo-inverse for n > 2 (Eq. 8)."""

    name = "gj"

    def __init__(self, n_joints: int, options: ExactOptions | None = None) -> None:
        super().__init__(n_joints)
        self.options = options or ExactOptions()
        self.gj = GeneralizedJacobian(n_joints)

    def solve(self, cfg, momentum, v_des, arm_momentum_target):
        t0 = time.perf_counter()
        gj = self.gj.update(cfg, momentum)
        rhs = v_des - gj.drift
        t1 = time.perf_counter()
        dq, cond = _min_norm_solve(gj.J_G, rhs, self.options.singular_condition)  # Eq. 26
        t2 = time.perf_counter()
        if cond > self.options.singular_condition:
            return StepResult(dq=dq, base_rate=np.full(3, np.nan), status=StepStatus.SINGULAR,
                              build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)
        f, b = zero_torque_row(cfg, gj, arm_momentum_target)
        return StepResult(dq=dq, base_rate=gj.base_rate(dq), status=StepStatus.SOLVED,
                          tracking_residual=float(np.linalg.norm(gj.J_G @ dq - rhs)),
                          torque_residual=abs(float(f @ dq) - b),
                          build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)


class ExtendedGeneralizedJacobianMethod(IkMethod):
    """Extended generalized Jacobian (Sec. 6): the zero-reaction-torque row (Eq. 34) stacked
    under J_G (Eq. 29) and inverted; square for n = 3, min-norm for n > 3."""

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
        f, b = zero_torque_row(cfg, gj, arm_momentum_target)
        A, rhs = self.A, self.rhs
        A[:2] = gj.J_G  # Eq. 29
        A[2] = f
        rhs[:2] = v_des - gj.drift
        rhs[2] = b
        t1 = time.perf_counter()
        dq, cond = _min_norm_solve(A, rhs, self.options.singular_condition)
        t2 = time.perf_counter()
        if cond > self.options.singular_condition:
            return StepResult(dq=dq, base_rate=np.full(3, np.nan), status=StepStatus.SINGULAR,
                              build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)
        r = A @ dq - rhs
        return StepResult(dq=dq, base_rate=gj.base_rate(dq), status=StepStatus.SOLVED,
                          tracking_residual=float(np.hypot(r[0], r[1])),
                          torque_residual=abs(float(r[2])),
                          build_time_s=t1 - t0, solve_time_s=t2 - t1, condition=cond)
