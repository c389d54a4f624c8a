"""Dynamic validation simulator: imposes a joint trajectory, integrates the floating base.

Independent of every IK method's internal model: the arm motion q(t) is imposed exactly (a C2
not-a-knot cubic spline through the samples), and the base (x, z, phi) plus the hover-PID
integrators are integrated with fixed-step RK4 from Pinocchio's rigid-body algorithms (CRBA
for the mass matrix, RNEA for everything else). The base rows of the equations of motion,

    M_bb a_b + M_bm q''(t) + n_b(q, v) = Q_b,                 Q_b = (-U1 sin phi, U1 cos phi, U2)
                                                                      + J_e,b^T F_contact,

are solved for a_b each stage. Modes: ``pid`` (Eq. 1 with the Eq. 2 controller), ``ideal``
(z and phi locked, Sec. 4.2: only x is free and nothing pushes it), ``free`` (no thrust,
no torque: with g = 0 the system is free-floating).

After the grasp (Sec. 7) the load is a point mass fixed at the EE (a second Pinocchio model)
and the support spring (Eq. 36) acts at the actual EE height.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from uamqp.errors import DivergenceError, ParameterError, SimulationError
from uamqp.hover_pid import HoverPid, HoverPidParams
from uamqp.model.builder import UamModel, build_uam_model
from uamqp.model.params import UamParams
from uamqp.payload import Payload, PayloadParams
from uamqp.simulation.result import SimulationResult

SimMode = Literal["pid", "ideal", "free"]
_MODES = ("pid", "ideal", "free")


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

    def __post_init__(self) -> None:
        if self.mode not in _MODES:
            raise ParameterError("simulation.mode", self.mode, f"one of {list(_MODES)}")
        if not (isinstance(self.dt_s, (int, float)) and math.isfinite(self.dt_s)
                and 0 < self.dt_s <= 0.01):
            raise ParameterError("simulation.dt_s", self.dt_s, "a number in (0, 0.01] s")


class _Dynamics:
    """Base accelerations of one Pinocchio model with the arm motion imposed."""

    def __init__(self, uam: UamModel) -> None:
        self.uam = uam
        self.model = uam.model
        self.data = uam.model.createData()
        self.nv = uam.model.nv
        self.last = uam.arm_joints[-1]
        self.first = uam.arm_joints[0]
        self.tip = uam.model.frames[uam.ee_frame].placement
        self.q = np.zeros(self.nv)
        self.v = np.zeros(self.nv)
        self.a = np.zeros(self.nv)
        self.fext = pin.StdVec_Force()
        for _ in range(self.model.njoints):
            self.fext.append(pin.Force.Zero())

    def forward_kinematics(self) -> None:
        """Joint placements of the stored q (RNEA and CRBA do not update ``data.oMi``)."""
        pin.forwardKinematics(self.model, self.data, self.q)

    def ee_position(self) -> tuple[float, float]:
        """EE (x, z) from the joint placements of the last :meth:`forward_kinematics`."""
        t = self.data.oMi[self.last].act(self.tip.translation)
        return float(t[0]), float(t[2])

    def bias(self, y: np.ndarray, qm: np.ndarray, dqm: np.ndarray, ddqm: np.ndarray
             ) -> np.ndarray:
        """RNEA with a_b = 0: returns M_bm q'' + n_b (and runs forward kinematics)."""
        q, v, a = self.q, self.v, self.a
        q[:3] = y[:3]
        q[3:] = qm
        v[:3] = y[3:6]
        v[3:] = dqm
        a[:3] = 0.0
        a[3:] = ddqm
        return pin.rnea(self.model, self.data, q, v, a)

    def mass_base(self) -> np.ndarray:
        """Upper triangle of M (its base block is what the solve needs)."""
        return pin.crba(self.model, self.data, self.q)

    def reaction(self, a_b: tuple[float, float, float], contact_fz: float
                 ) -> tuple[float, float, float]:
        """(tau_reaction, R_x, R_z): wrench the arm applies to the UAV, moment about its CoG.

        Uses the state stored by the last :meth:`bias` call and the base acceleration a_b.
        """
        self.a[0], self.a[1], self.a[2] = a_b
        self.forward_kinematics()
        if contact_fz != 0.0:
            # Spring force (0, Fz) at the EE, as a spatial force in the last joint's frame.
            ex, ez = self.ee_position()
            f_world = pin.Force(np.array([0.0, 0.0, contact_fz]),
                                np.cross([ex, 0.0, ez], [0.0, 0.0, contact_fz]))
            self.fext[self.last] = self.data.oMi[self.last].actInv(f_world)
            pin.rnea(self.model, self.data, self.q, self.v, self.a, self.fext)
            self.fext[self.last] = pin.Force.Zero()
        else:
            pin.rnea(self.model, self.data, self.q, self.v, self.a)
        # data.f[j1]: wrench the UAV applies to the arm subtree, in joint-1 frame.
        f = self.data.oMi[self.first].act(self.data.f[self.first])
        F = -f.linear
        n0 = -f.angular
        # Moment about the UAV CoG: n_B = n_O - r_B x F; planar (phi sense) = -(n_B)_y.
        xb, zb = self.q[0], self.q[1]
        n_By = n0[1] - (zb * F[0] - xb * F[2])
        return -float(n_By), float(F[0]), float(F[2])


def _solve3_upper(M: np.ndarray, r0: float, r1: float, r2: float) -> tuple[float, float, float]:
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


class _Recorder:
    """Preallocated time series, filled at the recording instants."""

    def __init__(self, n_rec: int, n: int) -> None:
        self.r = 0
        self.t = np.empty(n_rec)
        self.base = np.empty((n_rec, 3))
        self.rate = np.empty((n_rec, 3))
        self.ee = np.empty((n_rec, 2))
        self.u = np.empty((n_rec, 2))
        self.tau = np.empty(n_rec)
        self.R = np.empty((n_rec, 2))
        self.fc = np.empty(n_rec)
        self.q = np.empty((n_rec, n))
        self.dq = np.empty((n_rec, n))

    def record(self, dyn: _Dynamics, t: float, y: np.ndarray, qm: np.ndarray, dqm: np.ndarray,
               acc: tuple[float, float, float, float, float, float]) -> None:
        ax, az, ap, U1, U2, fz = acc
        tau, Rx, Rz = dyn.reaction((ax, az, ap), fz)
        r = self.r
        self.t[r] = t
        self.base[r] = y[:3]
        self.rate[r] = y[3:6]
        self.ee[r] = dyn.ee_position()
        self.u[r] = U1, U2
        self.tau[r] = tau
        self.R[r] = Rx, Rz
        self.fc[r] = fz
        self.q[r] = qm
        self.dq[r] = dqm
        self.r = r + 1

    def result(self, desired: Callable[[np.ndarray], np.ndarray] | None, mode: str, dt: float
               ) -> SimulationResult:
        sl = slice(0, self.r)
        ee_des = (np.asarray(desired(self.t[sl]), dtype=float) if desired is not None
                  else np.full((self.r, 2), np.nan))
        return SimulationResult(
            t=self.t[sl], q=self.q[sl], dq=self.dq[sl], base=self.base[sl],
            base_rate=self.rate[sl], ee=self.ee[sl], ee_des=ee_des, U1=self.u[sl, 0],
            U2=self.u[sl, 1], tau_reaction=self.tau[sl], reaction_force=self.R[sl],
            contact_force=self.fc[sl], mode=mode, dt_s=dt)


class ValidationSimulator:
    """Replays a joint trajectory on the full rigid-body model of a UAM.

    Args:
        params: the UAM (any number of links).
        settings: mode and step.
        hover: hover-PID gains (``pid`` mode).
        payload: load parameters, or None for no load (Sec. 7).
        controller_mass_kg: the mass m_T of the hover PID's gravity feed-forward m_T g, kg
            (the controller's model of the UAM); None: the simulated UAM's own mass. With
            model mismatch it is the nominal mass, which the simulated robot need not have.
    """

    def __init__(self, params: UamParams, settings: SimulationSettings | None = None,
                 hover: HoverPidParams | None = None, payload: PayloadParams | None = None,
                 controller_mass_kg: float | None = None) -> None:
        self.params = params
        self.controller_mass_kg = controller_mass_kg
        self.settings = settings or SimulationSettings()
        self.hover_params = hover or HoverPidParams()
        self.payload_params = payload
        self._free = _Dynamics(build_uam_model(params))
        self._loaded = (_Dynamics(build_uam_model(params, payload_kg=payload.mass_kg))
                        if payload is not None else None)
        self._payload: Payload | None = None
        self._pid: HoverPid | None = None

    # -- shared machinery -------------------------------------------------------------------
    def _prepare(self, payload_z_grasp_m: float | None, z_ref: float) -> float:
        """Set up PID and payload for a run; returns the grasp time (inf if no payload)."""
        self._payload = None
        t_grasp = math.inf
        if self.payload_params is not None:
            if payload_z_grasp_m is None:
                raise ParameterError("payload_z_grasp_m", None,
                                     "the EE height at the grasp when a payload is set")
            self._payload = Payload(self.payload_params, self.params.gravity_mps2,
                                    payload_z_grasp_m)
            t_grasp = self.payload_params.grasp_time_s
        m_ctrl = self.controller_mass_kg
        self._pid = HoverPid(self.hover_params, self.params.total_mass_kg if m_ctrl is None
                             else m_ctrl,
                             self.params.gravity_mps2, z_ref_m=z_ref)
        return t_grasp

    def _dynamics_at(self, t: float, t_grasp: float) -> _Dynamics:
        if self._loaded is not None and t >= t_grasp - 1e-12:
            return self._loaded
        return self._free

    def _deriv(self, dyn: _Dynamics, y: np.ndarray, qm: np.ndarray, dqm: np.ndarray,
               ddqm: np.ndarray, out: np.ndarray
               ) -> tuple[float, float, float, float, float, float]:
        """State rate into ``out``; returns (a_x, a_z, a_phi, U1, U2, contact force)."""
        mode = self.settings.mode
        pid = self._pid
        b0, b1, b2 = dyn.bias(y, qm, dqm, ddqm)[:3].tolist()
        y0, y1, y2, y3, y4, y5, y6, y7 = y.tolist()  # plain floats: same arithmetic, faster
        fz = 0.0
        qb0 = qb1 = qb2 = 0.0
        if dyn is not self._free and self._payload is not None:
            dyn.forward_kinematics()
            ex, ez = dyn.ee_position()
            fz = self._payload.contact_force_z(ez)  # Eq. 36 at the actual EE height
            qb1 = fz
            qb2 = (ex - y0) * fz  # cross2(ee - r_B, (0, fz))
        U1 = U2 = 0.0
        if mode == "pid":
            U1 = pid.thrust(y1, y4, y6)
            U2 = pid.torque(y2, y5, y7)
            qb0 -= U1 * math.sin(y2)  # Eq. 1
            qb1 += U1 * math.cos(y2)
            qb2 += U2
        M = dyn.mass_base()
        if mode == "ideal":
            ax, az, ap = (qb0 - b0) / M[0, 0], 0.0, 0.0
        else:
            ax, az, ap = _solve3_upper(M, qb0 - b0, qb1 - b1, qb2 - b2)
        if mode == "pid":
            out[:] = (y3, y4, y5, ax, az, ap, y1 - pid.z_ref_m, y2)
        else:
            out[:] = (y3, y4, y5, ax, az, ap, 0.0, 0.0)
        return ax, az, ap, U1, U2, fz

    # -- open loop: replay samples ----------------------------------------------------------
    def run(self, t: np.ndarray, q: np.ndarray, *,
            desired: Callable[[np.ndarray], np.ndarray] | None = None,
            payload_z_grasp_m: float | None = None, base0: tuple[float, float, float] = (
                0.0, 0.0, 0.0), record_every: int | None = None,
            progress: Callable[[float], None] | None = None) -> SimulationResult:
        """Impose the joint samples (t_k, q_k) and integrate the base.

        Args:
            t: (K,) strictly increasing sample times, s.
            q: (K, n) joint angles, rad.
            desired: maps times (N,) to desired EE positions (N, 2), for the EE error.
            payload_z_grasp_m: height at which the load is grasped (sets the spring's rest
                height, Eq. 36); required when a payload is configured.
            base0: initial UAV pose (x, z, phi); it starts at rest and z_ref = base0[1].
            record_every: record every this many RK4 steps (default: one per sample interval).
            progress: called with the completed fraction in [0, 1] now and then.
        """
        t = np.asarray(t, dtype=float)
        q = np.asarray(q, dtype=float)
        n = self.params.n_joints
        if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
            raise SimulationError("t must be a 1-D strictly increasing array of >= 2 times")
        if q.shape != (t.size, n):
            raise SimulationError(f"q has shape {q.shape}, expected ({t.size}, {n})")
        if not (np.isfinite(t).all() and np.isfinite(q).all()):
            raise SimulationError("joint trajectory contains NaN or inf")
        dt = self.settings.dt_s
        t0, t1 = float(t[0]), float(t[-1])
        n_steps = int(round((t1 - t0) / dt))
        if record_every is None:
            record_every = max(1, int(round(float(np.median(np.diff(t))) / dt)))
        # Not-a-knot ends: clamping the end slopes to the IK's last rate makes a spurious
        # acceleration spike in the last interval (seen as a reaction-torque spike).
        spline = CubicSpline(t, q, axis=0, bc_type="not-a-knot")
        th = t0 + 0.5 * dt * np.arange(2 * n_steps + 1)
        Q, DQ, DDQ = spline(th), spline(th, 1), spline(th, 2)
        t_grasp = self._prepare(payload_z_grasp_m, base0[1])

        rec = _Recorder(n_steps // record_every + 1, n)
        y = np.zeros(8)
        y[0], y[1], y[2] = base0
        k1, k2, k3, k4 = (np.zeros(8) for _ in range(4))
        yt = np.zeros(8)
        report = max(1, n_steps // 50)
        deriv = self._deriv
        for i in range(n_steps + 1):
            ti = t0 + i * dt
            dyn = self._dynamics_at(ti, t_grasp)
            h = 2 * i
            acc = deriv(dyn, y, Q[h], DQ[h], DDQ[h], k1)
            if i % record_every == 0:
                rec.record(dyn, ti, y, Q[h], DQ[h], acc)
            if i == n_steps:
                break
            _rk4_rest(deriv, dyn, y, yt, k1, k2, k3, k4, dt,
                      (Q[h + 1], DQ[h + 1], DDQ[h + 1]), (Q[h + 2], DQ[h + 2], DDQ[h + 2]))
            if not np.isfinite(y).all():
                raise DivergenceError(ti)
            if progress is not None and i % report == 0:
                progress(i / n_steps)
        if progress is not None:
            progress(1.0)
        return rec.result(desired, self.settings.mode, dt)

    # -- closed loop: a controller reads the simulated state every control step --------------
    def run_closed_loop(self, controller: Callable[[int, float, np.ndarray, np.ndarray,
                                                    np.ndarray], np.ndarray | None],
                        q0: np.ndarray, *, duration_s: float, control_dt_s: float,
                        desired: Callable[[np.ndarray], np.ndarray] | None = None,
                        payload_z_grasp_m: float | None = None,
                        base0: tuple[float, float, float] = (0.0, 0.0, 0.0),
                        progress: Callable[[float], None] | None = None
                        ) -> tuple[SimulationResult, int]:
        """Run a velocity-commanding controller against the simulated UAM.

        Every ``control_dt_s`` the controller gets ``(k, t, y, q_m, dq_m_prev)`` with the
        measured base state y = (x, z, phi, x', z', phi', int_z, int_phi) and returns the joint
        rates to hold over the next interval (or None to stop: the state reached is recorded
        with the rate held until then, so the record is never empty). An ideal velocity servo
        makes the rate change instantaneous: the base velocity jumps so that the base rows of the
        generalised momentum are conserved, M_bb dv_b = -M_bm d(q_m') (an internal impulse).

        Returns the record and the number of control steps completed.
        """
        dt = self.settings.dt_s
        sub = int(round(control_dt_s / dt))
        if sub < 1 or abs(sub * dt - control_dt_s) > 1e-9 * control_dt_s:
            raise ParameterError("ik.dt_s", control_dt_s,
                                 f"a whole multiple of the simulator step {dt:g} s")
        n_ctrl = int(round(duration_s / control_dt_s))
        n = self.params.n_joints
        t_grasp = self._prepare(payload_z_grasp_m, base0[1])
        rec = _Recorder(n_ctrl + 1, n)
        y = np.zeros(8)
        y[0], y[1], y[2] = base0
        qm = np.array(q0, dtype=float)
        dqm = np.zeros(n)
        zeros = np.zeros(n)
        k1, k2, k3, k4 = (np.zeros(8) for _ in range(4))
        yt = np.zeros(8)
        deriv = self._deriv
        done = 0
        report = max(1, n_ctrl // 50)
        for k in range(n_ctrl + 1):
            tk = k * control_dt_s
            dyn = self._dynamics_at(tk, t_grasp)
            cmd = controller(k, tk, y.copy(), qm.copy(), dqm.copy()) if k < n_ctrl else dqm
            if cmd is None:  # stopped: record the state reached, the last rate held
                rec.record(dyn, tk, y, qm, dqm, deriv(dyn, y, qm, dqm, zeros, k1))
                break
            cmd = np.asarray(cmd, dtype=float)
            # Impulsive rate change of an ideal velocity servo: conserve base momentum rows.
            dyn.bias(y, qm, dqm, zeros)
            M = dyn.mass_base()
            d = cmd - dqm
            Mbm = np.triu(M)[:3, 3:]
            r0, r1, r2 = -(Mbm @ d)
            if self.settings.mode == "ideal":
                y[3] += r0 / M[0, 0]
            else:
                dv = _solve3_upper(M, r0, r1, r2)
                y[3] += dv[0]
                y[4] += dv[1]
                y[5] += dv[2]
            dqm = cmd
            for s in range(sub):
                ts = tk + s * dt
                dyn = self._dynamics_at(ts, t_grasp)
                acc = deriv(dyn, y, qm + dqm * (s * dt), dqm, zeros, k1)
                if s == 0:
                    rec.record(dyn, tk, y, qm, dqm, acc)
                if k == n_ctrl:
                    break
                _rk4_rest(deriv, dyn, y, yt, k1, k2, k3, k4, dt,
                          (qm + dqm * ((s + 0.5) * dt), dqm, zeros),
                          (qm + dqm * ((s + 1) * dt), dqm, zeros))
            if k == n_ctrl:
                done = n_ctrl
                break
            qm = qm + dqm * control_dt_s
            if not np.isfinite(y).all():
                raise DivergenceError(tk)
            done = k + 1
            if progress is not None and k % report == 0:
                progress(k / n_ctrl)
        if progress is not None:
            progress(1.0)
        return rec.result(desired, self.settings.mode, dt), done


def _rk4_rest(deriv, dyn, y, yt, k1, k2, k3, k4, dt, mid, end) -> None:
    """Finish one RK4 step from k1 = f(y) already evaluated; updates y in place."""
    np.multiply(k1, 0.5 * dt, out=yt)
    yt += y
    deriv(dyn, yt, *mid, k2)
    np.multiply(k2, 0.5 * dt, out=yt)
    yt += y
    deriv(dyn, yt, *mid, k3)
    np.multiply(k3, dt, out=yt)
    yt += y
    deriv(dyn, yt, *end, k4)
    k2 += k3
    k2 *= 2.0
    k1 += k2
    k1 += k4
    k1 *= dt / 6.0
    y += k1
