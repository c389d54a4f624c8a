"""The exact methods of the core behind one interface (the registry: :mod:`uamqp.methods`).

    solve(state, h, v_task, k_arm_target) -> StepResult

``state`` is the :class:`~uamqp.robot.state.RobotState` at q_k, ``h`` (6,) the system
momentum [L; K_B] (world, about the UAV CoG), ``v_task`` (n_ee,) the commanded EE task rows
(m/s, rad/s, world-aligned, in the task's row order) and ``k_arm_target`` (3,) the arm's
angular momentum about B that zero reaction torque requires at the end of the step (Eq. 33,
world, kg m^2/s).

* ``trolley``: the ideal trolley's generalized Jacobian (Sec. 4, Eqs. 14-18): the base only
  translates along world x with L_x = 0; z, attitude, gravity and the hover PID are ignored.
* ``gj``: dq = J*^+ (v_task - drift) (Eq. 26; Moore-Penrose min-norm when redundant, Eq. 8).
* ``egj``: the zero-torque rows stacked under J* (Eq. 29) and solved the same way.

More equality rows than arm DOF: status ``insufficient_dof`` (every step); a stacked matrix
whose condition number exceeds ``singular_condition``: ``singular``. In both cases dq = 0
(the arm held), the base rate that follows from it, and ``reason`` says why and what to do.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from scipy.linalg import lapack

from uamqp import kernel
from uamqp.core.result import RATE_TOLERANCE, RateCheck, StepResult, StepStatus
from uamqp.core.rows import CoreRows, RowBuilder
from uamqp.core.tasks import TaskSpec
from uamqp.errors import ParameterError
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState

INSUFFICIENT = StepStatus.INSUFFICIENT_DOF
QP_HINT = ("use a QP method whose zero-torque rows are soft (weighted) or bounded, or fewer "
           "task.position_axes / task.zero_torque_axes")


@dataclass(frozen=True)
class ExactOptions:
    """Options of the exact-inverse methods (``trolley``, ``gj``, ``egj``).

    Attributes:
        singular_condition: a row matrix whose 2-norm condition number exceeds this is
            treated as singular and the step gets status ``singular``.
    """

    singular_condition: float = 1e8

    def __post_init__(self) -> None:
        if not np.isfinite(self.singular_condition) or self.singular_condition <= 1:
            raise ParameterError("method.singular_condition", self.singular_condition,
                                 "a finite number > 1")


def min_norm_solve(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """x = A^-1 b (square) or A^+ b (wide, min-norm, Eq. 8) by the SVD, and cond_2(A).

    Args:
        A: (m, n) with m <= n; b: (m,). Returns (x (n,), condition; inf if rank-deficient).
    """
    # LAPACK's dgesdd directly (numpy's svd wrapper costs ~3 us more at 6 x 7); numpy's
    # path if it does not converge.
    U, s, Vt, info = lapack.dgesdd(A, full_matrices=0)
    if info != 0:
        if not np.isfinite(A).all():
            return np.zeros(A.shape[1]), math.nan
        U, s, Vt = np.linalg.svd(A, full_matrices=False)
    s0, sm = float(s[0]), float(s[-1])
    cond = s0 / sm if sm > 0 else (math.inf if s0 == s0 else math.nan)
    if not math.isfinite(cond):
        return np.zeros(A.shape[1]), cond
    return np.dot(np.dot(b, U) / s, Vt), cond


class IkMethod(ABC):
    """One way of computing the arm rates of a step over any :class:`RobotModel`."""

    name: str = ""
    uses_torque_rows: bool = False
    option_keys: frozenset[str] = frozenset()

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float) -> None:
        task.check_for(robot.base)
        self.robot, self.task, self.dt_s = robot, task, float(dt_s)
        self.n, self.nb = robot.n, robot.nb
        self.rate_check = RateCheck(robot.dq_max, robot.arm_names)  # marks blow-ups

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget any state kept between steps (called before a run)."""

    def commit(self, dq: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Told the arm rates actually applied over the step just taken."""

    def compiled_step(self, state: RobotState):
        """This method's step on ``state`` as a ``kernel.COMPILED.MethodStep`` for the
        planner's compiled whole step, or None (the default: the planner calls :meth:`solve`
        step by step)."""
        return None

    def compiled_result(self, q, dq, base, residual, status, cond, build_s, solve_s, source,
                        iterations, track, torque, violation, ratio) -> StepResult:
        """The :class:`StepResult` of a step that :meth:`compiled_step` took outside the
        planner (the closed-loop controller's ``kernel.COMPILED.ControlStep``): q (nq,) the
        step's configuration, dq (n,), base (nb,), residual (task rows), the status value,
        the condition, build and solve times (s), the QP source and iterations, and the
        kernel's numbers of the result: the tracking and torque residual norms, the limit
        violation and the rate ratio (``RateCheck.mark``'s, of rates the kernel checked
        finite and within their limits: a step outside them is not taken by the kernel).
        tests/test_fast_control.py pins the result to the Python step's, field by field."""
        raise NotImplementedError(f"{self.name}: no compiled step")

    def set_ee_force(self, F_N: np.ndarray | None) -> None:  # noqa: B027 - optional hook
        """Told the load's force on the EE over the coming step, N, world (Eqs. 35-36; the
        open-loop planner calls it after a grasp)."""

    @abstractmethod
    def solve(self, state: RobotState, h: np.ndarray, v_task: np.ndarray,
              k_arm_target: np.ndarray) -> StepResult:
        """Arm rates for one step (module docstring)."""


class ExactMethod(IkMethod):
    """Shared solve of ``gj`` and ``egj``: stack the rows, check their count and rank, solve
    min-norm, report residuals."""

    option_keys = frozenset(f.name for f in fields(ExactOptions))

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float,
                 options: ExactOptions | None = None) -> None:
        super().__init__(robot, task, dt_s)
        self.options = options or ExactOptions()
        self._builder: RowBuilder | None = None
        self._state_id = -1
        self.n_rows = task.n_ee + (task.n_torque if self.uses_torque_rows else 0)
        self.rows: CoreRows | None = None  # the last step's rows (for inspection)
        self._info_keys = ([f"track_{k}" for k in task.ee_row_names]
                           + [f"torque_{k}" for k in task.zero_torque_axes])

    def _rows(self, state: RobotState, h: np.ndarray) -> CoreRows:
        if self._builder is None or self._state_id != id(state):
            self._builder, self._state_id = RowBuilder(state, self.task), id(state)
            self._views(self._builder.rows)
        return self._builder.build(state, h)

    def compiled_step(self, state: RobotState):
        """This method's step on ``state`` for the planner's compiled whole step
        (``kernel.COMPILED.ExactStep``: the compiled rows and min-norm solve this method's
        :meth:`solve` uses), or None when the numpy reference runs, the method has more
        equality rows than the arm has DOF, or :meth:`solve` is not this class's own (a
        subclass's such as ``trolley``, or one replaced on the instance)."""
        if getattr(self.solve, "__func__", None) is not ExactMethod.solve:
            return None
        if self._builder is None or self._state_id != id(state):
            self._rows(state, np.zeros(6))
        rows = self._builder.kernel
        if rows is None or self.n_rows > self.n:
            return None
        return kernel.COMPILED.ExactStep(
            state.kernel_state, rows, self.uses_torque_rows,
            float(self.options.singular_condition), self.rate_check.inverse_limits,
            RATE_TOLERANCE, StepStatus.SOLVED.value)

    def _views(self, rows: CoreRows) -> None:
        """Workspaces of the solve and views into the builder's (persistent) rows."""
        n_ee = rows.n_ee
        self._rhs = np.zeros(rows.A.shape[0])  # [v_task - drift; b] (Eqs. 26, 29, 34)
        self._rhs_ee, self._rhs_tau = self._rhs[:n_ee], self._rhs[n_ee:]
        self._drift, self._k_free = rows.c[:n_ee], rows.c[n_ee:]
        self._res = np.zeros(rows.A.shape[0])
        self._A, self._b = ((rows.A, self._rhs) if self.uses_torque_rows
                            else (rows.A[:n_ee], self._rhs_ee))

    def _insufficient(self) -> str:
        t = self.task
        return (f"{self.name}: {self.n_rows} equality rows ({t.n_ee} EE"
                + (f" + {t.n_torque} zero-torque" if self.uses_torque_rows else "")
                + f") exceed the arm's {self.n} DOF, so the exact method cannot hold them "
                f"all; {QP_HINT}")

    def solve(self, state, h, v_task, k_arm_target):
        if self._builder is None or self._state_id != id(state):
            self._rows(state, h)
        if self._builder.kernel is not None and self.n_rows <= self.n:
            res = self._solve_compiled(state, h, v_task, k_arm_target)
            if res is not None:
                return res
        return self.solve_reference(state, h, v_task, k_arm_target)

    def _solve_compiled(self, state, h, v_task, k_arm_target) -> StepResult | None:
        """The solved step by the compiled kernel (rows, rhs, SVD min-norm, residuals, base
        rate in one call; its time is ``solve_time_s``, ``build_time_s`` 0); None when the
        step is singular or not finite (the reference then gives its status and reason)."""
        t0 = time.perf_counter()
        self.rows = self._builder.rows
        dq, base, cond, r, _ = self._builder.kernel.exact(h, state.R_B, v_task, k_arm_target,
                                                          self.uses_torque_rows)
        t1 = time.perf_counter()
        if not cond <= self.options.singular_condition:
            return None
        return self._solved(dq, base, r, cond, t1 - t0)

    def _solved(self, dq, base, r, cond: float, solve_s: float) -> StepResult | None:
        """The solved step's result from the compiled solve's dq, base rate and residuals r;
        None if a residual is not finite."""
        track, torque, info = row_residuals(r.tolist(), self.rows.n_ee, self._info_keys)
        if not math.isfinite(track + (torque if self.uses_torque_rows else 0.0)):
            return None
        return self.rate_check.mark(StepResult(
            dq=dq, base_rate=base, status=StepStatus.SOLVED, tracking_residual=track,
            torque_residual=torque, build_time_s=0.0, solve_time_s=solve_s, condition=cond,
            info=info, reason=""), self.name)

    def compiled_result(self, q, dq, base, residual, status, cond, build_s, solve_s, source,
                        iterations, track, torque, violation, ratio) -> StepResult:
        """The result of a step taken by :meth:`compiled_step` outside the planner (the
        closed-loop controller's ``kernel.COMPILED.ControlStep``), as :meth:`solve` gives it
        (:meth:`_solved`: the status solved, no limit violation, the rate ratio set)."""
        self.rows = self._builder.rows
        return StepResult(dq=dq, base_rate=base, status=StepStatus.SOLVED,
                          tracking_residual=track, torque_residual=torque, build_time_s=0.0,
                          solve_time_s=solve_s, condition=cond,
                          info=dict(zip(self._info_keys, residual.tolist())), reason="",
                          rate_ratio=ratio)

    def solve_reference(self, state, h, v_task, k_arm_target):
        """:meth:`solve` by the numpy reference."""
        t0 = time.perf_counter()
        if self._builder is None or self._state_id != id(state):
            self._rows(state, h)
        rows = self.rows = self._builder.build_reference(state, h)
        np.subtract(v_task, self._drift, out=self._rhs_ee)  # Eq. 26
        if self._rhs_tau.size:  # b of Eq. 34 (corrected); [J*; f] dq = rhs (Eq. 29)
            np.dot(rows.R_sel, k_arm_target, out=self._rhs_tau)
            np.subtract(self._rhs_tau, self._k_free, out=self._rhs_tau)
        t1 = time.perf_counter()
        if self.n_rows > self.n:
            return self._checked(rows, np.zeros(self.n), INSUFFICIENT, math.nan, t0, t1,
                                 self._insufficient())
        dq, cond = min_norm_solve(self._A, self._b)  # Eqs. 26 / 29, Eq. 8
        if cond <= self.options.singular_condition:
            return self._checked(rows, dq, StepStatus.SOLVED, cond, t0, t1, "")
        reason = (f"{self.name}: the {self._A.shape[0]} x {self.n} row matrix is singular "
                  f"(condition {cond:.3g} > method.singular_condition = "
                  f"{self.options.singular_condition:g}): the posture is singular for these "
                  f"rows; change the posture or the task rows, or use a QP method whose "
                  f"rows are soft or bounded")
        return self._checked(rows, np.zeros(self.n), StepStatus.SINGULAR, cond, t0, t1, reason)

    def _checked(self, rows: CoreRows, dq: np.ndarray, status: StepStatus, cond: float,
                 t0: float, t1: float, reason: str) -> StepResult:
        """The step's result, or ``failed`` if the rows it solved are not finite: a NaN or
        inf in the rows, the momentum or the command reaches the residual of the solved rows
        (0 * inf is NaN), so the residual is the finiteness check (no separate pass)."""
        res = self._result(rows, dq, self._rhs, status, cond, t0, t1, reason)
        bad = res.tracking_residual + (res.torque_residual if self.uses_torque_rows else 0.0)
        if math.isfinite(bad):
            return res
        return self._result(rows, np.zeros(self.n), self._rhs, StepStatus.FAILED, math.nan,
                            t0, t1, f"{self.name}: non-finite rows (the state, momentum "
                            "or command is not finite)")

    def _result(self, rows: CoreRows, dq: np.ndarray, rhs_all: np.ndarray,
                status: StepStatus, cond: float, t0: float, t1: float, reason: str
                ) -> StepResult:
        t2 = time.perf_counter()
        r = np.dot(rows.A, dq, out=self._res)
        np.subtract(r, rhs_all, out=r)
        track, torque, info = row_residuals(r.tolist(), rows.n_ee, self._info_keys)
        return self.rate_check.mark(StepResult(
            dq=dq, base_rate=rows.base_rate(dq), status=status,
            tracking_residual=track, torque_residual=torque, build_time_s=t1 - t0,
            solve_time_s=t2 - t1, condition=cond, info=info, reason=reason), self.name)


class GeneralizedJacobian(ExactMethod):
    """Generalized Jacobian with external forces (Sec. 5, Eq. 26) over any base: the EE
    rows only; the zero-torque rows are evaluated, not imposed (``torque_residual`` is the
    arm momentum the UAV will have to absorb over the step)."""

    name = "gj"


class ExtendedGeneralizedJacobian(ExactMethod):
    """Extended generalized Jacobian (Sec. 6, Eqs. 29, 34): EE rows plus zero-torque rows."""

    name = "egj"
    uses_torque_rows = True

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float,
                 options: ExactOptions | None = None) -> None:
        if not task.zero_torque_axes:
            raise ParameterError("task.zero_torque_axes", (), "at least one axis for 'egj' "
                                 "(without zero-torque rows it is 'gj')")
        super().__init__(robot, task, dt_s, options)


class Trolley(ExactMethod):
    """Generalized Jacobian of the ideal trolley (Sec. 4, Eqs. 14-18) over any base.

    The rails hold the base to a translation along world x: v_b = s x' with s (nb,) the base
    velocity of a unit world-x translation (planar base (1, 0, 0); free flyer (R_B^T e_x, 0)).
    No external force acts along x, so the x-momentum stays at its initial zero (Eq. 15):

        s^T (M_bb s x' + M_bm dq) = 0   =>   x' = a dq,  a = -s^T M_bm / (s^T M_bb s)  (Eq. 17)
        J_G = S (J_em + J_eb s a)                                                  (Eq. 16)
        dq  = J_G^+ v_task                                                          (Eq. 18)

    The momentum ``h`` and the torque target are not used (the trolley ignores z, attitude,
    gravity and the hover PID, Sec. 4); ``torque_residual`` is NaN.
    """

    name = "trolley"

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float,
                 options: ExactOptions | None = None) -> None:
        super().__init__(robot, task, dt_s, options)
        self._ee_rows = task.ee_rows
        self._s = np.zeros(self.nb)

    def _direction(self, state: RobotState) -> np.ndarray:
        s = self._s
        if self.robot.base == "free_flyer":
            s[:3] = state.R_B[0]  # root-frame components of world x (R_B^T e_x)
        else:
            s[0] = 1.0
        return s

    def solve(self, state, h, v_task, k_arm_target):
        t0 = time.perf_counter()
        s = self._direction(state)
        a = -(s @ state.M_bm) / float(s @ state.M_bb @ s)  # Eq. 17
        J_e = state.J_e[self._ee_rows]
        J_G = J_e[:, state.iv_arm] + np.outer(J_e[:, : self.nb] @ s, a)  # Eq. 16
        rhs = np.asarray(v_task, dtype=float)
        t1 = time.perf_counter()
        if not math.isfinite(float(J_G.sum()) + float(rhs.sum())):
            return self._trolley_result(np.zeros(self.n), s, a, J_G, rhs, StepStatus.FAILED,
                                        math.nan, t0, t1, "trolley: non-finite rows")
        dq, cond = min_norm_solve(J_G, rhs)  # Eq. 18 (Eq. 8 when redundant)
        if not cond <= self.options.singular_condition:
            reason = (f"trolley: the {J_G.shape[0]} x {self.n} generalized Jacobian is "
                      f"singular (condition {cond:.3g} > method.singular_condition = "
                      f"{self.options.singular_condition:g}); change the posture")
            return self._trolley_result(np.zeros(self.n), s, a, J_G, rhs,
                                        StepStatus.SINGULAR, cond, t0, t1, reason)
        return self._trolley_result(dq, s, a, J_G, rhs, StepStatus.SOLVED, cond, t0, t1, "")

    def _trolley_result(self, dq, s, a, J_G, rhs, status, cond, t0, t1, reason):
        t2 = time.perf_counter()
        r = (J_G @ dq - rhs).tolist()
        track, _, info = row_residuals(r, len(r), tuple(self._info_keys[: len(r)]))
        return self.rate_check.mark(StepResult(
            dq=dq, base_rate=s * float(a @ dq), status=status, tracking_residual=track,
            torque_residual=math.nan, build_time_s=t1 - t0, solve_time_s=t2 - t1,
            condition=cond, info=info, reason=reason), self.name)


MethodFactory = Callable[[RobotModel, TaskSpec, float, Mapping[str, Any]], IkMethod]


def exact_options(opts: Mapping[str, Any]) -> ExactOptions:
    """:class:`ExactOptions` of a scenario's ``method.options``; errors name
    ``method.options.<key>``."""
    try:
        return ExactOptions(**opts)
    except ParameterError as e:  # name the scenario's key path
        key = e.field.rsplit(".", 1)[-1]
        raise ParameterError(f"method.options.{key}", e.value, e.allowed) from e


def row_residuals(residual: list[float], n_ee: int, keys: tuple[str, ...]
                  ) -> tuple[float, float, dict[str, float]]:
    """(EE-row residual norm, torque-row residual norm or NaN, per-row ``info``) of the row
    residuals ``A dq - rhs`` (EE rows first)."""
    r_tau = residual[n_ee:]
    return (math.hypot(*residual[:n_ee]), math.hypot(*r_tau) if r_tau else math.nan,
            dict(zip(keys, residual)))


def exact_factory(cls: type[ExactMethod]) -> MethodFactory:
    """The registry factory of exact method class ``cls`` (options: :class:`ExactOptions`)."""
    def make(robot, task, dt_s, opts):
        return cls(robot, task, dt_s, exact_options(opts))
    return make
