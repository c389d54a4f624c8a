"""The exact methods of the spatial core behind one interface and one registry by name.

    solve(state, h, v_task, k_arm_target) -> CoreStepResult

``state`` is the :class:`~uamqp.robot.state.RobotState` at q_k, ``h`` (6,) the system
momentum [L; K_B] (world, about the UAV CoG), ``v_task`` (n_ee,) the commanded EE task rows
(m/s, rad/s, world-aligned, in the task's row order) and ``k_arm_target`` (3,) the arm's
angular momentum about B that zero reaction torque requires at the end of the step (Eq. 33,
world, kg m^2/s).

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

from uamqp.core.rows import CoreRows, RowBuilder
from uamqp.core.tasks import TaskSpec
from uamqp.errors import ParameterError, SolverNotFoundError
from uamqp.ik.methods import ExactOptions
from uamqp.ik.result import StepResult, StepStatus
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState

QP_HINT = ("use a QP method whose zero-torque rows are soft (weighted) or bounded, or fewer "
           "task.position_axes / task.zero_torque_axes")


@dataclass
class CoreStepResult(StepResult):
    """A :class:`~uamqp.ik.result.StepResult` of the core: ``base_rate`` is (nb,);
    ``torque_residual`` is |f dq - b| over the selected zero-torque rows, kg m^2/s (= N m s;
    divide by dt for the mean torque, N m); ``info`` holds per-row residuals ``track_<row>``
    and ``torque_<axis>``; ``reason`` says why a step is not usable."""


def min_norm_solve(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """x = A^-1 b (square) or A^+ b (wide, min-norm, Eq. 8) by the SVD, and cond_2(A).

    Args:
        A: (m, n) with m <= n; b: (m,). Returns (x (n,), condition; inf if rank-deficient).
    """
    # LAPACK's dgesdd directly (numpy's svd wrapper costs ~3 us more at 6 x 7); numpy's
    # path if it does not converge.
    U, s, Vt, info = lapack.dgesdd(A, full_matrices=0)
    if info != 0:
        U, s, Vt = np.linalg.svd(A, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    if not math.isfinite(cond):
        return np.zeros(A.shape[1]), cond
    return Vt.T @ ((U.T @ b) / s), cond


class CoreMethod(ABC):
    """One way of computing the arm rates of a step over any :class:`RobotModel`."""

    name: str = ""
    uses_torque_rows: bool = False
    option_keys: frozenset[str] = frozenset()

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float) -> None:
        task.check_for(robot.base)
        self.robot, self.task, self.dt_s = robot, task, float(dt_s)
        self.n, self.nb = robot.n, robot.nb

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget any state kept between steps (called before a run)."""

    def commit(self, dq: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Told the arm rates actually applied over the step just taken."""

    @abstractmethod
    def solve(self, state: RobotState, h: np.ndarray, v_task: np.ndarray,
              k_arm_target: np.ndarray) -> CoreStepResult:
        """Arm rates for one step (module docstring)."""


class ExactCoreMethod(CoreMethod):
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
        return self._builder.build(state, h)

    def _insufficient(self) -> str:
        t = self.task
        return (f"{self.name}: {self.n_rows} equality rows ({t.n_ee} EE"
                + (f" + {t.n_torque} zero-torque" if self.uses_torque_rows else "")
                + f") exceed the arm's {self.n} DOF, so the exact method cannot hold them "
                f"all; {QP_HINT}")

    def solve(self, state, h, v_task, k_arm_target):
        t0 = time.perf_counter()
        rows = self.rows = self._rows(state, np.asarray(h, dtype=float))
        b_tau = rows.torque_rhs(np.asarray(k_arm_target, dtype=float))
        rhs_ee = np.asarray(v_task, dtype=float) - rows.drift  # Eq. 26
        rhs_all = np.concatenate((rhs_ee, b_tau))  # [J*; f] dq = rhs_all (Eq. 29)
        A, rhs = (rows.A, rhs_all) if self.uses_torque_rows else (rows.J, rhs_ee)
        t1 = time.perf_counter()
        if not math.isfinite(float(A.sum()) + float(rhs.sum())):
            return self._result(rows, np.zeros(self.n), rhs_all, StepStatus.FAILED, math.nan,
                                t0, t1, f"{self.name}: non-finite rows (the state, momentum "
                                "or command is not finite)")
        if self.n_rows > self.n:
            return self._result(rows, np.zeros(self.n), rhs_all,
                                StepStatus.INSUFFICIENT_DOF, math.nan, t0, t1,
                                self._insufficient())
        dq, cond = min_norm_solve(A, rhs)  # Eqs. 26 / 29, Eq. 8
        if not cond <= self.options.singular_condition:
            reason = (f"{self.name}: the {A.shape[0]} x {self.n} row matrix is singular "
                      f"(condition {cond:.3g} > method.singular_condition = "
                      f"{self.options.singular_condition:g}): the posture is singular for these "
                      f"rows; change the posture or the task rows, or use a QP method whose "
                      f"rows are soft or bounded")
            return self._result(rows, np.zeros(self.n), rhs_all, StepStatus.SINGULAR,
                                cond, t0, t1, reason)
        return self._result(rows, dq, rhs_all, StepStatus.SOLVED, cond, t0, t1, "")

    def _result(self, rows: CoreRows, dq: np.ndarray, rhs_all: np.ndarray,
                status: StepStatus, cond: float, t0: float, t1: float, reason: str
                ) -> CoreStepResult:
        t2 = time.perf_counter()
        track, torque, info = row_residuals((rows.A @ dq - rhs_all).tolist(), rows.n_ee,
                                            self._info_keys)
        return CoreStepResult(
            dq=dq, base_rate=rows.base_rate(dq), status=status,
            tracking_residual=track, torque_residual=torque, build_time_s=t1 - t0,
            solve_time_s=t2 - t1, condition=cond, info=info, reason=reason)


class CoreGeneralizedJacobian(ExactCoreMethod):
    """Generalized Jacobian with external forces (Sec. 5, Eq. 26) over any base: the EE
    rows only; the zero-torque rows are evaluated, not imposed (``torque_residual`` is the
    arm momentum the UAV will have to absorb over the step)."""

    name = "gj"


class CoreExtendedGeneralizedJacobian(ExactCoreMethod):
    """Extended generalized Jacobian (Sec. 6, Eqs. 29, 34): EE rows plus zero-torque rows."""

    name = "egj"
    uses_torque_rows = True

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float,
                 options: ExactOptions | None = None) -> None:
        if not task.zero_torque_axes:
            raise ParameterError("task.zero_torque_axes", (), "at least one axis for 'egj' "
                                 "(without zero-torque rows it is 'gj')")
        super().__init__(robot, task, dt_s, options)


CoreMethodFactory = Callable[[RobotModel, TaskSpec, float, Mapping[str, Any]], CoreMethod]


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
    r_ee, r_tau = residual[:n_ee], residual[n_ee:]
    return (math.sqrt(sum(x * x for x in r_ee)),
            math.sqrt(sum(x * x for x in r_tau)) if r_tau else math.nan,
            dict(zip(keys, residual)))


def _exact_factory(cls: type[ExactCoreMethod]) -> CoreMethodFactory:
    def make(robot, task, dt_s, opts):
        return cls(robot, task, dt_s, exact_options(opts))
    return make


CORE_METHODS: dict[str, tuple[CoreMethodFactory, frozenset[str]]] = {
    "gj": (_exact_factory(CoreGeneralizedJacobian), ExactCoreMethod.option_keys),
    "egj": (_exact_factory(CoreExtendedGeneralizedJacobian), ExactCoreMethod.option_keys),
}


def register_core_method(name: str, factory: CoreMethodFactory, option_keys: frozenset[str]
                         ) -> None:
    """Add a method (e.g. a QP) to the core registry under ``name``."""
    CORE_METHODS[name] = (factory, frozenset(option_keys))


def make_core_method(name: str, robot: RobotModel, task: TaskSpec | None = None,
                     dt_s: float = 1e-3, options: ExactOptions | Mapping[str, Any] | None = None
                     ) -> CoreMethod:
    """Instantiate a core method by name.

    Args:
        name: ``gj``, ``egj`` or a registered name; task: the rows (default all position
        axes and all three torque axes); dt_s: control step, s; options: ``ExactOptions`` or
        the scenario's ``method.options`` mapping.

    Raises:
        SolverNotFoundError: unknown name (lists the known ones).
        ParameterError: ``method.options.<key>`` the method does not take, ``ik.dt_s``,
            or a task the robot's base cannot act on.
    """
    if name not in CORE_METHODS:
        raise SolverNotFoundError(name, sorted(CORE_METHODS))
    if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0):
        raise ParameterError("ik.dt_s", dt_s, "a finite number > 0 (s)")
    factory, keys = CORE_METHODS[name]
    if isinstance(options, ExactOptions):
        opts: dict[str, Any] = {f.name: getattr(options, f.name) for f in fields(options)}
    else:
        opts = dict(options or {})
    for key, value in opts.items():
        if key not in keys:
            raise ParameterError(f"method.options.{key}", value,
                                 f"an option of {name!r}: {', '.join(sorted(keys)) or 'none'}")
    return factory(robot, task or TaskSpec(), float(dt_s), opts)
