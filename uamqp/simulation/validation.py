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

from uamqp.errors import ParameterError, SimulationError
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
        dt_s: RK4 step, s (default 1e-4 s, ten steps per 1 ms IK sample).
    """

    mode: SimMode = "pid"
    dt_s: float = 1e-4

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
        q[0], q[1], q[2] = y[0], y[1], y[2]
        q[3:] = qm
        v[0], v[1], v[2] = y[3], y[4], y[5]
        v[3:] = dqm
        a[0] = a[1] = a[2] = 0.0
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
    a, b, c = M[0, 0], M[0, 1], M[0, 2]
    d, e = M[1, 1], M[1, 2]
    f = M[2, 2]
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


class ValidationSimulator:
    """Replays a joint trajectory on the full rigid-body model of a UAM.

    Args:
        params: the UAM (any number of links).
        settings: mode and step.
        hover: hover-PID gains (``pid`` mode).
        payload: load parameters, or None for no load (Sec. 7).
    """

    def __init__(self, params: UamParams, settings: SimulationSettings | None = None,
                 hover: HoverPidParams | None = None, payload: PayloadParams | None = None
                 ) -> None:
        self.params = params
        self.settings = settings or SimulationSettings()
        self.hover_params = hover or HoverPidParams()
        self.payload_params = payload
        self._free = _Dynamics(build_uam_model(params))
        self._loaded = (_Dynamics(build_uam_model(params, payload_kg=payload.mass_kg))
                        if payload is not None else None)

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

        payload = None
        t_grasp = math.inf
        if self.payload_params is not None:
            if payload_z_grasp_m is None:
                raise ParameterError("payload_z_grasp_m", None,
                                     "the EE height at the grasp when a payload is set")
            payload = Payload(self.payload_params, self.params.gravity_mps2, payload_z_grasp_m)
            t_grasp = self.payload_params.grasp_time_s

        mode = self.settings.mode
        m_T = self.params.total_mass_kg
        pid = HoverPid(self.hover_params, m_T, self.params.gravity_mps2, z_ref_m=base0[1])
        use_pid = mode == "pid"

        def deriv(dyn: _Dynamics, y: np.ndarray, h: int, out: np.ndarray
                  ) -> tuple[float, float, float, float, float, float]:
            b = dyn.bias(y, Q[h], DQ[h], DDQ[h])
            fz = 0.0
            qb0 = qb1 = qb2 = 0.0
            if dyn is not self._free and payload is not None:
                dyn.forward_kinematics()
                ex, ez = dyn.ee_position()
                fz = payload.contact_force_z(ez)
                qb1 = fz
                qb2 = (ex - y[0]) * fz  # cross2(ee - r_B, (0, fz))
            U1 = U2 = 0.0
            if use_pid:
                U1 = pid.thrust(y[1], y[4], y[6])
                U2 = pid.torque(y[2], y[5], y[7])
                s, c = math.sin(y[2]), math.cos(y[2])
                qb0 -= U1 * s
                qb1 += U1 * c
                qb2 += U2
            if mode == "ideal":
                M = dyn.mass_base()
                ax, az, ap = (qb0 - b[0]) / M[0, 0], 0.0, 0.0
            else:
                M = dyn.mass_base()
                ax, az, ap = _solve3_upper(M, qb0 - b[0], qb1 - b[1], qb2 - b[2])
            out[0], out[1], out[2] = y[3], y[4], y[5]
            out[3], out[4], out[5] = ax, az, ap
            if use_pid:
                out[6], out[7] = y[1] - pid.z_ref_m, y[2]
            else:
                out[6] = out[7] = 0.0
            return ax, az, ap, U1, U2, fz

        n_rec = n_steps // record_every + 1
        rec_t = np.empty(n_rec)
        rec_base = np.empty((n_rec, 3))
        rec_rate = np.empty((n_rec, 3))
        rec_ee = np.empty((n_rec, 2))
        rec_u = np.empty((n_rec, 2))
        rec_tau = np.empty(n_rec)
        rec_R = np.empty((n_rec, 2))
        rec_fc = np.empty(n_rec)
        rec_q = np.empty((n_rec, n))
        rec_dq = np.empty((n_rec, n))

        y = np.zeros(8)
        y[0], y[1], y[2] = base0
        k1, k2, k3, k4 = (np.zeros(8) for _ in range(4))
        yt = np.zeros(8)
        r = 0
        report = max(1, n_steps // 50)
        for i in range(n_steps + 1):
            ti = t0 + i * dt
            dyn = self._loaded if (self._loaded is not None and ti >= t_grasp - 1e-12) \
                else self._free
            h = 2 * i
            ax, az, ap, U1, U2, fz = deriv(dyn, y, h, k1)
            if i % record_every == 0:
                tau, Rx, Rz = dyn.reaction((ax, az, ap), fz)
                ex, ez = dyn.ee_position()
                rec_t[r] = ti
                rec_base[r] = y[:3]
                rec_rate[r] = y[3:6]
                rec_ee[r] = ex, ez
                rec_u[r] = U1, U2
                rec_tau[r] = tau
                rec_R[r] = Rx, Rz
                rec_fc[r] = fz
                rec_q[r] = Q[h]
                rec_dq[r] = DQ[h]
                r += 1
            if i == n_steps:
                break
            np.multiply(k1, 0.5 * dt, out=yt)
            yt += y
            deriv(dyn, yt, h + 1, k2)
            np.multiply(k2, 0.5 * dt, out=yt)
            yt += y
            deriv(dyn, yt, h + 1, k3)
            np.multiply(k3, dt, out=yt)
            yt += y
            deriv(dyn, yt, h + 2, k4)
            k2 += k3
            k2 *= 2.0
            k1 += k2
            k1 += k4
            k1 *= dt / 6.0
            y += k1
            if not np.isfinite(y).all():
                raise SimulationError(f"the base state diverged at t = {ti:.4f} s")
            if progress is not None and i % report == 0:
                progress(i / n_steps)
        if progress is not None:
            progress(1.0)
        sl = slice(0, r)
        ee_des = (np.asarray(desired(rec_t[sl]), dtype=float) if desired is not None
                  else np.full((r, 2), np.nan))
        return SimulationResult(
            t=rec_t[sl], q=rec_q[sl], dq=rec_dq[sl], base=rec_base[sl], base_rate=rec_rate[sl],
            ee=rec_ee[sl], ee_des=ee_des, U1=rec_u[sl, 0], U2=rec_u[sl, 1],
            tau_reaction=rec_tau[sl], reaction_force=rec_R[sl], contact_force=rec_fc[sl],
            mode=mode, dt_s=dt)
