"""The IK that aerial manipulators use today, as core methods beside ``gj`` / ``egj`` (issue 9).

Both answer the user's question "how much better is zero-torque whole-body IK than what I use
now?" in the same planner and the same validation simulator. Neither has a momentum model:
they see the UAV kinematically, so neither reports a torque residual (NaN).

* ``fixed-base``: arm-only differential IK with the UAV assumed fixed, the common practice.
  With S the task-row selection and J_em the arm columns of the world-aligned EE Jacobian,

      dq = (S J_em)^+ v_task               (Eq. 8's min-norm, on the arm alone; Eq. 26 with
                                            the base terms J_eb v_b dropped)

  and base_rate = 0: the IK believes the UAV does not move, so its open-loop plan keeps the
  base where it started, while the real UAV recoils (Eqs. 23-24) and the EE misses the path.

* ``pink``: pin-pink's QP IK (Caron et al.) on the full model, the base twist one more QP
  variable as pink models it. Per step, in pink's displacement form (Delta q = v dt),

      min  |J_EE Dq - e_EE|^2_W  +  c_b^2 |J_B Dq - e_B|^2  +  c_p^2 |Dq_arm - e_p|^2
           + damping |Dq|^2,        s.t. pink's configuration and velocity limits

  with the EE target p + S^T v_task dt (= p_d(t + dt) to first order plus the planner's
  feedback) and exp3(w_task dt) R_e when the orientation is tracked; the UAV target its pose
  at the step (pink's README ``base`` task; e_B = 0, so it penalises the base twist alone:
  the IK plans no base motion, open or closed loop); the posture target the initial
  configuration (pink's posture skips only a free-flyer joint named ``root_joint``: on the
  planar base it also covers x, z, phi). Only the arm part of v is commanded (the real base
  is not driven by IK); the base part is returned as ``base_rate``, pink's belief, which
  the open-loop plan's model integrates. ``base_cost`` = 0 drops the UAV task: pink then
  flies the base (the cheapest way to move the EE) and commands almost no arm motion.

  Costs: pink is kinematic and mass-blind; how it splits the EE motion between base and arm
  is set by c_b against c_p, not by the UAV's inertia. The EE error of one step is only
  v dt (~5e-5 m) while the posture error is a whole displacement (~0.3 rad), so the posture
  cost must be small: c_p = 1e-3 (pink's examples) costs 4.5 mm/s of tracking (3 % of the
  peak speed) on the 7-DOF line, c_p = 1e-4 about 0.03 %. Whatever c_p, the posture task decides the
  null-space motion (dead-beat back toward the initial posture), not the min-norm rule.

Both register with the core registry through :func:`register_baselines`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, fields
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin

from uamqp.core.methods import (
    ExactOptions,
    IkMethod,
    exact_options,
    min_norm_solve,
)
from uamqp.core.result import StepResult, StepStatus
from uamqp.core.tasks import TaskSpec
from uamqp.errors import ModelError, ParameterError, SolverNotFoundError
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState

PEERS_HINT = 'pink (pin-pink) is not installed: pip install "uamqp-ik[peers]"'
_UNBOUNDED = float(np.finfo(float).max)  # Pinocchio's "no limit"; pink skips >= 1e20


def _result(dq: np.ndarray, base_rate: np.ndarray, status: StepStatus,
            residual: np.ndarray, keys: list[str], cond: float, t0: float, t1: float,
            reason: str) -> StepResult:
    """A :class:`StepResult` without torque rows (torque_residual NaN)."""
    r = residual.tolist()
    return StepResult(
        dq=dq, base_rate=base_rate, status=status,
        tracking_residual=math.sqrt(sum(x * x for x in r)), torque_residual=math.nan,
        build_time_s=t1 - t0, solve_time_s=time.perf_counter() - t1, condition=cond,
        info=dict(zip(keys, r)), reason=reason)


# -- fixed-base -----------------------------------------------------------------------------
class FixedBaseIK(IkMethod):
    """Arm-only differential IK, the UAV assumed fixed: dq = (S J_em)^+ v_task (module
    docstring). ``tracking_residual`` is |S J_em dq - v_task| in this fixed-base model
    (m/s, rad/s); ``condition`` is cond_2(S J_em); status ``singular`` above
    ``options.singular_condition``, ``insufficient_dof`` with more EE rows than arm DOF."""

    name = "fixed-base"
    option_keys = frozenset(f.name for f in fields(ExactOptions))

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float,
                 options: ExactOptions | None = None) -> None:
        super().__init__(robot, task, dt_s)
        self.options = options or ExactOptions()
        self._rows = task.ee_rows
        self._keys = [f"track_{k}" for k in task.ee_row_names]

    def solve(self, state: RobotState, h: np.ndarray, v_task: np.ndarray,
              k_arm_target: np.ndarray) -> StepResult:
        """Arm rates (n,) for the task rows ``v_task`` (n_ee,); ``h`` and ``k_arm_target``
        are ignored (no momentum model)."""
        t0 = time.perf_counter()
        J = state.J_em[self._rows]  # S J_em (n_ee, n), the arm's own EE Jacobian rows
        v = np.asarray(v_task, dtype=float)
        t1 = time.perf_counter()
        zero = np.zeros(self.n)
        if not math.isfinite(float(J.sum()) + float(v.sum())):
            return self._out(zero, J, v, StepStatus.FAILED, math.nan, t0, t1,
                             f"{self.name}: non-finite rows (the state or command is not "
                             "finite)")
        if J.shape[0] > self.n:
            return self._out(zero, J, v, StepStatus.INSUFFICIENT_DOF, math.nan, t0, t1,
                             f"{self.name}: {J.shape[0]} EE rows exceed the arm's {self.n} "
                             "DOF, so the arm alone cannot track them; use fewer "
                             "task.position_axes or task.orientation = false")
        dq, cond = min_norm_solve(J, v)  # Eq. 8 on the arm's columns
        if not cond <= self.options.singular_condition:
            return self._out(zero, J, v, StepStatus.SINGULAR, cond, t0, t1,
                             f"{self.name}: the {J.shape[0]} x {self.n} arm Jacobian is "
                             f"singular (condition {cond:.3g} > method.singular_condition = "
                             f"{self.options.singular_condition:g}): the arm is at a singular "
                             "posture for these rows; change the posture or the task rows")
        return self._out(dq, J, v, StepStatus.SOLVED, cond, t0, t1, "")

    def _out(self, dq: np.ndarray, J: np.ndarray, v: np.ndarray, status: StepStatus,
             cond: float, t0: float, t1: float, reason: str) -> StepResult:
        return self.rate_check.mark(_result(dq, np.zeros(self.nb), status, J @ dq - v,
                                            self._keys, cond, t0, t1, reason), self.name)


def fixed_base_factory(robot: RobotModel, task: TaskSpec, dt_s: float,
                        opts: Mapping[str, Any]) -> FixedBaseIK:
    return FixedBaseIK(robot, task, dt_s, exact_options(opts))


# -- pink -----------------------------------------------------------------------------------
def default_pink_solver() -> str:
    """``daqp`` if qpsolvers can reach it, else ``proxqp`` (the dense QP methods' backends)."""
    import qpsolvers

    return "daqp" if "daqp" in qpsolvers.available_solvers else "proxqp"


def _cost(key: str, value: Any, positive: bool = False) -> float:
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
          and math.isfinite(value) and (value > 0 if positive else value >= 0))
    if not ok:
        raise ParameterError(f"method.options.{key}", value,
                             f"a finite number {'> 0' if positive else '>= 0'}")
    return float(value)


@dataclass(frozen=True)
class PinkOptions:
    """Options of the ``pink`` baseline (all costs in pink's units, [cost] per m or rad).

    Attributes:
        solver: qpsolvers name of pink's QP backend; "" picks :func:`default_pink_solver`
            (compare with the QP method of the same backend).
        position_cost: EE FrameTask position cost, [cost]/m (> 0).
        orientation_cost: EE orientation cost, [cost]/rad, used only if ``task.orientation``.
        posture_cost: PostureTask cost on the arm joints, [cost]/rad (a regulariser).
        base_cost: cost of the FrameTask holding the UAV at its pose of the step, [cost]/m
            and [cost]/rad; 0 leaves the base twist penalised only by ``damping``.
        damping: pink's Tikhonov damping on every velocity, [cost]^2/[tangent] (> 0).
        joint_limits: pink's configuration and velocity limits from the arm's limits.

    Raises:
        ParameterError: naming ``method.options.<key>``.
    """

    solver: str = ""
    position_cost: float = 1.0
    orientation_cost: float = 1.0
    posture_cost: float = 1e-4
    base_cost: float = 1.0
    damping: float = 1e-12
    joint_limits: bool = True

    def __post_init__(self) -> None:
        import qpsolvers

        solver = self.solver or default_pink_solver()
        if solver not in qpsolvers.available_solvers:
            raise ParameterError("method.options.solver", self.solver,
                                 "a QP solver installed for qpsolvers: "
                                 + ", ".join(sorted(qpsolvers.available_solvers)))
        object.__setattr__(self, "solver", solver)
        for key in ("orientation_cost", "posture_cost", "base_cost"):
            object.__setattr__(self, key, _cost(key, getattr(self, key)))
        for key in ("position_cost", "damping"):
            object.__setattr__(self, key, _cost(key, getattr(self, key), positive=True))
        if not isinstance(self.joint_limits, bool):
            raise ParameterError("method.options.joint_limits", self.joint_limits,
                                 "true or false")


def pink_model(robot: RobotModel, bounded: bool = True) -> pin.Model:
    """A copy of the robot's Pinocchio model for pink (pink stores its limits on it).

    bounded: arm position limits (revolute, prismatic) and speed limits from ``robot.arm``
    (scenario overrides included); the base and continuous joints unbounded. Otherwise every
    limit is lifted (pink then adds no inequality and its limit check always passes).
    """
    m = robot.model.copy()
    lo = np.full(robot.nq, -_UNBOUNDED)
    hi = np.full(robot.nq, _UNBOUNDED)
    vmax = np.full(robot.nv, _UNBOUNDED)
    for j in robot.arm if bounded else ():
        if j.kind != "continuous":
            lo[j.idx_q], hi[j.idx_q] = j.q_min, j.q_max
        vmax[j.idx_v] = j.dq_max if math.isfinite(j.dq_max) else _UNBOUNDED
    m.lowerPositionLimit, m.upperPositionLimit, m.velocityLimit = lo, hi, vmax
    return m


def _frame_name(model: pin.Model, index: int, field: str) -> str:
    name = model.frames[index].name
    if model.getFrameId(name) != index:
        raise ModelError(field, f"frame name {name!r} is not unique; pink addresses frames "
                         "by name")
    return name


class PinkIK(IkMethod):
    """pin-pink's QP IK on the full model (module docstring), built once: one
    ``pink.Configuration`` on a copy of the model, the EE ``FrameTask``, the ``PostureTask``
    and the UAV ``FrameTask``; each step updates the configuration and the EE and UAV
    targets.

    ``tracking_residual`` is |S J_e v - v_task| with pink's whole velocity v (base included):
    the tracking in pink's own model (m/s, rad/s). ``condition`` is NaN (a QP)."""

    name = "pink"
    option_keys = frozenset(f.name for f in fields(PinkOptions))

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float, options: PinkOptions,
                 pink: ModuleType) -> None:
        super().__init__(robot, task, dt_s)
        self.options = o = options
        self._pink = pink
        model = pink_model(robot, bounded=o.joint_limits)
        self.configuration = pink.Configuration(model, model.createData(), pin.neutral(model))
        self.ee_task = pink.FrameTask(
            _frame_name(model, robot.ee_frame, "model.ee_frame"),
            position_cost=o.position_cost,
            orientation_cost=o.orientation_cost if task.orientation else 0.0)
        self.tasks: list = [self.ee_task]
        self.posture_task = pink.PostureTask(cost=o.posture_cost) if o.posture_cost else None
        self.base_task = (pink.FrameTask(_frame_name(model, robot.uav_frame, "model.uav_frame"),
                                         position_cost=o.base_cost, orientation_cost=o.base_cost)
                          if o.base_cost else None)
        self.tasks += [t for t in (self.posture_task, self.base_task) if t is not None]
        self._pos = task.position_rows
        self._npos = len(self._pos)
        self._rows = task.ee_rows
        self._keys = [f"track_{k}" for k in task.ee_row_names]
        self._arm = robot.arm_v_indices
        self._targets_set = False

    def reset(self) -> None:
        """The next step takes the posture target from its configuration."""
        self._targets_set = False

    def _ee_target(self, state: RobotState, v_task: np.ndarray) -> pin.SE3:
        """p + S^T v_pos dt (unselected axes held at p) and exp3(w dt) R_e (orientation
        tracked) or R_e: the EE pose one step ahead, world frame."""
        p = state.ee.copy()
        p[self._pos] += v_task[: self._npos] * self.dt_s
        R = state.R_e
        if self.task.orientation:
            R = pin.exp3(v_task[self._npos:] * self.dt_s) @ R
        return pin.SE3(R, p)

    def solve(self, state: RobotState, h: np.ndarray, v_task: np.ndarray,
              k_arm_target: np.ndarray) -> StepResult:
        """Arm rates (n,) and pink's base rate (nb,) for the task rows ``v_task``; ``h`` and
        ``k_arm_target`` are ignored (pink has no momentum model)."""
        t0 = time.perf_counter()
        v_task = np.asarray(v_task, dtype=float)
        if not math.isfinite(float(state.q.sum()) + float(v_task.sum())):
            return self._out(state, np.zeros(self.robot.nv), v_task, StepStatus.FAILED, t0,
                             time.perf_counter(), f"{self.name}: non-finite state or command")
        conf = self.configuration
        conf.update(state.q)
        if not self._targets_set and self.posture_task is not None:
            self.posture_task.set_target(conf.q)
        self._targets_set = True
        if self.base_task is not None:
            self.base_task.set_target_from_configuration(conf)  # hold the UAV: e_B = 0
        self.ee_task.set_target(self._ee_target(state, v_task))
        t1 = time.perf_counter()
        o = self.options
        try:
            v = self._pink.solve_ik(conf, self.tasks, self.dt_s, solver=o.solver,
                                    damping=o.damping)
        except self._pink.PinkError as e:  # pink's own failures (no QP solution, limits)
            return self._out(state, np.full(self.robot.nv, math.nan), v_task,
                             StepStatus.FAILED, t0, t1,
                             f"{self.name}: {type(e).__name__}: {e} (solver {o.solver!r})")
        if not np.isfinite(v).all():
            return self._out(state, v, v_task, StepStatus.FAILED, t0, t1,
                             f"{self.name}: solver {o.solver!r} returned a non-finite velocity")
        return self._out(state, v, v_task, StepStatus.OPTIMAL, t0, t1, "")

    def _out(self, state: RobotState, v: np.ndarray, v_task: np.ndarray, status: StepStatus,
             t0: float, t1: float, reason: str) -> StepResult:
        usable = status is StepStatus.OPTIMAL
        dq = v[self._arm].copy() if usable else np.zeros(self.n)
        base = v[: self.nb].copy() if usable else np.zeros(self.nb)
        resid = (state.J_e[self._rows] @ v - v_task if usable
                 else np.full(self.task.n_ee, math.nan))
        return self.rate_check.mark(_result(dq, base, status, resid, self._keys, math.nan,
                                            t0, t1, reason), self.name)


def _import_pink() -> ModuleType:
    """The ``pink`` package, or :class:`SolverNotFoundError` with the install hint."""
    try:
        import pink
    except ImportError as e:  # the optional 'peers' extra is absent
        raise SolverNotFoundError(PinkIK.name, [], f"{PEERS_HINT} ({e})") from None
    return pink


def pink_factory(robot: RobotModel, task: TaskSpec, dt_s: float,
                  opts: Mapping[str, Any]) -> PinkIK:
    pink = _import_pink()
    return PinkIK(robot, task, dt_s, PinkOptions(**opts), pink)


__all__ = ["PEERS_HINT", "FixedBaseIK", "PinkIK", "PinkOptions", "default_pink_solver",
           "fixed_base_factory", "pink_factory", "pink_model"]
