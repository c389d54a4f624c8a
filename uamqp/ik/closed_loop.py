"""A velocity-level whole-body controller for a robot with state estimation.

Feed it the measured state each control step; it returns the joint rates to command:

    ctrl = ClosedLoopController(uam, make_method("egj", uam, 1e-3), trajectory, dt_s=1e-3)
    ctrl.reset()
    for k ...:
        result = ctrl.step(t, base_pose, base_rate, q_arm, dq_arm_applied)
        send(result.dq)                       # if result.status.usable

The momentum comes from the measured velocities (h = H v, continuous through a rate change)
and the zero-torque target is integrated over the steps (Eq. 33 on the measured state,
docs/methods.md, "Closing the loop").
"""

from __future__ import annotations

import numpy as np

from uamqp.errors import ParameterError
from uamqp.ik.methods import IkMethod
from uamqp.ik.result import StepResult
from uamqp.model.builder import UamModel, build_uam_model
from uamqp.model.configuration import UamConfiguration
from uamqp.payload import Payload
from uamqp.trajectories.base import Trajectory


class ClosedLoopController:
    """Measured state in, joint rates out, one control step at a time.

    Args:
        uam: the robot model (without payload).
        method: any registered method (exact or QP), see :func:`uamqp.methods.make_method`.
        trajectory: desired EE path (m, m/s, m/s^2 at time t).
        dt_s: control period, s.
        ee_feedback_gain_per_s: K in v_e = v_d + K (p_d - p_measured), 1/s.
        payload: the load to pick (Sec. 7); after its grasp time the controller models it as
            held at the EE, so only the support spring (Eq. 36) is external.
    """

    def __init__(self, uam: UamModel, method: IkMethod, trajectory: Trajectory, *,
                 dt_s: float, ee_feedback_gain_per_s: float = 0.0,
                 payload: Payload | None = None) -> None:
        if not (np.isfinite(dt_s) and dt_s > 0):
            raise ParameterError("dt_s", dt_s, "a finite number > 0 (s)")
        if not (np.isfinite(ee_feedback_gain_per_s) and ee_feedback_gain_per_s >= 0):
            raise ParameterError("ee_feedback_gain_per_s", ee_feedback_gain_per_s,
                                 "a finite number >= 0 (1/s)")
        self.uam = uam
        self.method = method
        self.trajectory = trajectory
        self.dt_s = float(dt_s)
        self.gain = float(ee_feedback_gain_per_s)
        self.payload = payload
        self._cfg_free = UamConfiguration(uam)
        self._cfg_loaded = (UamConfiguration(build_uam_model(uam.params,
                                                             payload_kg=payload.params.mass_kg))
                            if payload is not None else None)
        self._q = np.zeros(uam.nv)
        self._v = np.zeros(uam.nv)
        self._target: float | None = None

    def reset(self) -> None:
        """Start a new run (the zero-torque target restarts from the measured momentum)."""
        self._target = None
        self.method.reset()

    def step(self, t: float, base_pose: np.ndarray, base_rate: np.ndarray, q_arm: np.ndarray,
             dq_arm: np.ndarray) -> StepResult:
        """One control step.

        Args:
            t: time on the trajectory, s.
            base_pose: measured UAV (x m, z m, phi rad); base_rate: its rates.
            q_arm: measured joint angles, rad; dq_arm: joint rates applied until now, rad/s.

        Returns:
            the method's :class:`StepResult`; command ``result.dq`` only if
            ``result.status.usable``.
        """
        qf, vf = self._q, self._v
        qf[:3] = base_pose
        qf[3:] = q_arm
        vf[:3] = base_rate
        vf[3:] = dq_arm
        held = self._cfg_loaded is not None and self.payload.attached(t)
        cfg = self._cfg_loaded if held else self._cfg_free
        cfg.update(qf, vf)
        h = cfg.momentum()  # measured momentum, continuous through the rate change
        s = self.trajectory.sample(t)
        # Eq. 33 on the measured state: the arm's momentum must grow by its gravity and load
        # moments over the step (holding it constant would make the UAV carry the arm's
        # gravity moment during every hold interval).
        l_arm = cfg.H_arm[:2] @ vf
        tau_B = cfg.arm_gravity_moment  # includes a held load's weight
        if held:
            tau_B += (cfg.ee[0] - qf[0]) * self.payload.contact_force_z(cfg.ee[1])
        rate = tau_B - (vf[0] * l_arm[1] - vf[1] * l_arm[0])
        # Integrated, not reset to the measurement: the measured K_man(t_k^-) pairs the new
        # configuration with the old held rate, and resetting to it lets each hold interval's
        # momentum drift through as a net reaction torque.
        base = float(cfg.H_arm[2] @ vf) if self._target is None else self._target
        self._target = base + rate * self.dt_s
        v_cmd = s.v + self.gain * (s.p - cfg.ee) if self.gain else s.v
        res = self.method.solve(cfg, h, v_cmd, self._target)
        if res.status.usable:
            self.method.commit(res.dq)
        return res
