"""3-D dynamic validation simulator: the arm motion is imposed, the base is integrated.

The independent check of every IK method (the role ADAMS plays in the paper) for any
:class:`~uamqp.robot.model.RobotModel`, planar base (nb = 3) or free flyer (nb = 6). The arm
coordinates theta(t) are imposed exactly (a C2 not-a-knot cubic spline through the samples);
the base configuration q_b (on its Lie group), the base velocity v_b (Pinocchio's coordinates;
free flyer: body-frame linear and angular velocity of the root frame) and the hover
controller's integrators int(z_B - z_0), int e_R (3) are integrated. The base rows of the
equations of motion,

    M_bb a_b = Q_b - n_b,     n_b = rnea(q, v, [0, theta''])[:nb]      (gravity in the model)
    Q_b      = J_Bb^T W,      W = thrust U1 R_B e_z at B, torque R_B tau_body,
                                  the support force F_c e_z at the EE (Eq. 36)

are solved each RK4 stage; W enters RNEA as external forces in the joint frames (RNEA returns
M a + n - J^T f_ext), so Q_b - n_b is minus the base rows of one RNEA call. Modes: ``pid``
(:class:`~uamqp.hover_pid.SpatialHover`, Eq. 1-2 in 3-D), ``free`` (no thrust, no torque),
``ideal`` (base rotation and height locked, B free in world x and y -- planar base: x only --
and nothing pushes it, Sec. 4.2).

Integration: fixed-step Runge-Kutta-Munthe-Kaas of order 4 on the base group (free flyer:
SE(3) as in Pinocchio's ``integrate``, q = q_k exp(u)); the tangent increment obeys
u' = dexp_{-u}^{-1}(v_b) = v_b + 1/2 [u, v_b] + 1/12 [u, [u, v_b]] (body velocities,
[.,.] = Pinocchio's motion cross product; two terms suffice for order 4). For the planar base
(R^2 x SO(2) about one axis, commutative) the brackets vanish and it is plain RK4.

Reaction torque (the paper's "torque disturbance"): at a recorded instant RNEA is run with the
full accelerations; the wrench that the UAV applies to each arm subtree hanging from it is
``data.f[j]``; minus their sum is the arm's wrench on the UAV, reported as its moment about B
in the body frame (tau, N m) and its force in the world frame (N). After the grasp (Sec. 7)
the load is a point mass fixed at the EE (``robot.with_payload``) and the support spring acts
at the actual EE height.

Actuators (``SimulationSettings.actuators``, docs/actuators.md; default none, the above):
with rotors the hover PID's (U1, tau_body) pass through the rotor allocation with per-rotor
saturation and the produced wrench acts at B; with servos the joints are no longer imposed:
(theta, dtheta) join the state, each joint's torque is a PD with gravity compensation toward
the spline, saturated at its effort, and every stage takes all accelerations from
``pin.aba(q, v, (0, tau), f_ext)``. The record holds the joint torques (RNEA's arm rows at
the recorded accelerations) and whether an actuator saturated.

Step: with samples every 1 ms, ``dt_s`` = 1e-3 puts every RK4 step on one cubic piece of the
spline; on the paper cases it reproduces the 1e-4 s results to <= 3e-10 (m, rad, N m) at
about ten times less cost; ``scripts/spatial_sim_speed.py`` measures both speeds on the
machine at hand.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from uamqp.errors import DivergenceError, ModelError, ParameterError, SimulationError
from uamqp.hover_pid import HoverPidParams, SpatialHover
from uamqp.payload import Payload, PayloadParams
from uamqp.robot.model import RobotModel
from uamqp.simulation.actuators import ActuatorSettings, RotorSet
from uamqp.simulation.result import SimulationResult

Desired = Callable[[np.ndarray], np.ndarray]
Controller = Callable[[int, float, np.ndarray, np.ndarray, np.ndarray], np.ndarray | None]
_LOCAL = pin.ReferenceFrame.LOCAL

SimMode = Literal["pid", "ideal", "free"]
_MODES = ("pid", "ideal", "free")
SERVO_MAX_W_DT = 1.5  # the servo's fastest pole times dt (RK4's real-axis limit is 2.78;
# the margin covers the inertia changing along the path: the poles are taken at the start)


@dataclass(frozen=True)
class SimulationSettings:
    """Validation-simulator settings.

    Attributes:
        mode: ``pid``, ``ideal`` or ``free`` (see module docstring).
        dt_s: RK4 step, s (default 1e-3 s: one step per 1 ms IK sample, aligned with the
            spline's knots, so every step integrates smooth data; on the paper cases it
            reproduces the 1e-4 s results to <= 3e-10 (m, rad, N m), tests/
            test_validation_step.py, at ~10x less cost).
    """

    mode: SimMode = "pid"
    dt_s: float = 1e-3
    actuators: ActuatorSettings | None = None

    def __post_init__(self) -> None:
        if self.mode not in _MODES:
            raise ParameterError("simulation.mode", self.mode, f"one of {list(_MODES)}")
        if not (isinstance(self.dt_s, (int, float)) and math.isfinite(self.dt_s)
                and 0 < self.dt_s <= 0.01):
            raise ParameterError("simulation.dt_s", self.dt_s, "a number in (0, 0.01] s")
        act = self.actuators
        if act is None:
            return
        if not isinstance(act, ActuatorSettings):
            raise ParameterError("validation.actuators", type(act).__name__,
                                 "an ActuatorSettings")
        if act.rotors is not None and self.mode != "pid":
            raise ParameterError("validation.actuators.rotors", self.mode,
                                 "validation.mode pid (the rotors realise the hover PID)")
        if act.servo is not None:
            if self.mode == "ideal":
                raise ParameterError("validation.actuators.servo", self.mode,
                                     "validation.mode pid or free (ideal locks the base)")
            w_dt = 2.0 * math.pi * act.servo.bandwidth_hz * self.dt_s
            if w_dt > SERVO_MAX_W_DT:
                raise ParameterError(
                    "validation.actuators.servo.bandwidth_hz", act.servo.bandwidth_hz,
                    f"at most {SERVO_MAX_W_DT / (2 * math.pi * self.dt_s):.4g} Hz with "
                    f"validation.dt_s = {self.dt_s:g} s (2 pi bandwidth dt_s <= "
                    f"{SERVO_MAX_W_DT}: explicit RK4 stays stable on the servo's poles)")


def solve3_upper(M: np.ndarray, r0: float, r1: float, r2: float) -> tuple[float, float, float]:
    """Solve the symmetric 3x3 system whose upper triangle is M[:3, :3] (Cramer, plain floats)."""
    (a, b, c), (_, d, e), (_, _, f) = M[:3, :3].tolist()
    A = d * f - e * e
    B = c * e - b * f
    C = b * e - c * d
    det = a * A + b * B + c * C
    D = a * f - c * c
    E = b * c - a * e
    F = a * d - b * b
    return ((A * r0 + B * r1 + C * r2) / det,
            (B * r0 + D * r1 + E * r2) / det,
            (C * r0 + E * r1 + F * r2) / det)


def dexpinv_se3(u: np.ndarray, xi: np.ndarray) -> list[float]:
    """u' of q = q_k exp(u) for the body twist ``xi`` (6,), to order 2 in u (RKMK4).

    u' = xi + 1/2 ad_u xi + 1/12 ad_u ad_u xi, with ad_u x = [u, x] the se(3) bracket of
    (linear, angular) twists, (w_u x v_x + v_u x w_x, w_u x w_x) = ``pin.Motion.cross``.
    """
    u0, u1, u2, u3, u4, u5 = u.tolist()
    x0, x1, x2, x3, x4, x5 = xi.tolist()

    def ad(a0, a1, a2, a3, a4, a5):
        return (u4 * a2 - u5 * a1 + u1 * a5 - u2 * a4,
                u5 * a0 - u3 * a2 + u2 * a3 - u0 * a5,
                u3 * a1 - u4 * a0 + u0 * a4 - u1 * a3,
                u4 * a5 - u5 * a4, u5 * a3 - u3 * a5, u3 * a4 - u4 * a3)

    b = ad(x0, x1, x2, x3, x4, x5)
    c = ad(*b)
    return [x0 + 0.5 * b[0] + c[0] / 12.0, x1 + 0.5 * b[1] + c[1] / 12.0,
            x2 + 0.5 * b[2] + c[2] / 12.0, x3 + 0.5 * b[3] + c[3] / 12.0,
            x4 + 0.5 * b[4] + c[4] / 12.0, x5 + 0.5 * b[5] + c[5] / 12.0]


def base_model_of(robot: RobotModel) -> pin.Model:
    """A Pinocchio model of the base joints alone (for ``pin.integrate`` on q_b)."""
    m = robot.model
    bm = pin.Model()
    for j in range(1, robot.uav_joint + 1):
        bm.addJoint(m.parents[j], m.joints[j], m.jointPlacements[j], m.names[j])
    return bm


def arm_configuration(robot: RobotModel, theta: np.ndarray) -> np.ndarray:
    """Arm part q[nq_b:] of the configuration for rows of arm coordinates (N, n) -> (N, nq_a);
    continuous joints become (cos, sin), as :meth:`RobotModel.set_arm`."""
    nqb = robot.nq - sum(j.nq for j in robot.arm)
    out = np.empty((theta.shape[0], robot.nq - nqb))
    for i, j in enumerate(robot.arm):
        c = j.idx_q - nqb
        if j.kind == "continuous":
            out[:, c] = np.cos(theta[:, i])
            out[:, c + 1] = np.sin(theta[:, i])
        else:
            out[:, c] = theta[:, i]
    return out


class _Workspace:
    """Pinocchio model, data and preallocated vectors of one model (built once per model)."""

    def __init__(self, robot: RobotModel) -> None:
        m = robot.model
        self.robot, self.model, self.data = robot, m, m.createData()
        self.nb = nb = robot.nb
        self.nqb = nqb = robot.nq - sum(j.nq for j in robot.arm)
        if (list(robot.arm_v_indices) != list(range(nb, robot.nv))
                or robot.arm[0].idx_q != nqb):
            raise ModelError("model.arm", "the arm joints must follow the base joints in "
                             "Pinocchio's order (v = (v_b, dtheta))")
        self.q = pin.neutral(m)
        self.v = np.zeros(m.nv)
        self.a = np.zeros(m.nv)
        self.fext = pin.StdVec_Force()
        for _ in range(m.njoints):
            self.fext.append(pin.Force.Zero())
        self.uav = robot.uav_joint
        self.uav_frame = robot.uav_frame
        self.B = np.array(m.frames[robot.uav_frame].placement.translation)  # B in UAV frame
        self._bxy = (float(self.B[0]), float(self.B[1]))
        self._f_uav = self.fext[self.uav]  # a reference into fext, written in place
        self.solver: _BaseSolver | None = None
        fr = m.frames[robot.ee_frame]
        self.ee_joint = fr.parentJoint
        self.tip = np.array(fr.placement.translation)
        self._tip = self.tip.tolist()
        self._f_ee = self.fext[self.ee_joint]  # a reference into fext, written in place
        self.children = [j.joint_id for j in robot.arm if m.parents[j.joint_id] == self.uav]
        self.free_flyer = robot.base == "free_flyer"

    def load(self, qb: np.ndarray, vb: np.ndarray, qa: np.ndarray, va: np.ndarray,
             aa: np.ndarray) -> None:
        """Store q = (q_b, q_a), v = (v_b, dtheta), a = (0, theta'') and run kinematics."""
        nb, nqb = self.nb, self.nqb
        self.q[:nqb] = qb
        self.q[nqb:] = qa
        self.v[:nb] = vb
        self.v[nb:] = va
        self.a[nb:] = aa
        pin.forwardKinematics(self.model, self.data, self.q, self.v)

    def uav_state(self) -> tuple[np.ndarray, float, float, list[float]]:
        """(R_B (3, 3), z_B m, world vertical speed of B m/s, body angular velocity [3] rad/s)
        from the last :meth:`load`."""
        oMB = pin.updateFramePlacement(self.model, self.data, self.uav_frame)
        R = oMB.rotation
        v0, v1, v2, w0, w1, w2 = pin.getFrameVelocity(self.model, self.data, self.uav_frame,
                                                      _LOCAL).vector.tolist()
        r0, r1, r2 = R[2].tolist()
        return R, float(oMB.translation[2]), r0 * v0 + r1 * v1 + r2 * v2, [w0, w1, w2]

    def ee_position(self) -> np.ndarray:
        """EE position (3,), m, from the last :meth:`load`."""
        return self.data.oMi[self.ee_joint].act(self.tip)

    def set_thrust(self, U1: float, tau_body: list[float]) -> None:
        """Thrust U1 along body z at B and the body torque (N, N m), as f_ext in the UAV joint
        frame (moment about the joint origin: B x U1 e_z + tau)."""
        bx, by = self._bxy
        t0, t1, t2 = tau_body
        self._f_uav.vector[:] = [0.0, 0.0, U1, by * U1 + t0, -bx * U1 + t1, t2]

    def set_wrench(self, F: list[float], tau_body: list[float]) -> None:
        """Force F (N) at B and torque (N m), body frame, as f_ext in the UAV joint frame
        (moment about the joint origin: B x F + tau)."""
        m = _cross(self.B.tolist(), F)
        self._f_uav.vector[:] = [F[0], F[1], F[2], m[0] + tau_body[0], m[1] + tau_body[1],
                                 m[2] + tau_body[2]]

    def set_contact(self, payload: Payload) -> float:
        """Support force F_c = k_S max(0, z_S - z_E) (Eq. 36) at the EE height z_E of the last
        :meth:`load`, applied along world +z at the EE as f_ext in the EE joint's frame;
        returns F_c, N."""
        oMj = self.data.oMi[self.ee_joint]
        r0, r1, r2 = oMj.rotation[2].tolist()  # R^T e_z, the world z axis in the joint frame
        t0, t1, t2 = self._tip
        fz = payload.contact_force_z(float(oMj.translation[2]) + r0 * t0 + r1 * t1 + r2 * t2)
        f0, f1, f2 = fz * r0, fz * r1, fz * r2
        self._f_ee.vector[:] = [f0, f1, f2, t1 * f2 - t2 * f1, t2 * f0 - t0 * f2,
                                t0 * f1 - t1 * f0]  # moment tip x f
        return fz

    def base_rhs(self) -> list[float]:
        """Q_b - n_b - M_bm theta'' [nb]: minus the base rows of RNEA(q, v, (0, theta''))."""
        tau = pin.rnea(self.model, self.data, self.q, self.v, self.a, self.fext)
        return [-x for x in tau[:self.nb].tolist()]

    def reaction(self, a_b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tau (3,) body, N m, about B; force (3,) world, N; joint torques (n,) N m): the
        arm's wrench on the UAV at the stored state with base acceleration ``a_b`` (RNEA
        joint wrenches, module doc) and the arm rows of that RNEA call."""
        nb = self.nb
        self.a[:nb] = a_b
        joint = pin.rnea(self.model, self.data, self.q, self.v, self.a, self.fext)[nb:].copy()
        self.a[:nb] = 0.0
        f = pin.Force.Zero()
        for j in self.children:
            f += self.data.liMi[j].act(self.data.f[j])  # UAV on subtree j, UAV frame
        F, n = -f.linear, -f.angular
        tau = n - np.array(_cross(self.B.tolist(), F.tolist()))  # moment about B
        return tau, self.data.oMi[self.uav].rotation.dot(F), joint


class _BaseSolver:
    """a_b from M_bb a_b = r, or in ``ideal`` mode v_b = T u with T^T M_bb T u' = T^T r."""

    def __init__(self, ws: _Workspace, mode: str, R0: np.ndarray) -> None:
        self.ws, self.mode = ws, mode
        nb = ws.nb
        if ws.free_flyer:
            T = np.zeros((6, 2))
            T[:3] = R0.T[:, :2]  # body linear velocity of a world x/y motion at R0
        else:
            T = np.zeros((3, 1))
            T[0, 0] = 1.0
        self.T = T
        self.nb = nb
        # T spans linear rows only, and the linear block of M_bb is m_T I for both base kinds
        # (the whole robot translates), so P = T (T^T M_bb T)^-1 T^T is constant: build once.
        M = pin.crba(ws.model, ws.data, ws.q)
        Mbb = np.triu(M[:nb, :nb]) + np.triu(M[:nb, :nb], 1).T
        self._P = (T @ np.linalg.solve(T.T @ Mbb @ T, T.T))[:3, :3].tolist()

    def solve(self, r: list[float]) -> list[float]:
        """Base acceleration [nb] for the rhs r = Q_b - n_b - M_bm theta'' (CRBA at ws.q)."""
        if self.mode == "ideal":
            return self._solve_projected(r)
        ws = self.ws
        M = pin.crba(ws.model, ws.data, ws.q)
        if ws.free_flyer:
            return _solve_composite(ws.data.Ycrb[ws.uav], r)
        return list(solve3_upper(M, *r))

    def _solve_projected(self, r: list[float]) -> list[float]:
        """a_b = T u' with (T^T M_bb T) u' = T^T r, i.e. a_b = P r (plain floats)."""
        (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = self._P
        r0, r1, r2 = r[:3]
        return [p00 * r0 + p01 * r1 + p02 * r2, p10 * r0 + p11 * r1 + p12 * r2,
                p20 * r0 + p21 * r1 + p22 * r2] + [0.0] * (self.nb - 3)

    def solve_impulse(self, d_dtheta: np.ndarray) -> list[float]:
        """Base velocity jump dv_b of an arm rate jump: M_bb dv_b = -M_bm d(dtheta)."""
        ws = self.ws
        M = pin.crba(ws.model, ws.data, ws.q)
        return self.solve((-(M[:self.nb, self.nb:] @ d_dtheta)).tolist())


def _cross(a: list[float], b: list[float]) -> list[float]:
    """a x b on plain floats (np.cross costs ~30 us per call on 3-vectors)."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _solve_composite(Y: pin.Inertia, r: list[float]) -> list[float]:
    """Solve Y (a; alpha) = (f; n) for the composite spatial inertia Y = M_bb of a free flyer
    (mass m, CoG c, inertia I_c about it; root frame): alpha = I_c^-1 (n - c x f),
    a = f / m + c x alpha (plain floats)."""
    m = Y.mass
    c = Y.lever.tolist()
    f0, f1, f2, n0, n1, n2 = r
    cf = _cross(c, [f0, f1, f2])
    alpha = solve3_upper(Y.inertia, n0 - cf[0], n1 - cf[1], n2 - cf[2])
    ca = _cross(c, alpha)
    return [f0 / m + ca[0], f1 / m + ca[1], f2 / m + ca[2], alpha[0], alpha[1], alpha[2]]


def _spline_samples(t: np.ndarray, theta: np.ndarray, dt: float, n_steps: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta, theta', theta'' (2 n_steps + 1, n) of the C2 spline through the samples at
    every half RK4 step. Not-a-knot ends (clamped end slopes give a spurious last-interval
    spike)."""
    spline = CubicSpline(t, theta, axis=0, bc_type="not-a-knot")
    th = float(t[0]) + 0.5 * dt * np.arange(2 * n_steps + 1)
    return spline(th), spline(th, 1), spline(th, 2)


class _Recorder:
    """Preallocated time series, filled at the recording instants."""

    def __init__(self, n_rec: int, n: int, nqb: int, nb: int) -> None:
        self.r = 0
        self.nb = nb
        e = np.empty
        self.vb, self.zi = e((n_rec, nb)), e((n_rec, 4))
        self.t, self.theta, self.dtheta = e(n_rec), e((n_rec, n)), e((n_rec, n))
        self.qb, self.rB, self.quat, self.rpy = (e((n_rec, nqb)), e((n_rec, 3)),
                                                 e((n_rec, 4)), e((n_rec, 3)))
        self.vB, self.wB, self.ee, self.U = e((n_rec, 3)), e((n_rec, 3)), e((n_rec, 3)), \
            e((n_rec, 4))
        self.tau, self.F, self.fc = e((n_rec, 3)), e((n_rec, 3)), e(n_rec)
        self.jt, self.sat = e((n_rec, n)), np.zeros(n_rec, dtype=bool)

    def record(self, ws: _Workspace, t: float, qb: np.ndarray, y: np.ndarray,
               theta: np.ndarray, dtheta: np.ndarray, out: tuple, sat: bool = False
               ) -> None:
        """Record the state stored in ``ws`` by the stage just evaluated at (qb, y) (``out``
        its (a_b, U1, tau_body, contact force); ``sat``: an actuator saturated there)."""
        a_b, U1, tau_body, fz = out
        tau, F, joint = ws.reaction(a_b)
        oMB = pin.updateFramePlacement(ws.model, ws.data, ws.uav_frame)
        R = oMB.rotation
        vB = pin.getFrameVelocity(ws.model, ws.data, ws.uav_frame, _LOCAL)
        r = self.r
        quat = pin.Quaternion(R).coeffs()
        if r > 0 and float(quat.dot(self.quat[r - 1])) < 0:
            quat = -quat  # keep the sign continuous
        self.t[r] = t
        self.theta[r], self.dtheta[r], self.qb[r] = theta, dtheta, qb
        self.vb[r], self.zi[r] = y[self.nb:2 * self.nb], y[2 * self.nb:2 * self.nb + 4]
        self.rB[r], self.quat[r], self.rpy[r] = oMB.translation, quat, pin.rpy.matrixToRpy(R)
        self.vB[r], self.wB[r] = R.dot(vB.linear), vB.angular
        self.ee[r] = ws.ee_position()
        self.U[r, 0] = U1
        self.U[r, 1:] = tau_body
        self.tau[r], self.F[r], self.fc[r] = tau, F, fz
        self.jt[r], self.sat[r] = joint, sat
        self.r = r + 1

    def result(self, desired: Desired | None, mode: str, dt: float,
               effort: np.ndarray | None = None, record_dt: float | None = None
               ) -> SimulationResult:
        sl = slice(0, self.r)
        ee_des = _desired_at(desired, self.t[sl])
        return SimulationResult(
            t=self.t[sl], theta=self.theta[sl], dtheta_replay=self.dtheta[sl],
            q_base=self.qb[sl], v_base=self.vb[sl], r_B=self.rB[sl], quat=self.quat[sl],
            rpy=self.rpy[sl], v_B=self.vB[sl], w_B=self.wB[sl], ee=self.ee[sl], ee_des=ee_des,
            U=self.U[sl],
            tau=self.tau[sl], reaction_force=self.F[sl], contact_force=self.fc[sl],
            pid_integral=self.zi[sl], mode=mode,
            dt_s=dt, joint_torque=self.jt[sl], actuator_saturated=self.sat[sl],
            effort_Nm=effort, record_dt_s=record_dt)


def _desired_at(desired: Desired | None, t: np.ndarray) -> np.ndarray:
    """Desired EE positions (N, 3) at ``t``; (N, 2) answers mean the x-z plane (y = 0)."""
    if desired is None:
        return np.full((t.size, 3), np.nan)
    p = np.asarray(desired(t), dtype=float)
    if p.shape == (t.size, 2):
        p = np.column_stack((p[:, 0], np.zeros(t.size), p[:, 1]))
    if p.shape != (t.size, 3):
        raise SimulationError(f"desired(t) returned shape {p.shape}, expected ({t.size}, 3)")
    return p


class ValidationSimulator:
    """Replays an arm trajectory on the full rigid-body model of any UAM (module docstring).

    Args:
        robot: the UAM (planar base or free flyer), without payload.
        settings: mode and RK4 step (``SimulationSettings``).
        hover: hover-controller gains (``pid`` mode).
        payload: the load to grasp (Sec. 7), or None.
        controller_mass_kg: the mass m_T of the hover controller's gravity feed-forward,
            kg (its model of the UAM); None: the simulated robot's own mass. With model
            mismatch it is the nominal mass, which the simulated robot need not have.
    """

    def __init__(self, robot: RobotModel, settings: SimulationSettings | None = None,
                 hover: HoverPidParams | None = None, payload: PayloadParams | None = None,
                 controller_mass_kg: float | None = None) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError("robot", type(robot).__name__, "a RobotModel")
        self.robot = robot
        self.controller_mass_kg = controller_mass_kg
        self.settings = settings or SimulationSettings()
        self.hover_params = hover or HoverPidParams()
        self.payload_params = payload
        self.nb = robot.nb
        self._free = _Workspace(robot)
        self._loaded = (_Workspace(robot.with_payload(payload.mass_kg))
                        if payload is not None else None)
        self._base_model = base_model_of(robot)
        self._payload: Payload | None = None
        self._hover: SpatialHover | None = None
        self._pid = self.settings.mode == "pid"
        self._R0T = np.eye(3)
        self._gains: tuple = ()
        self._torque = self._torque_fast
        self._z0 = 0.0
        act = self.settings.actuators or ActuatorSettings()
        self._rotors: RotorSet | None = act.rotors
        self._servo = act.servo
        self.effort_Nm = (robot.effort_Nm if act.servo is None
                          else act.servo.efforts(robot.effort_Nm))
        self._kp = self._kd = np.zeros(robot.n)
        self._sat = False
        self._na = 2 * robot.n if act.servo is not None else 0  # servo states (theta, dtheta)
        ny = 2 * self.nb + 4 + self._na
        self._k = [np.zeros(ny) for _ in range(4)]
        self._yt = np.zeros(ny)

    # -- set-up ---------------------------------------------------------------------------
    def _prepare(self, qb0: np.ndarray, theta0: np.ndarray, payload_z_grasp_m: float | None
                 ) -> float:
        """Hover reference (z_0, R_0 of B at the start), payload, solvers; returns the grasp
        time (inf without payload)."""
        rb = self.robot
        ws = self._free
        ws.load(qb0, np.zeros(self.nb), arm_configuration(rb, theta0[None])[0],
                np.zeros(rb.n), np.zeros(rb.n))
        R0, z0, _, _ = ws.uav_state()
        R0 = np.array(R0)
        self._z0 = z0
        m_ctrl = rb.total_mass_kg if self.controller_mass_kg is None else self.controller_mass_kg
        self._hover = SpatialHover(self.hover_params, m_ctrl, rb.gravity_mps2,
                                   z_ref_m=z0, R_ref=R0)
        mode = self.settings.mode
        self._pid = mode == "pid"
        self._R0T = np.ascontiguousarray(R0.T)
        self._choose_torque()
        for w in (self._free, self._loaded):
            if w is not None:
                w.solver = _BaseSolver(w, mode, R0)
        if self._servo is not None:
            self._servo_gains(ws)
        self._payload = None
        if self.payload_params is None:
            return math.inf
        if payload_z_grasp_m is None or not math.isfinite(payload_z_grasp_m):
            raise ParameterError("payload_z_grasp_m", payload_z_grasp_m,
                                 "the EE height at the grasp (m) when a payload is set")
        self._payload = Payload(self.payload_params, rb.gravity_mps2, payload_z_grasp_m)
        return self.payload_params.grasp_time_s

    def _servo_gains(self, ws: _Workspace) -> None:
        """K_P = I w^2, K_D = 2 zeta w I with I the diagonal of the floating-base arm
        inertia M_mm - M_mb M_bb^-1 M_bm at the start (docs/actuators.md)."""
        nb = self.nb
        M = pin.crba(ws.model, ws.data, ws.q)
        M = np.triu(M) + np.triu(M, 1).T
        S = M[nb:, nb:] - M[nb:, :nb] @ np.linalg.solve(M[:nb, :nb], M[:nb, nb:])
        w = 2.0 * math.pi * self._servo.bandwidth_hz
        inertia = np.diag(S).copy()
        self._kp = inertia * w * w
        self._kd = 2.0 * self._servo.damping_ratio * w * inertia
        # the coupled joints' poles: per eigenvalue l of S^-1 diag(S), s^2 + 2 zeta w l s
        # + w^2 l = 0, |s| <= w (zeta l + sqrt(max(zeta^2 l^2 - l, 0))), or w sqrt(l)
        lams = np.real(np.linalg.eigvals(np.linalg.solve(S, np.diag(inertia))))
        zeta = self._servo.damping_ratio
        fastest = max(w * max(zeta * lam + math.sqrt(max(zeta * zeta * lam * lam - lam, 0.0)),
                              math.sqrt(lam)) for lam in lams.tolist())
        dt = self.settings.dt_s
        if fastest * dt > SERVO_MAX_W_DT:
            bw = self._servo.bandwidth_hz * SERVO_MAX_W_DT / (fastest * dt)
            raise ParameterError(
                "validation.actuators.servo.bandwidth_hz", self._servo.bandwidth_hz,
                f"at most {bw:.4g} Hz for this arm with validation.dt_s = {dt:g} s (its "
                f"fastest coupled servo pole, {fastest:.4g} rad/s, times dt_s must stay <= "
                f"{SERVO_MAX_W_DT} for explicit RK4)")

    def _torque_fast(self, e: list[float], w: list[float], i: list[float]) -> list[float]:
        """SpatialHover.torque on plain floats: tau_trim - K_P e_R - K_D w_B - K_I int e_R."""
        (p0, p1, p2), (d0, d1, d2), (k0, k1, k2), (t0, t1, t2) = self._gains
        return [t0 - p0 * e[0] - d0 * w[0] - k0 * i[0], t1 - p1 * e[1] - d1 * w[1] - k1 * i[1],
                t2 - p2 * e[2] - d2 * w[2] - k2 * i[2]]

    def _torque_reference(self, e: list[float], w: list[float], i: list[float]
                          ) -> list[float]:
        return np.asarray(self._hover.torque(np.array(e), np.array(w), np.array(i)),
                          dtype=float).tolist()

    def _choose_torque(self) -> None:
        """Use the plain-float torque only if it reproduces ``SpatialHover`` (attitude error
        and torque) on test inputs; otherwise call ``SpatialHover.torque`` every stage."""
        hv = self._hover
        self._gains = (hv.kp.tolist(), hv.kd.tolist(), hv.ki.tolist(),
                       np.broadcast_to(getattr(hv, "trim", 0.0), 3).tolist())
        R = hv.R_ref @ pin.exp3(np.array([0.3, -0.2, 0.5]))
        e_fast = pin.log3(self._R0T.dot(R))
        args = (e_fast.tolist(), [0.7, -1.1, 0.4], [0.05, 0.02, -0.08])
        ok = (np.allclose(hv.attitude_error(R), e_fast, rtol=0, atol=1e-12)
              and np.allclose(self._torque_fast(*args), self._torque_reference(*args),
                              rtol=1e-12, atol=1e-12))
        self._torque = self._torque_fast if ok else self._torque_reference

    def _workspace_at(self, t: float, t_grasp: float) -> _Workspace:
        if self._loaded is not None and t >= t_grasp - 1e-12:
            return self._loaded
        return self._free

    def _base0(self, base0) -> np.ndarray:
        return self.robot.base_configuration(base0)

    # -- the state rate -------------------------------------------------------------------
    def _deriv(self, ws: _Workspace, qb: np.ndarray, y: np.ndarray, qa: np.ndarray,
               va: np.ndarray, aa: np.ndarray, out: np.ndarray) -> tuple:
        """Rate of y = (u, v_b, int(z - z_0), int e_R) at base configuration q_b (exp(u)
        applied) into ``out``; returns (a_b, U1, tau_body, contact force) (plain floats)."""
        nb = self.nb
        yl = y.tolist()
        vb = y[nb:2 * nb]
        ws.load(qb, vb, qa, va, aa)
        fz = 0.0
        if ws is self._loaded and self._payload is not None:
            fz = ws.set_contact(self._payload)  # Eq. 36 at the actual EE height
        U1, tau, rates = self._hover_wrench(ws, yl)
        a_b = ws.solver.solve(ws.base_rhs())
        kq = dexpinv_se3(y[:nb], vb) if ws.free_flyer else yl[nb:2 * nb]
        out[:] = kq + a_b + rates
        return a_b, U1, tau, fz

    def _hover_wrench(self, ws: _Workspace, yl: list[float]) -> tuple:
        """The hover PID's (U1, tau_body) at the loaded state into f_ext (through the rotors'
        allocation when set: then the produced wrench, and ``self._sat``), and the
        integrators' rates; (0, 0, 0) outside ``pid`` mode."""
        self._sat = False
        if not self._pid:
            return 0.0, _ZERO3, _ZERO4
        nb = self.nb
        R, z, vz, w = ws.uav_state()
        U1 = self._hover.thrust(z, vz, yl[2 * nb])  # Eq. 2 in 3-D
        e_R = pin.log3(self._R0T.dot(R)).tolist()  # log3(R_0^T R)
        tau = self._torque(e_R, w, yl[2 * nb + 1:2 * nb + 4])
        if self._rotors is None:
            ws.set_thrust(U1, tau)
        else:
            T, self._sat = self._rotors.allocate(U1, tau)
            F, tau_r = self._rotors.wrench(T)
            F, tau = F.tolist(), tau_r.tolist()
            ws.set_wrench(F, tau)
            U1 = F[2]
        return U1, tau, [z - self._z0] + e_R

    def _deriv_servo(self, ws: _Workspace, qb: np.ndarray, y: np.ndarray,
                     th_ref: np.ndarray, dth_ref: np.ndarray, _unused: np.ndarray,
                     out: np.ndarray) -> tuple:
        """The rate of y = (u, v_b, integrators, theta, dtheta) with the joints driven by
        the servos toward the reference (th_ref, dth_ref): tau = sat(K_P (th_ref - theta) +
        K_D (dth_ref - dtheta)), a = ABA(q, v, (0, tau), f_ext) (docs/actuators.md)."""
        nb, n = self.nb, self.robot.n
        yl = y.tolist()
        o = 2 * nb + 4
        th, dth = y[o:o + n], y[o + n:o + 2 * n]
        vb = y[nb:2 * nb]
        ws.load(qb, vb, arm_configuration(self.robot, th[None])[0], dth, np.zeros(n))
        fz = 0.0
        if ws is self._loaded and self._payload is not None:
            fz = ws.set_contact(self._payload)
        U1, tau, rates = self._hover_wrench(ws, yl)
        grav = pin.computeGeneralizedGravity(ws.model, ws.data, ws.q)[nb:]
        cmd = grav + self._kp * (th_ref - th) + self._kd * (dth_ref - dth)
        torque = np.clip(cmd, -self.effort_Nm, self.effort_Nm)
        self._sat = self._sat or bool(np.any(torque != cmd))
        full = np.zeros(ws.model.nv)
        full[nb:] = torque
        a = pin.aba(ws.model, ws.data, ws.q, ws.v, full, ws.fext)
        a_b = a[:nb].tolist()
        ws.a[nb:] = a[nb:]  # the reaction and the joint torques of a record read it
        kq = dexpinv_se3(y[:nb], vb) if ws.free_flyer else yl[nb:2 * nb]
        out[:] = kq + a_b + rates + dth.tolist() + a[nb:].tolist()
        return a_b, U1, tau, fz

    def _rk4_rest(self, ws: _Workspace, qb: np.ndarray, y: np.ndarray, dt: float,
                  mid: tuple, end: tuple) -> None:
        """Finish one RKMK4 step from k1 = f(y) (in ``self._k[0]``); updates qb, y in place."""
        k1, k2, k3, k4 = self._k
        yt, bm, nb = self._yt, self._base_model, self.nb
        deriv = self._deriv if self._servo is None else self._deriv_servo
        for k_in, k_out, c, arm in ((k1, k2, 0.5, mid), (k2, k3, 0.5, mid), (k3, k4, 1.0, end)):
            np.multiply(k_in, c * dt, out=yt)
            yt += y
            deriv(ws, pin.integrate(bm, qb, yt[:nb]), yt, *arm, k_out)
        k2 += k3
        k2 *= 2.0
        k1 += k2
        k1 += k4
        k1 *= dt / 6.0
        y += k1
        qb[:] = pin.integrate(bm, qb, y[:nb])
        y[:nb] = 0.0

    # -- open loop: replay samples ----------------------------------------------------------
    def _check_samples(self, t: np.ndarray, theta: np.ndarray) -> int:
        """Validate the samples; returns the number of RK4 steps over their span."""
        n = self.robot.n
        if t.ndim != 1 or t.size < 2:
            raise SimulationError(f"t must be a 1-D array of >= 2 times, got shape {t.shape}")
        if not np.isfinite(t).all():
            raise SimulationError("t contains NaN or inf")
        if not np.all(np.diff(t) > 0):
            k = int(np.argmin(np.diff(t)))
            raise SimulationError(f"t must be strictly increasing (t[{k}] = {t[k]!r}, "
                                  f"t[{k + 1}] = {t[k + 1]!r})")
        if theta.shape != (t.size, n):
            raise SimulationError(f"theta has shape {theta.shape}, expected ({t.size}, {n})")
        if not np.isfinite(theta).all():
            raise SimulationError("theta contains NaN or inf")
        dt = self.settings.dt_s
        span = float(t[-1] - t[0])
        n_steps = int(round(span / dt))
        if abs(n_steps * dt - span) > 1e-6 * dt:
            raise SimulationError(f"the sample span {span!r} s is not a whole multiple of the "
                                  f"simulator step dt_s = {dt:g} s")
        return n_steps

    def run(self, t: np.ndarray, theta: np.ndarray, *, desired: Desired | None = None,
            payload_z_grasp_m: float | None = None, base0: np.ndarray | None = None,
            record_every: int | None = None, progress: Callable[[float], None] | None = None
            ) -> SimulationResult:
        """Impose the arm samples (t_k, theta_k) and integrate the base.

        Args:
            t: (K,) strictly increasing sample times, s; their span a multiple of dt_s.
            theta: (K, n) arm coordinates (rad or m; continuous joints as plain angles).
            desired: maps times (N,) to desired EE positions (N, 3) (or (N, 2): x-z plane).
            payload_z_grasp_m: EE height at the grasp (sets the spring's rest height,
                Eq. 36); required when a payload is configured.
            base0: initial q_b (planar (x, z, phi); free flyer (x, y, z, qx, qy, qz, qw) of
                the root, or (x, y, z)); at rest; z_0, R_0 = B's initial height, attitude.
            record_every: record every this many steps (default: once per sample interval).
            progress: called with the completed fraction in [0, 1] now and then.
        """
        t = np.asarray(t, dtype=float)
        theta = np.asarray(theta, dtype=float)
        n_steps = self._check_samples(t, theta)
        dt = self.settings.dt_s
        if record_every is None:
            record_every = max(1, int(round(float(np.median(np.diff(t))) / dt)))
        if isinstance(record_every, bool) or not isinstance(record_every, int) \
                or record_every < 1:
            raise ParameterError("record_every", record_every, "an integer >= 1")
        t0 = float(t[0])
        TH, DTH, DDTH = _spline_samples(t, theta, dt, n_steps)
        servo = self._servo is not None
        QA = TH if servo else arm_configuration(self.robot, TH)  # servo: the reference
        deriv = self._deriv_servo if servo else self._deriv
        qb = self._base0(base0)
        t_grasp = self._prepare(qb, theta[0], payload_z_grasp_m)
        rec = _Recorder(n_steps // record_every + 1, self.robot.n, qb.size, self.nb)
        n, o = self.robot.n, 2 * self.nb + 4
        y = np.zeros(o + self._na)
        if servo:  # the joints start on the reference, at its rate
            y[o:o + n], y[o + n:] = TH[0], DTH[0]
        k1 = self._k[0]
        report = max(1, n_steps // 50)
        for i in range(n_steps + 1):
            ti = t0 + i * dt
            ws = self._workspace_at(ti, t_grasp)
            h = 2 * i
            out = deriv(ws, qb, y, QA[h], DTH[h], DDTH[h], k1)
            if i % record_every == 0:
                th_i, dth_i = (y[o:o + n], y[o + n:]) if servo else (TH[h], DTH[h])
                rec.record(ws, ti, qb, y, th_i, dth_i, out, self._sat)
            if i == n_steps:
                break
            self._rk4_rest(ws, qb, y, dt, (QA[h + 1], DTH[h + 1], DDTH[h + 1]),
                           (QA[h + 2], DTH[h + 2], DDTH[h + 2]))
            if i % 100 == 99 and not math.isfinite(float(y @ y + qb @ qb)):
                raise DivergenceError(ti + dt)
            if progress is not None and i % report == 0:
                progress(i / n_steps)
        if not math.isfinite(float(y @ y + qb @ qb)):
            raise DivergenceError(float(t[-1]))
        if progress is not None:
            progress(1.0)
        return rec.result(desired, self.settings.mode, dt, self.effort_Nm, record_every * dt)

    # -- closed loop: a controller reads the simulated state every control step --------------
    def _check_closed_loop(self, theta0: np.ndarray, duration_s: float, control_dt_s: float
                           ) -> tuple[np.ndarray, int, int]:
        """Validate the closed-loop arguments; returns (theta0 (n,), steps per control
        interval, control steps)."""
        dt = self.settings.dt_s
        if not (isinstance(control_dt_s, (int, float)) and math.isfinite(control_dt_s)
                and control_dt_s > 0):
            raise ParameterError("control_dt_s", control_dt_s, "a finite number > 0 (s)")
        sub = int(round(control_dt_s / dt))
        if sub < 1 or abs(sub * dt - control_dt_s) > 1e-9 * control_dt_s:
            raise ParameterError("control_dt_s", control_dt_s,
                                 f"a whole multiple of the simulator step {dt:g} s")
        if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s)
                and duration_s > 0):
            raise ParameterError("duration_s", duration_s, "a finite number > 0 (s)")
        n = self.robot.n
        th = np.array(theta0, dtype=float).reshape(-1)
        if th.shape != (n,) or not np.isfinite(th).all():
            raise SimulationError(f"theta0 must be {n} finite arm coordinates, got "
                                  f"{np.asarray(theta0).tolist()}")
        return th, sub, int(round(duration_s / control_dt_s))

    def _command(self, controller: Controller, ws: _Workspace, k: int, tk: float,
                 qb: np.ndarray, y: np.ndarray, th: np.ndarray, dth: np.ndarray
                 ) -> np.ndarray | None:
        """Ask the controller for the next rates and apply the servo's internal impulse
        M_bb dv_b = -M_bm d(dtheta) to the base velocity in y (ideal servos; with the servo
        model the joints keep their simulated state and the rates become its reference);
        None stops the run."""
        nb, n = self.nb, self.robot.n
        o = 2 * nb + 4
        th_a, dth_a = (y[o:o + n], y[o + n:]) if self._servo is not None else (th, dth)
        ws.load(qb, y[nb:2 * nb], arm_configuration(self.robot, th_a[None])[0], dth_a,
                np.zeros(n))
        cmd = controller(k, tk, ws.q.copy(), ws.v.copy(), dth.copy())
        if cmd is None:
            return None
        cmd = np.asarray(cmd, dtype=float).reshape(-1)
        if cmd.shape != (n,) or not np.isfinite(cmd).all():
            raise SimulationError(f"the controller returned {cmd.tolist()} at step {k}, "
                                  f"expected {n} finite arm rates")
        if self._servo is None:
            y[nb:2 * nb] += ws.solver.solve_impulse(cmd - dth)
        return cmd

    def _hold(self, rec: _Recorder, tk: float, t_grasp: float, sub: int, last: bool,
              qb: np.ndarray, y: np.ndarray, th: np.ndarray, dth: np.ndarray) -> None:
        """Record the instant tk and integrate ``sub`` steps with the arm rates held at dth
        (theta'' = 0); only the record if ``last``."""
        dt = self.settings.dt_s
        n = self.robot.n
        zeros = np.zeros(n)
        servo = self._servo is not None
        deriv = self._deriv_servo if servo else self._deriv
        o = 2 * self.nb + 4
        for s in range(sub):
            ws = self._workspace_at(tk + s * dt, t_grasp)
            rows = th + np.outer([s, s + 0.5, s + 1], dth) * dt  # servo: the reference
            if not servo:
                rows = arm_configuration(self.robot, rows)
            out = deriv(ws, qb, y, rows[0], dth, zeros, self._k[0])
            if s == 0:
                th_r, dth_r = (y[o:o + n].copy(), y[o + n:].copy()) if servo else (th, dth)
                rec.record(ws, tk, qb, y, th_r, dth_r, out, self._sat)
            if last:
                return
            self._rk4_rest(ws, qb, y, dt, (rows[1], dth, zeros), (rows[2], dth, zeros))
        if not math.isfinite(float(y @ y + qb @ qb)):
            raise DivergenceError(tk + sub * dt)

    def run_closed_loop(self, controller: Controller, theta0: np.ndarray, *, duration_s: float,
                        control_dt_s: float, desired: Desired | None = None,
                        payload_z_grasp_m: float | None = None,
                        base0: np.ndarray | None = None,
                        progress: Callable[[float], None] | None = None
                        ) -> tuple[SimulationResult, int]:
        """Run a velocity-commanding controller against the simulated UAM.

        Every ``control_dt_s`` the controller gets ``(k, t, q (nq,), v (nv,), dtheta_prev
        (n,))`` -- the full Pinocchio state -- and returns the arm rates (n,) to hold over the
        next interval, or None to stop. An ideal velocity servo makes the rate change
        instantaneous: the base velocity jumps so that the base rows of the generalised
        momentum are conserved, M_bb dv_b = -M_bm d(dtheta) (an internal impulse). With the
        servo model (``settings.actuators.servo``) there is no impulse: the commanded rates
        and their integral (theta_ref) are the servos' reference, the controller reads the
        simulated joints.

        Returns the record (one instant per control step, the instant a stopping controller
        refused included) and the control steps completed.
        """
        th, sub, n_ctrl = self._check_closed_loop(theta0, duration_s, control_dt_s)
        qb = self._base0(base0)
        t_grasp = self._prepare(qb, th, payload_z_grasp_m)
        rec = _Recorder(n_ctrl + 1, self.robot.n, qb.size, self.nb)
        o = 2 * self.nb + 4
        y = np.zeros(o + self._na)
        if self._servo is not None:  # at rest on the reference
            y[o:o + self.robot.n] = th
        dth = np.zeros(self.robot.n)
        done = 0
        report = max(1, n_ctrl // 50)
        for k in range(n_ctrl + 1):
            tk = k * control_dt_s
            if k < n_ctrl:
                cmd = self._command(controller, self._workspace_at(tk, t_grasp), k, tk, qb, y,
                                    th, dth)
                if cmd is None:  # the controller stops: record the instant it refused
                    self._hold(rec, tk, t_grasp, sub, True, qb, y, th, dth)
                    break
                dth = cmd
            self._hold(rec, tk, t_grasp, sub, k == n_ctrl, qb, y, th, dth)
            if k == n_ctrl:
                done = n_ctrl
                break
            th = th + dth * control_dt_s
            done = k + 1
            if progress is not None and k % report == 0:
                progress(k / n_ctrl)
        if progress is not None:
            progress(1.0)
        return rec.result(desired, self.settings.mode, self.settings.dt_s, self.effort_Nm,
                          control_dt_s), done

_ZERO3 = [0.0, 0.0, 0.0]
_ZERO4 = [0.0, 0.0, 0.0, 0.0]
