"""Open-loop IK over a whole trajectory with the controller's own momentum model (Sec. 5.1).

The paper's IK runs open loop: it integrates its own model of the UAM at the velocity level.
State X = (q, h, int_z, int_phi, K_arm): configuration q = (x, z, phi, q_m), system momentum
h = [L_x, L_z, K_B] (K about the UAV CoG), PID integrators and the arm's angular momentum
about the UAV CoG that zero reaction torque calls for. Its rate at (X, t):

    q_m' = method(cfg(q), h, v_e, K_arm)            # Eq. 26 (gj) or Eqs. 29/34 (egj)
    q_b' = H_b^-1 (h - H_m q_m')                    # Eqs. 23-24
    L'   = (-U1 sin phi, U1 cos phi) - (0, m_T g) + F_load                       # Eq. 27
    K_B' = U2 + (r_G - r_B) x (0, -m_T g) + (r_E - r_B) x F_load - v_B x L       # Eq. 28
    K_arm(next) = K_man + (tau_B - v_B x L_man) dt, tau_B = arm weight + load moments  # Eq. 33

(Eqs. 27-28 print +m_T g: with z up gravity is -m_T g, docs/methods.md.) The default
integrator is explicit Euler with dt = 1 ms and no feedback, which reproduces the paper;
``heun`` (second order) and an EE-error feedback gain remove the open-loop drift.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from uamqp.errors import ParameterError
from uamqp.hover_pid import HoverPid, HoverPidParams
from uamqp.ik.methods import IkMethod
from uamqp.ik.result import StepResult, StepStatus
from uamqp.model.builder import UamModel
from uamqp.model.configuration import UamConfiguration
from uamqp.payload import Payload
from uamqp.trajectories.base import Trajectory

Integrator = Literal["euler", "heun"]


@dataclass(frozen=True)
class PlanOptions:
    """How the open-loop IK integrates its internal model.

    Attributes:
        dt_s: control step, s (paper: 1e-3 s).
        integrator: ``euler`` (paper) or ``heun`` (second order, two solves per step).
        ee_feedback_gain_per_s: K in v_e = v_d + K (p_d - p_model), 1/s (0 = paper).
    """

    dt_s: float = 1e-3
    integrator: Integrator = "euler"
    ee_feedback_gain_per_s: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.dt_s, (int, float)) and math.isfinite(self.dt_s)
                and 0 < self.dt_s <= 0.1):
            raise ParameterError("ik.dt_s", self.dt_s, "a number in (0, 0.1] s")
        if self.integrator not in ("euler", "heun"):
            raise ParameterError("ik.integrator", self.integrator, "'euler' or 'heun'")
        g = self.ee_feedback_gain_per_s
        if not (isinstance(g, (int, float)) and math.isfinite(g) and 0 <= g <= 0.5 / self.dt_s):
            raise ParameterError("ik.ee_feedback_gain_per_s", g,
                                 f"a number in [0, {0.5 / self.dt_s:g}] 1/s (0.5/dt)")


@dataclass(frozen=True)
class IkPlan:
    """Joint trajectory and per-step record of an open-loop IK run.

    Attributes:
        t: (K,) s; q: (K, 3 + n) the internal model's configuration; dq: (K, n) rad/s,
            dq[k] the rate applied over [t_k, t_k+1] (the last row repeats the one before).
        momentum: (K, 3) internal [L_x, L_z, K_B].
        ee_model: (K, 2) the model's EE; ee_des: (K, 2) desired EE.
        status: (K,) StepStatus values (str); tracking_residual, torque_residual,
            condition, solve_time_s, build_time_s: (K,) per step.
        steps_completed: number of steps before the run ended; ``final_status`` says why.
        ik_time_s: wall-clock time of the whole IK loop, s.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    momentum: np.ndarray
    ee_model: np.ndarray
    ee_des: np.ndarray
    status: np.ndarray
    tracking_residual: np.ndarray
    torque_residual: np.ndarray
    condition: np.ndarray
    build_time_s: np.ndarray
    solve_time_s: np.ndarray
    steps_completed: int
    final_status: str
    ik_time_s: float

    @property
    def q_arm(self) -> np.ndarray:
        return self.q[:, 3:]


class MomentumModel:
    """The controller's internal model and its rate (module docstring)."""

    def __init__(self, uam: UamModel, hover: HoverPidParams, payload: Payload | None,
                 z_ref_m: float) -> None:
        self.uam = uam
        self.cfg = UamConfiguration(uam)
        p = uam.params
        self.m_T = p.total_mass_kg
        self.g = p.gravity_mps2
        self.pid = HoverPid(hover, self.m_T, self.g, z_ref_m=z_ref_m)
        self.payload = payload
        nv = uam.nv
        self.v = np.zeros(nv)

    def rate(self, method: IkMethod, q: np.ndarray, h: np.ndarray, integ: np.ndarray,
             k_arm: float, t: float, v_cmd: np.ndarray, a_des: np.ndarray
             ) -> tuple[StepResult, np.ndarray, np.ndarray, np.ndarray, float]:
        """Solve the step at (q, h, t) and return (result, q', h', integ', K_arm rate).

        ``cfg`` must already be updated at q (done by the caller to compute v_cmd).
        """
        cfg = self.cfg
        res = method.solve(cfg, h, v_cmd, k_arm)
        if not res.status.usable:
            return res, None, None, None, 0.0  # type: ignore[return-value]
        v = self.v
        v[:3] = res.base_rate
        v[3:] = res.dq
        x, z, phi = q[0], q[1], q[2]
        U1 = self.pid.thrust(z, v[1], integ[0])
        U2 = self.pid.torque(phi, v[2], integ[1])
        s, c = math.sin(phi), math.cos(phi)
        fx = fz = 0.0
        if self.payload is not None and self.payload.attached(t):
            fx, fz = self.payload.ee_force(t, a_des, cfg.ee[1])
        rex, rez = cfg.ee[0] - x, cfg.ee[1] - z
        load_moment = rex * fz - rez * fx
        L = h
        vbx, vbz = v[0], v[1]
        dh = np.empty(3)
        dh[0] = -U1 * s + fx  # Eq. 27
        dh[1] = U1 * c - self.m_T * self.g + fz  # Eq. 27 (gravity -m_T g, z up)
        dh[2] = (U2 - (cfg.com[0] - x) * self.m_T * self.g + load_moment
                 - (vbx * L[1] - vbz * L[0]))  # Eq. 28
        l_arm = cfg.H_arm[:2] @ v
        k_arm_now = float(cfg.H_arm[2] @ v)
        tau_B = cfg.arm_gravity_moment + load_moment
        k_rate = tau_B - (vbx * l_arm[1] - vbz * l_arm[0])  # Eq. 31
        res.info["k_arm"] = k_arm_now
        res.info["U1"] = U1
        res.info["U2"] = U2
        return res, v.copy(), dh, np.array([z - self.pid.z_ref_m, phi]), k_rate


def plan_open_loop(method: IkMethod, uam: UamModel, trajectory: Trajectory, q0_arm: np.ndarray,
                   *, options: PlanOptions | None = None, hover: HoverPidParams | None = None,
                   payload: Payload | None = None, base0: tuple[float, float, float] = (
                       0.0, 0.0, 0.0), progress: Callable[[float], None] | None = None
                   ) -> IkPlan:
    """Run ``method`` over ``trajectory`` on its internal momentum model (the paper's IK phase).

    The run stops early, with ``final_status`` naming why, at the first step whose status is
    not usable (singular, failed) or whose state is not finite.
    """
    opts = options or PlanOptions()
    hover = hover or HoverPidParams()
    dt = opts.dt_s
    n_steps = int(round(trajectory.duration_s / dt))
    model = MomentumModel(uam, hover, payload, z_ref_m=base0[1])
    cfg = model.cfg
    n, nv = uam.n_joints, uam.nv
    K = n_steps + 1
    rec_q = np.full((K, nv), np.nan)
    rec_dq = np.full((K, n), np.nan)
    rec_h = np.full((K, 3), np.nan)
    rec_ee = np.full((K, 2), np.nan)
    rec_des = np.full((K, 2), np.nan)
    rec_status = np.array([StepStatus.FAILED.value] * K, dtype=object)
    rec_track = np.full(K, np.nan)
    rec_torque = np.full(K, np.nan)
    rec_cond = np.full(K, np.nan)
    rec_build = np.full(K, np.nan)
    rec_solve = np.full(K, np.nan)

    q = uam.neutral(q0_arm, base=base0)
    h = np.zeros(3)
    integ = np.zeros(2)
    cfg.update(q)
    k_arm = cfg.arm_gravity_moment * dt  # at rest: K_man,-1 = 0, Eq. 33
    gain = opts.ee_feedback_gain_per_s
    final = "completed"
    completed = 0
    report = max(1, n_steps // 50)

    def command(tk: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = trajectory.sample(tk)
        v = s.v + gain * (s.p - cfg.ee) if gain else s.v
        return s.p, v, s.a

    method.reset()
    t_start = time.perf_counter()
    for k in range(K):
        tk = k * dt
        cfg.update(q)
        p_des, v_cmd, a_des = command(tk)
        res, v, dh, di, k_rate = model.rate(method, q, h, integ, k_arm, tk, v_cmd, a_des)
        rec_q[k] = q
        rec_h[k] = h
        rec_ee[k] = cfg.ee
        rec_des[k] = p_des
        rec_status[k] = res.status.value
        rec_track[k] = res.tracking_residual
        rec_torque[k] = res.torque_residual
        rec_cond[k] = res.condition
        rec_build[k] = res.build_time_s
        rec_solve[k] = res.solve_time_s
        if not res.status.usable:
            final = res.status.value
            break
        k_arm_now = res.info["k_arm"]
        if k == n_steps:  # last sample: nothing follows, hold the last applied rate
            rec_dq[k] = rec_dq[k - 1] if k > 0 else res.dq
            completed = K
            break
        if opts.integrator == "euler":
            rec_dq[k] = res.dq
            q = q + v * dt
            h = h + dh * dt
            integ = integ + di * dt
            k_arm = k_arm_now + k_rate * dt  # Eq. 33
        else:  # Heun: predictor-corrector, second order
            q1 = q + v * dt
            h1 = h + dh * dt
            i1 = integ + di * dt
            cfg.update(q1)
            _, v1c, a1 = command(tk + dt)
            res1, v1, dh1, di1, k_rate1 = model.rate(
                method, q1, h1, i1, k_arm_now + k_rate * dt, tk + dt, v1c, a1)
            if not res1.status.usable:
                rec_status[k] = res1.status.value
                final = res1.status.value
                break
            rec_solve[k] += res1.solve_time_s
            rec_build[k] += res1.build_time_s
            vm = 0.5 * (v + v1)
            rec_dq[k] = vm[3:]
            q = q + vm * dt
            h = h + 0.5 * (dh + dh1) * dt
            integ = integ + 0.5 * (di + di1) * dt
            k_arm = k_arm_now + 0.5 * (k_rate + k_rate1) * dt
        method.commit(rec_dq[k])
        if not (np.isfinite(q).all() and np.isfinite(h).all()):
            final = StepStatus.FAILED.value
            rec_status[k] = final
            break
        completed = k + 1
        if progress is not None and k % report == 0:
            progress(k / n_steps)
    ik_time = time.perf_counter() - t_start
    if progress is not None:
        progress(1.0)
    t = dt * np.arange(K)
    return IkPlan(t=t, q=rec_q, dq=rec_dq, momentum=rec_h, ee_model=rec_ee, ee_des=rec_des,
                  status=rec_status, tracking_residual=rec_track, torque_residual=rec_torque,
                  condition=rec_cond, build_time_s=rec_build, solve_time_s=rec_solve,
                  steps_completed=completed, final_status=final, ik_time_s=ik_time)
