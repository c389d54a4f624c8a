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

from uamqp.errors import DivergenceError
from uamqp.ik.closed_loop import ClosedLoopController
from uamqp.ik.methods import IkMethod
from uamqp.ik.planner import IkPlan, plan_open_loop
from uamqp.ik.result import StepStatus
from uamqp.methods import check_method_mode, is_core_only, make_method, options_for
from uamqp.model.builder import UamModel, build_uam_model
from uamqp.model.configuration import UamConfiguration
from uamqp.model.params import UamParams
from uamqp.payload import Payload
from uamqp.run_metrics import acceleration_figures, step_figures, torque_chatter
from uamqp.scenarios import Scenario
from uamqp.scenarios.mismatch import model_record, simulated_params
from uamqp.simulation import SimulationResult, ValidationSimulator
from uamqp.trajectories.base import Trajectory

Progress = Callable[[str, float], None]


DEGRADING = (StepStatus.TRACKING_RELAXED.value,)
"""Step statuses on which the EE task was not done as commanded: a run that completes with
any of them has the run status ``degraded``."""


def run_status(final: str, counts: dict[str, int]) -> str:
    """Run-level status: the step status that stopped the run (``singular``, ``failed``), else
    ``degraded`` if any step relaxed the tracking, else ``completed``."""
    if final != "completed":
        return final
    return "degraded" if any(counts.get(s, 0) for s in DEGRADING) else "completed"


@dataclass
class RunResult:
    """Everything one scenario run produced.

    Attributes:
        scenario: the validated scenario.
        method: name of the method used (may differ from the file's with ``compare``).
        uam: the model; q0_arm: initial arm configuration (rad); trajectory: desired path.
        plan: the IK record (open loop), or None (closed loop).
        sim: the validation simulator's record.
        dq_commanded: (N, n) joint rates the controller commanded at the instants ``sim.t``,
            rad/s, forward convention: q(t_k+1) = q(t_k) + dq_k dt (0 while the arm holds
            after a stop). In open loop ``sim.dq`` are instead the slopes of the simulator's
            spline through the samples.
        status: ``completed``, ``degraded`` (completed with relaxed tracking) or the named
            step status that stopped the run (:func:`run_status`).
        step_status_counts: how many steps ended with each status.
        step_times_us: (K,) per-step IK time (build + solve), us.
        ik_time_s: wall time of the IK phase; sim_time_s: of the validation phase.
        payload: the load model, if any.
        method_options: the ``method.options`` the method ran with.
        simulated: the simulated robot's parameters (``validation.model``; the nominal
            ``uam.params`` without mismatch).
    """

    scenario: Scenario
    method: str
    uam: UamModel
    q0_arm: np.ndarray
    trajectory: Trajectory
    plan: IkPlan | None
    sim: SimulationResult
    dq_commanded: np.ndarray
    status: str
    step_status_counts: dict[str, int]
    step_times_us: np.ndarray
    ik_time_s: float
    sim_time_s: float
    payload: Payload | None = None
    method_options: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    simulated: UamParams | None = None

    def model_record(self) -> dict[str, Any]:
        """The nominal (IK) and simulated models (:func:`uamqp.scenarios.mismatch.model_record`)."""
        return model_record(self.scenario, self.uam.params, self.simulated or self.uam.params)

    def limit_violations(self) -> dict[str, float]:
        """Largest excess over the joint position limits (rad, recorded angles) and speed
        limits (rad/s, commanded rates), and in open loop over the speed limits by the
        simulator's spline slopes (0 when every limit holds)."""
        links = self.uam.params.links
        qmin = np.array([lk.q_min_rad for lk in links])
        qmax = np.array([lk.q_max_rad for lk in links])
        dqmax = np.array([lk.dq_max_rad_s for lk in links])

        def excess(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
            a = a[np.isfinite(a).all(axis=1)]
            return float(max(0.0, np.max(a - hi), np.max(lo - a))) if a.size else 0.0

        out = {"max_position_limit_violation_rad": excess(self.sim.q, qmin, qmax),
               "max_velocity_limit_violation_rad_s": excess(self.dq_commanded, -dqmax, dqmax)}
        if self.plan is not None:  # the C2 replay spline's slope can overshoot a commanded rate
            out["max_replay_velocity_limit_violation_rad_s"] = excess(self.sim.dq, -dqmax, dqmax)
        return out

    def metrics(self) -> dict[str, Any]:
        """The summary figures (validation simulator), plus IK timing and statuses."""
        m: dict[str, Any] = dict(self.sim.metrics())
        m.update(self.limit_violations())
        m.update({
            "status": self.status,
            "method": self.method,
            "ik_time_s": self.ik_time_s,
            "validation_time_s": self.sim_time_s,
            **step_figures(self.step_times_us, self.step_status_counts, DEGRADING),
            "task_duration_s": float(self.trajectory.duration_s),
        })
        m.update(acceleration_figures(self.dq_commanded, self.scenario.ik.dt_s,
                                      self.method_options.get("ddq_max_rad_s2")))
        m.update(torque_chatter(self.sim.tau_reaction))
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
    singular or failed step: the run stops and ``status`` names why.

    A spatial scenario, or a method that exists on the spatial core only (``fixed-base``,
    ``pink``), runs on the core (:func:`uamqp.spatial_runner.run_spatial`, which returns a
    :class:`~uamqp.spatial_runner.SpatialRunResult`)."""
    name = method or scenario.method.name
    if scenario.model.is_spatial or is_core_only(name):
        from uamqp.spatial_runner import run_spatial

        return run_spatial(scenario, method=name, progress=progress)
    uam, q0, trajectory, payload = prepare(scenario)
    check_method_mode(name, scenario.validation.mode)
    options = options_for(name, scenario.method.name, scenario.method.options)
    ik_method = make_method(name, uam, scenario.ik.dt_s, scenario.exact_options(), options)
    if scenario.ik.loop == "closed":
        run = _run_closed(scenario, name, ik_method, uam, q0, trajectory, payload, progress)
    else:
        run = _run_open(scenario, name, ik_method, uam, q0, trajectory, payload, progress)
    run.method_options = options
    run.simulated = simulated_params(scenario)
    return run


def validate_samples(run: Callable[[np.ndarray, np.ndarray], Any], t: np.ndarray,
                     samples: np.ndarray) -> tuple[Any, str]:
    """``run(t, samples)`` of a validation simulator; if the base state diverges (the
    commanded motion is not physical), the record up to 0.1 s before the divergence and the
    reason, else (record, "")."""
    try:
        return run(t, samples), ""
    except DivergenceError as e:
        keep = max(2, int(np.searchsorted(t, e.time_s - 0.1)))
        rates = np.abs(np.diff(samples, axis=0)).max() / max(float(t[1] - t[0]), 1e-12)
        reason = (f"the validation simulator's base state diverged by t = {e.time_s:.3f} s: "
                  f"the commanded motion is not physical (largest commanded rate "
                  f"{rates:.3g} per s); the record stops at t = {float(t[keep - 1]):.3f} s")
        return run(t[:keep], samples[:keep]), reason


def _simulator(scenario: Scenario, uam: UamModel) -> ValidationSimulator:
    """The validation simulator of the simulated robot (:func:`simulated_params`: the
    nominal one without ``validation.model``); its hover PID's feed-forward keeps the
    nominal mass (the controller knows the IK's model, not the true robot)."""
    return ValidationSimulator(simulated_params(scenario), scenario.simulation_settings(),
                               hover=scenario.hover_params(), payload=scenario.payload_params(),
                               controller_mass_kg=uam.params.total_mass_kg)


def _commanded_at(plan: IkPlan, K: int, t: np.ndarray) -> np.ndarray:
    """(N, n) commanded rates at the instants ``t``: dq_k of the sample interval holding each
    instant (forward convention), 0 where the arm holds still (no usable step)."""
    if K < 2:
        return np.zeros((t.size, plan.dq.shape[1]))
    k = np.clip(np.searchsorted(plan.t[:K], t + 1e-9 * plan.t[1], side="right") - 1, 0, K - 1)
    return np.nan_to_num(plan.dq[k], nan=0.0)


def _run_open(scenario: Scenario, name: str, ik_method: IkMethod, uam: UamModel,
              q0: np.ndarray, trajectory: Trajectory, payload: Payload | None,
              progress: Progress | None) -> RunResult:
    """Open loop (the paper's): plan on the momentum model, then replay in the simulator."""
    plan = plan_open_loop(ik_method, uam, trajectory, q0, options=scenario.plan_options(),
                          hover=scenario.hover_params(), payload=payload,
                          progress=_report(progress, "ik"))
    K = max(plan.steps_completed, 1)
    sim = _simulator(scenario, uam)
    t0 = time.perf_counter()
    t, q = (plan.t[:K], plan.q_arm[:K]) if K >= 2 else (np.array([0.0, plan.t[1]]),
                                                         np.tile(q0, (2, 1)))
    res, diverged = validate_samples(
        lambda tt, qq: sim.run(tt, qq, desired=lambda ts: trajectory.sample_many(ts)[0],
                               payload_z_grasp_m=None if payload is None
                               else payload.z_grasp_m,
                               progress=_report(progress, "validation") if K >= 2 else None),
        t, q)
    sim_time = time.perf_counter() - t0
    counts: dict[str, int] = {}
    for s in plan.status[: plan.steps_completed or 1]:
        counts[s] = counts.get(s, 0) + 1
    if plan.final_status != "completed" and plan.steps_completed:
        counts[plan.final_status] = counts.get(plan.final_status, 0) + 1  # the stopping step
    step_us = (plan.build_time_s + plan.solve_time_s)[: plan.steps_completed] * 1e6
    return RunResult(scenario=scenario, method=name, uam=uam, q0_arm=q0, trajectory=trajectory,
                     plan=plan, sim=res, dq_commanded=_commanded_at(plan, K, res.t),
                     status="diverged" if diverged else run_status(plan.final_status, counts),
                     step_status_counts=counts, step_times_us=step_us,
                     ik_time_s=plan.ik_time_s, sim_time_s=sim_time, payload=payload,
                     extra={"reason": diverged} if diverged else {})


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

    sim = _simulator(scenario, uam)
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
                     plan=None, sim=res, dq_commanded=res.dq.copy(),
                     status=run_status(final["status"], statuses), step_status_counts=statuses,
                     step_times_us=step_us[np.isfinite(step_us)], ik_time_s=ik_time,
                     sim_time_s=wall - ik_time, payload=payload)
