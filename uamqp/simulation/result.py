"""The record of one 3-D validation-simulator run (:class:`ValidationSimulator`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class SimulationResult:
    """Time series of :class:`~uamqp.simulation.validation.ValidationSimulator` (SI units).

    Shapes: N recorded instants, n arm DOF, nq_b base configuration size (3 planar, 7 free
    flyer). World frame z up; "body" is the UAV frame at its CoG B (root-frame axes).

    Attributes:
        t: (N,) s.
        theta: (N, n) imposed arm coordinates (rad or m).
        dtheta_replay: (N, n) their rates as replayed (the spline's slopes, or the held
            command in closed loop), rad/s or m/s.
        q_base: (N, nq_b) base configuration (planar (x, z, phi); free flyer root position
            and quaternion xyzw); v_base: (N, nb) base velocity in Pinocchio's coordinates
            (free flyer: root-frame linear and angular velocity), so that (q, v) rebuild.
        r_B: (N, 3) UAV CoG position, m; quat: (N, 4) UAV orientation, xyzw (sign kept
            continuous); rpy: (N, 3) roll, pitch, yaw (``pin.rpy.matrixToRpy``), rad.
        v_B: (N, 3) velocity of B, world, m/s; w_B: (N, 3) UAV angular velocity, body, rad/s.
        ee, ee_des: (N, 3) simulated and desired EE position, m (ee_des NaN if none given).
        U: (N, 4) U1 thrust (N) along body z; U2, U3, U4 body torques about x, y, z (N m).
        tau: (N, 3) moment about B of the wrench the arm applies to the UAV, body frame, N m.
        reaction_force: (N, 3) force the arm applies to the UAV, world, N.
        contact_force: (N,) support spring force on the load (Eq. 36), N, along world +z.
        pid_integral: (N, 4) the hover controller's integrator states, int (z_B - z_0) dt
            (m s) and int e_R dt (rad s, body); zero outside ``pid`` mode.
        mode: ``pid``, ``ideal`` or ``free``; dt_s: integration step, s.
        joint_torque: (N, n) joint torques, N m (N for prismatic joints): the arm rows of
            RNEA at the recorded state and accelerations (with servos: the servo torques);
            None if not recorded.
        actuator_saturated: (N,) bool, a servo or rotor saturated at that instant.
        effort_Nm: (n,) the joints' effort limits (inf: none); record_dt_s: time between
            recorded instants, s (None: not uniform or unknown).
    """

    t: np.ndarray
    theta: np.ndarray
    dtheta_replay: np.ndarray
    q_base: np.ndarray
    v_base: np.ndarray
    r_B: np.ndarray
    quat: np.ndarray
    rpy: np.ndarray
    v_B: np.ndarray
    w_B: np.ndarray
    ee: np.ndarray
    ee_des: np.ndarray
    U: np.ndarray
    tau: np.ndarray
    reaction_force: np.ndarray
    contact_force: np.ndarray
    pid_integral: np.ndarray
    mode: str
    dt_s: float
    joint_torque: np.ndarray | None = None
    actuator_saturated: np.ndarray | None = None
    effort_Nm: np.ndarray | None = None
    record_dt_s: float | None = None

    @property
    def ee_error(self) -> np.ndarray:
        """(N,) 2-norm of simulated minus desired EE position, m (NaN without a desired path)."""
        return np.linalg.norm(self.ee - self.ee_des, axis=1)

    @property
    def tau_norm(self) -> np.ndarray:
        """(N,) norm of the reaction torque, N m."""
        return np.linalg.norm(self.tau, axis=1)

    def rotations(self) -> np.ndarray:
        """(N, 3, 3) UAV orientations R_B (body to world) from ``quat``."""
        return np.array([pin.Quaternion(np.asarray(c, dtype=float)).normalized().matrix()
                         for c in self.quat])

    def attitude_change(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tilt, yaw, angle), each (N,) rad, relative to the first instant.

        tilt: angle between the body z axis and its initial direction; yaw: wrapped change of
        the rpy yaw; angle: rotation angle |log3(R_0^T R)|.
        """
        R = self.rotations()
        R0 = R[0]
        z0 = R0[:, 2]
        tilt = np.empty(len(R))
        angle = np.empty(len(R))
        for k, Rk in enumerate(R):
            zk = Rk[:, 2]
            tilt[k] = math.atan2(float(np.linalg.norm(np.cross(z0, zk))), float(z0 @ zk))
            angle[k] = float(np.linalg.norm(pin.log3(R0.T @ Rk)))
        dyaw = self.rpy[:, 2] - self.rpy[0, 2]
        yaw = np.abs((dyaw + np.pi) % (2 * np.pi) - np.pi)
        return tilt, yaw, angle

    def metrics(self) -> dict[str, float]:
        """The maxima the paper reports (over the whole run), in 3-D; B's motion from its
        start, the largest reaction-torque norm and its largest components."""
        d = self.r_B - self.r_B[0]
        tilt, yaw, angle = self.attitude_change()
        err = (float(np.nanmax(self.ee_error)) if np.isfinite(self.ee_des).all()
               else float("nan"))
        absd = np.abs(d)
        abst = np.abs(self.tau)
        return {
            "max_ee_error_m": err,
            "max_base_dx_m": float(absd[:, 0].max()),
            "max_base_dy_m": float(absd[:, 1].max()),
            "max_base_dz_m": float(absd[:, 2].max()),
            "max_base_tilt_rad": float(tilt.max()),
            "max_base_yaw_rad": float(yaw.max()),
            "max_base_phi_rad": float(angle.max()),
            "max_reaction_torque_Nm": float(self.tau_norm.max()),
            "max_reaction_torque_x_Nm": float(abst[:, 0].max()),
            "max_reaction_torque_y_Nm": float(abst[:, 1].max()),
            "max_reaction_torque_z_Nm": float(abst[:, 2].max()),
            "final_base_dx_m": float(d[-1, 0]),
            "final_base_dy_m": float(d[-1, 1]),
            **self.actuator_metrics(),
        }

    def actuator_metrics(self) -> dict[str, float]:
        """``max_joint_torque_ratio`` (max over joints and time of |tau_j| / effort_j; 0
        without a finite effort), ``max_reaction_torque_rate_Nm_s`` (the largest
        |tau(k+1) - tau(k)| / record_dt over recorded instants and body axes),
        ``actuator_saturation_s`` (recorded instants with a saturated actuator times
        record_dt); NaN where the record lacks what a figure needs."""
        nan = float("nan")
        out = {"max_joint_torque_ratio": nan, "max_reaction_torque_rate_Nm_s": nan,
               "actuator_saturation_s": nan}
        jt, e = self.joint_torque, self.effort_Nm
        if jt is not None and e is not None and jt.size:
            fin = np.isfinite(e)
            out["max_joint_torque_ratio"] = (float(np.max(np.abs(jt[:, fin]) / e[fin]))
                                             if fin.any() else 0.0)
        dt = self.record_dt_s
        if dt is not None and dt > 0:
            if len(self.tau) > 1:
                out["max_reaction_torque_rate_Nm_s"] = float(
                    np.abs(np.diff(self.tau, axis=0)).max() / dt)
            if self.actuator_saturated is not None:
                out["actuator_saturation_s"] = float(np.count_nonzero(
                    self.actuator_saturated) * dt)
        return out
