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

With the compiled kernel, a method with a compiled step (gj, egj, the QPs without limit
objects) runs each step as one kernel call (``ControlStep``: the state, the momentum, Eq. 31,
the target, v_task and the method's step), without orientation rows and before a grasp;
a step it does not plainly take is the Python step's (docs/compiled-step.md).
"""

from __future__ import annotations

import math

import numpy as np

from uamqp import kernel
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
        self._vv = np.zeros(robot.nv)  # the step's velocity, arm rates replaced
        self._h = np.zeros(6)  # the measured momentum of the step
        self._dK = np.zeros(3)  # the target's increment of the step
        self._target = np.zeros(3)  # the zero-torque target K* (set at the first step)
        self._has_target = False
        self.stopped: StepResult | None = None  # the diverged step that stopped the run
        self._fast = self._compiled()

    def _compiled(self):
        """The compiled control step (``kernel.COMPILED.ControlStep``) of this method on the
        unloaded state, or None: the numpy reference, orientation rows, or a method without a
        compiled step (:meth:`IkMethod.compiled_step`). It takes every step it plainly can
        before the grasp; the Python step takes the others (tests/test_fast_control.py pins
        the two)."""
        if kernel.COMPILED is None or self.task.orientation:
            return None
        state = self._free
        step = self.method.compiled_step(state)
        if step is None:
            return None
        data, rb = state.data, self.robot
        return kernel.COMPILED.ControlStep(
            state.kernel_state, step, self.dt_s, self.gain,
            [int(i) for i in self.task.position_rows], [int(i) for i in state.iv_arm],
            data.oMf[rb.uav_frame].rotation, data.oMf[rb.ee_frame].translation, rb.nq)

    def reset(self) -> None:
        """Start a new run: the zero-torque target restarts from the measured momentum and
        the held orientation from the next measured EE orientation."""
        self._has_target = False
        self._command = None
        self.stopped = None
        self.method.reset()

    def _check_shapes(self, q, v) -> None:
        if np.shape(v) != self._vv.shape or np.shape(q) != (self.robot.nq,):
            raise ParameterError("state", (np.shape(q), np.shape(v)),
                                 f"q ({self.robot.nq},) and v ({self.robot.nv},)")

    def _measure(self, t: float, q: np.ndarray, v: np.ndarray,
                 dtheta: np.ndarray | None) -> tuple[RobotState, np.ndarray, bool]:
        held = self._loaded is not None and self.payload.attached(t)
        state = self._loaded if held else self._free
        vv = self._vv  # state.update copies it
        self._check_shapes(q, v)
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
        if self._fast is not None and not (self._loaded is not None and self.payload.attached(t)):
            res = self._fast_step(t, q, v, dtheta_applied)
            if res is not None:
                return res
        state, vv, held = self._measure(t, q, v, dtheta_applied)
        h = np.dot(state.A_B, vv, out=self._h)  # measured momentum [L; K_B]
        f_ee = None
        if held:  # the spring on the held load (its weight is in the loaded model)
            f_ee = np.array([0.0, 0.0, self.payload.contact_force_z(float(state.ee[2]))])
        rate = arm_momentum_rate(state, vv, f_ee)  # Eq. 31 on the measured state
        if not self._has_target:
            np.dot(state.H_arm[3:], vv, out=self._target)
            self._has_target = True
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

    def _fast_step(self, t: float, q, v, dtheta) -> StepResult | None:
        """:meth:`step` by the compiled control step, or None where it does not plainly take
        the step (nothing changed then: the Python step takes it)."""
        q, v = _f64(q), _f64(v)
        self._check_shapes(q, v)
        if dtheta is not None:
            dtheta = _f64(dtheta)
            if dtheta.shape != (self.robot.n,):
                return None  # the Python step says what is wrong with it
        s = self.trajectory.sample(t)
        state = self._free
        got = self._fast.run(q, v, dtheta, _f64(s.p), _f64(s.v), self._target,
                             self._has_target, state.compute_kinematics,
                             state.uav_joint_jacobian)
        if got is None:
            return None
        self._has_target = True
        res = self.method.compiled_result(q, *got)
        self.method.commit(res.dq)
        return res

    def _still_stopped(self, t: float) -> StepResult:
        first = self.stopped
        return StepResult(dq=np.zeros(self.robot.n), base_rate=np.zeros(self.robot.nb),
                          status=StepStatus.DIVERGED,
                          reason=(f"stopped at t = {first.info['stopped_at_s']:.4g} s: "
                                  f"{first.reason} (reset() to start a new run)"),
                          info={"stopped_at_s": first.info["stopped_at_s"]})


def _f64(x) -> np.ndarray:
    """``x`` as a float64 array the kernel can view (a copy only if it is not one already,
    or is read-only)."""
    a = np.asarray(x, dtype=float)
    return a if a.flags.writeable else a.copy()
