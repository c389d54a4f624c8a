"""A velocity-level whole-body controller over any :class:`RobotModel`, fed the measured state.

    ctrl = ClosedLoopController(robot, make_method("egj", robot, task), traj,
                                task=task, dt_s=1e-3)
    ctrl.reset()
    for k ...:
        res = ctrl.step(t, q, v, dtheta_applied)    # measured Pinocchio state in
        if not res.status.usable: break              # singular, failed, diverged
        send(res.dq)

A step whose rates are not finite or exceed a velocity limit more than 10x has status
``diverged`` (:class:`~uamqp.core.result.RateCheck`): the controller stops there, and every
later ``step`` returns ``diverged`` too (dq = 0) until ``reset()``. A step above a limit but
within 10x has status ``rate_limit_exceeded`` (the exact methods never clip).

The momentum is measured,
h = A_B v (continuous through a rate change), and the zero-torque target is integrated over
the steps, K*_k = K*_{k-1} + (tau_arm,B - v_B x L_arm)_k dt from the measured state (Eq. 33;
K*_0 measured), not reset to the measured K_arm: that value pairs the new configuration with
the previous held rate, and resetting to it lets each hold interval's momentum drift through
as a net reaction torque (docs/methods.md, "Closing the loop"). After the payload's grasp
the controller's model holds it as a point mass at the EE; only the support spring
(Eq. 36) is external.
"""

from __future__ import annotations

import math

import numpy as np

from uamqp.core.methods import IkMethod
from uamqp.core.momentum_model import arm_momentum_rate
from uamqp.core.planner import TaskCommand, Trajectory3
from uamqp.core.result import StepResult, StepStatus
from uamqp.core.tasks import TaskSpec
from uamqp.errors import ParameterError
from uamqp.payload import Payload
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState


class ClosedLoopController:
    """Measured state in, arm rates out, one control step at a time.

    Args:
        robot: the model without payload; method: a core method made for ``robot``;
        trajectory: desired EE path (3-vectors p m, v m/s, a m/s^2 at time t);
        task: the rows (default: the method's); dt_s: control period, s;
        ee_feedback_gain_per_s: K in v_task = v_d + K (p_d - p_measured) (and K log3(R_d R^T)
            for orientation rows, R_d the EE orientation at the first step), 1/s;
        payload: the load to pick, modelled as held at the EE after its grasp time.
    """

    def __init__(self, robot: RobotModel, method: IkMethod, trajectory: Trajectory3, *,
                 task: TaskSpec | None = None, dt_s: float,
                 ee_feedback_gain_per_s: float = 0.0, payload: Payload | None = None) -> None:
        if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0):
            raise ParameterError("dt_s", dt_s, "a finite number > 0 (s)")
        g = ee_feedback_gain_per_s
        if not (isinstance(g, (int, float)) and math.isfinite(g) and g >= 0):
            raise ParameterError("ee_feedback_gain_per_s", g, "a finite number >= 0 (1/s)")
        task = task or method.task
        if task != method.task:
            raise ParameterError("task", task, f"the method's own task {method.task}")
        self.robot, self.method, self.trajectory, self.task = robot, method, trajectory, task
        self.dt_s, self.gain, self.payload = float(dt_s), float(g), payload
        self._free = RobotState(robot)
        self._loaded = (RobotState(robot.with_payload(payload.params.mass_kg))
                        if payload is not None else None)
        self._command: TaskCommand | None = None
        self._target: np.ndarray | None = None
        self._vv = np.zeros(robot.nv)  # the step's velocity, arm rates replaced
        self._h = np.zeros(6)  # the measured momentum of the step
        self._dK = np.zeros(3)  # the target's increment of the step
        self.stopped: StepResult | None = None  # the diverged step that stopped the run

    def reset(self) -> None:
        """Start a new run: the zero-torque target restarts from the measured momentum and
        the held orientation from the next measured EE orientation."""
        self._target = None
        self._command = None
        self.stopped = None
        self.method.reset()

    def _measure(self, t: float, q: np.ndarray, v: np.ndarray,
                 dtheta: np.ndarray | None) -> tuple[RobotState, np.ndarray, bool]:
        held = self._loaded is not None and self.payload.attached(t)
        state = self._loaded if held else self._free
        vv = self._vv  # state.update copies it
        if np.shape(v) != vv.shape or np.shape(q) != (self.robot.nq,):
            raise ParameterError("state", (np.shape(q), np.shape(v)),
                                 f"q ({self.robot.nq},) and v ({self.robot.nv},)")
        vv[:] = v
        if dtheta is not None:
            vv[state.iv_arm] = dtheta
        state.update(q, vv)
        return state, vv, held

    def step(self, t: float, q: np.ndarray, v: np.ndarray,
             dtheta_applied: np.ndarray | None = None) -> StepResult:
        """One control step.

        Args:
            t: time on the trajectory, s; q (nq,), v (nv,): measured configuration and
                velocity (Pinocchio conventions); dtheta_applied (n,): the arm rates held
                until now (replace v's arm entries; None keeps them).

        Returns:
            the method's result; command ``res.dq`` only if ``res.status.usable``.
        """
        if self.stopped is not None:
            return self._still_stopped(t)
        state, vv, held = self._measure(t, q, v, dtheta_applied)
        h = np.dot(state.A_B, vv, out=self._h)  # measured momentum [L; K_B]
        f_ee = None
        if held:  # the spring on the held load (its weight is in the loaded model)
            f_ee = np.array([0.0, 0.0, self.payload.contact_force_z(float(state.ee[2]))])
        rate = arm_momentum_rate(state, vv, f_ee)  # Eq. 31 on the measured state
        if self._target is None:
            self._target = state.H_arm[3:] @ vv
        np.multiply(rate, self.dt_s, out=self._dK)
        np.add(self._target, self._dK, out=self._target)  # Eq. 33, integrated (docstring)
        if self._command is None:
            self._command = TaskCommand(self.task, self.trajectory, self.gain, state.R_e)
        _, v_task, _ = self._command(t, state)
        res = self.method.solve(state, h, v_task, self._target)
        if res.status.usable:
            self.method.commit(res.dq)
        elif res.status is StepStatus.DIVERGED:
            self.stopped = res
            res.info["stopped_at_s"] = float(t)
        return res

    def _still_stopped(self, t: float) -> StepResult:
        first = self.stopped
        return StepResult(dq=np.zeros(self.robot.n), base_rate=np.zeros(self.robot.nb),
                          status=StepStatus.DIVERGED,
                          reason=(f"stopped at t = {first.info['stopped_at_s']:.4g} s: "
                                  f"{first.reason} (reset() to start a new run)"),
                          info={"stopped_at_s": first.info["stopped_at_s"]})
