"""Run a scenario: the IK phase and the independent validation phase (paper Sec. 3).

``open`` loop (the paper's): the IK integrates its own momentum model over the whole task,
then the validation simulator replays the joint samples. ``closed`` loop (beyond the paper):
the controller reads the simulated state every control step, as on a robot with state
estimation. Every reported figure comes from the validation simulator.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamqp.ik.closed_loop import ClosedLoopController
from uamqp.ik.methods import IkMethod
from uamqp.ik.planner import IkPlan, plan_open_loop
from uamqp.ik.registry import make_method
from uamqp.ik.result import StepStatus
from uamqp.model.builder import UamModel, build_uam_model
from uamqp.model.configuration import UamConfiguration
from uamqp.payload import Payload
from uamqp.scenarios import Scenario
from uamqp.simulation import SimulationResult, ValidationSimulator
from uamqp.trajectories.base import Trajectory

Progress = Callable[[str, float], None]


@dataclass
class RunResult:
    """Everything one scenario run produced.

    Attributes:
        scenario: the validated scenario.
        method: name of the method used (may differ from the file's with ``compare``).
        uam: the model; q0_arm: initial arm configuration (rad); trajectory: desired path.
        plan: the IK record (open loop), or None (closed loop).
        sim: the validation simulator's record.
        status: ``completed`` or the named status that stopped the run.
        step_status_counts: how many steps ended with each status.
        step_times_us: (K,) per-step IK time (build + solve), us.
        ik_time_s: wall time of the IK phase; sim_time_s: of the validation phase.
        payload: the load model, if any.
    """

    scenario: Scenario
    method: str
    uam: UamModel
    q0_arm: np.ndarray
    trajectory: Trajectory
    plan: IkPlan | None
    sim: SimulationResult
    status: str
    step_status_counts: dict[str, int]
    step_times_us: np.ndarray
    ik_time_s: float
    sim_time_s: float
    payload: Payload | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def limit_violations(self) -> dict[str, float]:
        """Largest excess over the joint position (rad) and speed (rad/s) limits in the
        validation record, and (open loop) in the commanded samples (0 when every limit
        holds)."""
        links = self.uam.params.links
        qmin = np.array([lk.q_min_rad for lk in links])
        qmax = np.array([lk.q_max_rad for lk in links])
        dqmax = np.array([lk.dq_max_rad_s for lk in links])
        def excess(q: np.ndarray, dq: np.ndarray) -> tuple[float, float]:
            ok = np.isfinite(dq).all(axis=1)
            q, dq = q[ok], dq[ok]
            if not q.size:
                return 0.0, 0.0
            return (float(max(0.0, np.max(q - qmax), np.max(qmin - q))),
                    float(max(0.0, np.max(np.abs(dq) - dqmax))))

        pos, vel = excess(self.sim.q, self.sim.dq)
        out = {"max_position_limit_violation_rad": pos,
               "max_velocity_limit_violation_rad_s": vel}
        if self.plan is not None:  # what the controller commanded (the simulator replays a
            # C2 spline through the samples, whose slope can overshoot a commanded rate)
            K = max(self.plan.steps_completed, 1)
            cpos, cvel = excess(self.plan.q_arm[:K], self.plan.dq[:K])
            out["max_commanded_position_limit_violation_rad"] = cpos
            out["max_commanded_velocity_limit_violation_rad_s"] = cvel
        return out

    def metrics(self) -> dict[str, Any]:
        """The summary figures (validation simulator), plus IK timing and statuses."""
        m: dict[str, Any] = dict(self.sim.metrics())
        m.update(self.limit_violations())
        st = self.step_times_us
        st = st[np.isfinite(st)]
        m.update({
            "status": self.status,
            "method": self.method,
            "ik_time_s": self.ik_time_s,
            "validation_time_s": self.sim_time_s,
            "median_step_us": float(np.median(st)) if st.size else float("nan"),
            "p99_step_us": float(np.percentile(st, 99)) if st.size else float("nan"),
            "max_step_us": float(np.max(st)) if st.size else float("nan"),
            "steps": int(st.size),
            "step_status_counts": self.step_status_counts,
            "task_duration_s": float(self.trajectory.duration_s),
        })
        if self.plan is not None:
            tr = self.plan.torque_residual
            m["max_torque_row_residual"] = (float(np.nanmax(tr)) if np.isfinite(tr).any()
                                            else float("nan"))
            m["max_tracking_row_residual"] = float(np.nanmax(self.plan.tracking_residual))
        m.update(self.extra)
        return m


def _report(progress: Progress | None, phase: str) -> Callable[[float], None] | None:
    if progress is None:
        return None
    return lambda f: progress(phase, f)


def prepare(scenario: Scenario) -> tuple[UamModel, np.ndarray, Trajectory, Payload | None]:
    """Model, initial arm configuration, trajectory (from the initial EE) and payload."""
    params = scenario.uam_params()
    uam = build_uam_model(params)
    q0 = scenario.initial_arm_q(uam)
    cfg = UamConfiguration(uam).update(uam.neutral(q0))
    trajectory = scenario.make_trajectory(cfg.ee.copy())
    payload = None
    pp = scenario.payload_params()
    if pp is not None:
        z_grasp = float(trajectory.sample(pp.grasp_time_s).p[1])
        payload = Payload(pp, params.gravity_mps2, z_grasp)
    return uam, q0, trajectory, payload


def run_scenario(scenario: Scenario, *, method: str | None = None,
                 progress: Progress | None = None) -> RunResult:
    """Run ``scenario`` (optionally with another method) end to end; never raises on a
    singular or failed step: the run stops and ``status`` names why."""
    uam, q0, trajectory, payload = prepare(scenario)
    name = method or scenario.method.name
    ik_method = make_method(name, uam, scenario.ik.dt_s, scenario.exact_options(),
                            scenario.method.options)
    if scenario.ik.loop == "closed":
        return _run_closed(scenario, name, ik_method, uam, q0, trajectory, payload, progress)
    plan = plan_open_loop(ik_method, uam, trajectory, q0, options=scenario.plan_options(),
                          hover=scenario.hover_params(), payload=payload,
                          progress=_report(progress, "ik"))
    K = max(plan.steps_completed, 1)
    sim = ValidationSimulator(uam.params, scenario.simulation_settings(),
                              hover=scenario.hover_params(), payload=scenario.payload_params())
    t0 = time.perf_counter()
    if K >= 2:
        res = sim.run(plan.t[:K], plan.q_arm[:K], desired=lambda ts: trajectory.sample_many(ts)[0],
                      payload_z_grasp_m=None if payload is None else payload.z_grasp_m,
                      progress=_report(progress, "validation"))
    else:
        res = sim.run(np.array([0.0, plan.t[1]]), np.tile(q0, (2, 1)),
                      desired=lambda ts: trajectory.sample_many(ts)[0],
                      payload_z_grasp_m=None if payload is None else payload.z_grasp_m)
    sim_time = time.perf_counter() - t0
    counts: dict[str, int] = {}
    for s in plan.status[: plan.steps_completed or 1]:
        counts[s] = counts.get(s, 0) + 1
    step_us = (plan.build_time_s + plan.solve_time_s)[: plan.steps_completed] * 1e6
    return RunResult(scenario=scenario, method=name, uam=uam, q0_arm=q0, trajectory=trajectory,
                     plan=plan, sim=res, status=plan.final_status, step_status_counts=counts,
                     step_times_us=step_us, ik_time_s=plan.ik_time_s, sim_time_s=sim_time,
                     payload=payload)


def _run_closed(scenario: Scenario, name: str, ik_method: IkMethod, uam: UamModel,
                q0: np.ndarray, trajectory: Trajectory, payload: Payload | None,
                progress: Progress | None) -> RunResult:
    """Closed loop: the simulator feeds a :class:`ClosedLoopController` its state each step."""
    opts = scenario.plan_options()
    dt = opts.dt_s
    ctrl = ClosedLoopController(uam, ik_method, trajectory, dt_s=dt,
                                ee_feedback_gain_per_s=opts.ee_feedback_gain_per_s,
                                payload=payload)
    n_steps = int(round(trajectory.duration_s / dt))
    step_us = np.full(n_steps + 1, np.nan)
    statuses: dict[str, int] = {}
    final = {"status": "completed"}

    def controller(k, t, y, qm, dqm_prev):
        t0 = time.perf_counter()
        res = ctrl.step(t, y[:3], y[3:6], qm, dqm_prev)
        step_us[k] = (time.perf_counter() - t0) * 1e6
        statuses[res.status.value] = statuses.get(res.status.value, 0) + 1
        if not res.status.usable:
            final["status"] = res.status.value
            return None
        return res.dq

    sim = ValidationSimulator(uam.params, scenario.simulation_settings(),
                              hover=scenario.hover_params(), payload=scenario.payload_params())
    ctrl.reset()
    t0 = time.perf_counter()
    res, done = sim.run_closed_loop(
        controller, q0, duration_s=trajectory.duration_s, control_dt_s=dt,
        desired=lambda ts: trajectory.sample_many(ts)[0],
        payload_z_grasp_m=None if payload is None else payload.z_grasp_m,
        progress=_report(progress, "closed loop"))
    wall = time.perf_counter() - t0
    ik_time = float(np.nansum(step_us)) * 1e-6
    if final["status"] == "completed" and done < n_steps:
        final["status"] = StepStatus.FAILED.value
    return RunResult(scenario=scenario, method=name, uam=uam, q0_arm=q0, trajectory=trajectory,
                     plan=None, sim=res, status=final["status"], step_status_counts=statuses,
                     step_times_us=step_us[np.isfinite(step_us)], ik_time_s=ik_time,
                     sim_time_s=wall - ik_time, payload=payload)
