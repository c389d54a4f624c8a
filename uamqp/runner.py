"""Run a scenario: the IK phase and the independent validation phase (paper Sec. 3), for any
robot (:class:`~uamqp.robot.model.RobotModel`; the paper's planar robot is one of them).

``open`` loop (the paper's): the IK integrates its own momentum model over the whole task,
then the validation simulator replays the joint samples. ``closed`` loop (beyond the paper):
a :class:`~uamqp.core.closed_loop.ClosedLoopController` reads the simulated state every
control step, as on a robot with state estimation. Every reported figure comes from the
validation simulator.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamqp.core.methods import IkMethod
from uamqp.core.planner import Plan, plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.core.tasks import TaskSpec
from uamqp.errors import DivergenceError, ParameterError
from uamqp.methods import METHODS, check_method_mode, make_method, options_for
from uamqp.payload import Payload
from uamqp.provenance import json_safe, machine, package_versions
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState
from uamqp.run_metrics import (
    CollisionSeries,
    acceleration_figures,
    collision_series,
    step_figures,
    torque_chatter,
)
from uamqp.scenarios import Scenario
from uamqp.scenarios.mismatch import model_record, simulated_robot
from uamqp.simulation.result import SimulationResult
from uamqp.simulation.validation import ValidationSimulator
from uamqp.trajectories.spatial import SpatialTrajectory

Progress = Callable[[str, float], None]

DEGRADING = (StepStatus.TRACKING_RELAXED.value, StepStatus.RATE_LIMIT_EXCEEDED.value)
"""Step statuses on which the EE task was not done as commanded (tracking relaxed) or was
done with rates the joints cannot follow (a velocity limit exceeded): a run that completes
with any of them has the run status ``degraded``."""


def run_status(final: str, counts: dict[str, int]) -> str:
    """Run-level status: the step status that stopped the run (``singular``, ``failed``,
    ``diverged``), else ``degraded`` if any step relaxed the tracking or exceeded a velocity
    limit, else ``completed``."""
    if final != "completed":
        return final
    return "degraded" if any(counts.get(s, 0) for s in DEGRADING) else "completed"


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


def rate_ratio(dtheta: np.ndarray, dq_max: np.ndarray) -> float:
    """max |dtheta_ki| / dq_max_i over the samples and the joints with a finite limit (> 1: a
    commanded rate exceeded its limit); NaN when no joint has one or there is no sample."""
    lim = np.asarray(dq_max, dtype=float)
    on = np.isfinite(lim) & (lim > 0)
    if not on.any() or not len(dtheta):
        return float("nan")
    return float(np.max(np.abs(dtheta[:, on]) / lim[on]))


@dataclass
class RunResult:
    """Everything one run produced.

    Attributes:
        scenario, method: the scenario and the method name used; robot: the model;
        task: the EE and torque rows; theta0: initial arm coordinates; trajectory: the path.
        plan: the open-loop IK record, or None (closed loop).
        t_cmd (K,), theta_cmd (K, n), dtheta_cmd (K, n): the commanded samples, forward
            convention theta_{k+1} = theta_k + dtheta_k dt.
        sim: the validation record; status: ``completed`` or the named status that stopped
            the run; reason: why (empty when completed).
        step_status_counts, step_times_us, ik_time_s, sim_time_s: statuses counted, the
            per-step IK time (us), the IK's and the simulator's time (s).
        simulated: the robot the simulator integrates (``validation.model``; ``robot``
            itself without mismatch).
        collision: with a ``collision:`` section, the validated configuration's minimum
            collision distance (:class:`~uamqp.run_metrics.CollisionSeries`), else None.
    """

    scenario: Scenario
    method: str
    robot: RobotModel
    task: TaskSpec
    theta0: np.ndarray
    trajectory: SpatialTrajectory
    plan: Plan | None
    t_cmd: np.ndarray
    theta_cmd: np.ndarray
    dtheta_cmd: np.ndarray
    sim: SimulationResult
    status: str
    reason: str
    step_status_counts: dict[str, int]
    step_times_us: np.ndarray
    ik_time_s: float
    sim_time_s: float
    payload: Payload | None = None
    method_options: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    simulated: RobotModel | None = None
    collision: CollisionSeries | None = None

    def model_record(self) -> dict[str, Any]:
        """The nominal (IK) and simulated robots (:func:`uamqp.scenarios.mismatch.model_record`)."""
        return model_record(self.scenario, self.robot, self.simulated or self.robot)

    def limit_violations(self) -> dict[str, float]:
        """Largest excess over the joint position limits (rad or m; commanded and replayed
        coordinates) and speed limits (rad/s or m/s; commanded rates), and in open loop of
        the replay's spline slopes (0 when every limit holds)."""
        lo, hi, vmax = self.robot.q_min, self.robot.q_max, self.robot.dq_max
        ok = np.isfinite(self.dtheta_cmd).all(axis=1)
        th, dth = self.theta_cmd[ok], self.dtheta_cmd[ok]

        def over(x: np.ndarray, bound: np.ndarray) -> float:
            return float(max(0.0, np.max(x - bound))) if x.size else 0.0

        out = {
            "max_position_limit_violation_rad": max(over(th, hi), over(-th, -lo),
                                                    over(self.sim.theta, hi),
                                                    over(-self.sim.theta, -lo)),
            "max_velocity_limit_violation_rad_s": over(np.abs(dth), vmax),
            "max_rate_ratio": rate_ratio(dth, vmax),
            "rate_limit_exceeded_steps": int(self.step_status_counts.get(
                StepStatus.RATE_LIMIT_EXCEEDED.value, 0)),
        }
        if self.plan is not None:  # the C2 replay spline's slope can overshoot a commanded rate
            out["max_replay_velocity_limit_violation_rad_s"] = over(
                np.abs(self.sim.dtheta_replay), vmax)
        return out

    @property
    def summary(self) -> dict[str, Any]:
        """The summary.json mapping: :meth:`metrics` plus the scenario, its digest, the
        options, the IK and validation settings, the models and the provenance (package
        versions, machine), JSON-safe (NaN and inf as None)."""
        sc = self.scenario
        return json_safe({
            "scenario": sc.name,
            "scenario_digest": sc.digest(),
            **self.metrics(),
            "method_options": self.method_options,
            "ik": {"dt_s": sc.ik.dt_s, "integrator": sc.ik.integrator, "loop": sc.ik.loop,
                   "ee_feedback_gain_per_s": sc.ik.ee_feedback_gain_per_s},
            "validation": {"mode": sc.validation.mode, "dt_s": sc.validation.dt_s},
            "model": self.model_record(),
            "versions": package_versions(),
            "machine": machine(),
        })

    def metrics(self) -> dict[str, Any]:
        """The summary figures (validation simulator), plus IK timing, rows and statuses."""
        m: dict[str, Any] = dict(self.sim.metrics())
        m.update(self.limit_violations())
        m.update({
            "status": self.status, "reason": self.reason, "method": self.method,
            "robot": self.robot.name, "base": self.robot.base, "arm_dof": self.robot.n,
            "task_rows": self.task.n_ee, "torque_rows": self.task.n_torque,
            "ik_time_s": self.ik_time_s, "validation_time_s": self.sim_time_s,
            **step_figures(self.step_times_us, self.step_status_counts, DEGRADING),
            "task_duration_s": float(self.trajectory.duration_s),
        })
        m.update(acceleration_figures(self.dtheta_cmd, self.scenario.ik.dt_s,
                                      self.method_options.get("ddq_max_rad_s2")))
        m.update(torque_chatter(self.sim.tau))
        if self.plan is not None:
            K = max(self.plan.steps_completed, 1)
            tr, tk = self.plan.torque_residual[:K], self.plan.tracking_residual[:K]
            m["max_torque_row_residual"] = (float(np.nanmax(tr)) if np.isfinite(tr).any()
                                            else float("nan"))
            m["max_tracking_row_residual"] = (float(np.nanmax(tk)) if np.isfinite(tk).any()
                                              else float("nan"))
            cond = self.plan.condition[:K]
            m["max_condition"] = (float(np.nanmax(cond)) if np.isfinite(cond).any()
                                  else float("nan"))
            m["max_commanded_rate_rad_s"] = float(np.nanmax(np.abs(self.dtheta_cmd)))
        if self.collision is not None:
            m.update(self.collision.figures())
        m.update(self.extra)
        return m


def prepare(scenario: Scenario) -> tuple[RobotModel, np.ndarray, SpatialTrajectory,
                                                 Payload | None]:
    """Robot, initial arm coordinates, 3-D path from the initial EE and the payload."""
    robot = scenario.build_robot()
    theta0 = scenario.initial_theta(robot)
    st = RobotState(robot).update(robot.configuration(theta0))
    trajectory = scenario.build_trajectory(st.ee.copy())
    payload = None
    pp = scenario.payload_params()
    if pp is not None:
        z_grasp = float(trajectory.sample(pp.grasp_time_s).p[2])
        payload = Payload(pp, robot.gravity_mps2, z_grasp)
    return robot, theta0, trajectory, payload


def hover_for(scenario: Scenario, robot: RobotModel, theta0: np.ndarray):
    """The scenario's hover gains; with ``hover_pid.trim_initial_moment`` the body torque gets
    the constant feed-forward that cancels the start's gravity moment about the UAV CoG,
    tau_trim = -R_B^T ((r_G - r_B) x (-m_T g e_z)), so that any start is an equilibrium."""
    from dataclasses import replace

    hover = scenario.hover_params()
    if not scenario.hover_pid.trim_initial_moment:
        return hover
    st = RobotState(robot).update(robot.configuration(theta0))
    trim = -(st.R_B.T @ st.com_gravity_moment)
    return replace(hover, torque_trim_Nm=tuple(float(x) for x in trim))


def make_method_for(scenario: Scenario, name: str, robot: RobotModel, task: TaskSpec
                    ) -> tuple[IkMethod, dict[str, Any]]:
    """The core method ``name`` with the options it runs with on this scenario
    (:func:`uamqp.methods.options_for`; exact methods get ``method.singular_condition``)."""
    check_method_mode(name, scenario.validation.mode)
    opts = options_for(name, scenario.method.name, scenario.method.options)
    run_opts = dict(opts)
    entry = METHODS.get(name)
    if entry is not None and "singular_condition" in entry.option_keys:
        run_opts.setdefault("singular_condition", scenario.method.singular_condition)
    if entry is not None and entry.kind == "qp":
        run_opts = _resolve_auto_tau_max(scenario, robot, run_opts)
    limits = ()
    if scenario.collision is not None and entry is not None and entry.kind == "qp":
        q0 = robot.configuration(scenario.initial_theta(robot))
        limits = (scenario.collision.build(robot, q0),)
    return make_method(name, robot, task, scenario.ik.dt_s, run_opts, row_limits=limits), opts


def _resolve_auto_tau_max(scenario: Scenario, robot: RobotModel, opts: dict[str, Any]
                          ) -> dict[str, Any]:
    """``tau_max_Nm: auto`` (whole or per axis) replaced by the rotors' torque margin at
    hover (:func:`uamqp.qp.actuators.reaction_torque_bound`, from
    ``validation.actuators.rotors``); ``opts`` unchanged without ``auto``."""
    from uamqp.qp.actuators import reaction_torque_bound, resolve_tau_max
    from uamqp.qp.options import QpOptions

    tau = opts.get("tau_max_Nm")
    if not (tau == "auto" or (isinstance(tau, Mapping) and "auto" in tau.values())):
        return opts
    act = scenario.validation.actuators
    if act is None or act.rotors is None:
        raise ParameterError("method.options.tau_max_Nm", "auto",
                             "a number (N m), or auto with validation.actuators.rotors (the "
                             "rotor geometry and thrust whose torque margin it is)")
    margin = reaction_torque_bound(act.rotors.rotor_set(), robot.total_mass_kg,
                                   robot.gravity_mps2)
    resolved = resolve_tau_max(QpOptions.from_mapping(opts, robot.n), margin).tau_max_Nm
    return {**opts, "tau_max_Nm": dict(resolved) if isinstance(resolved, Mapping)
            else resolved}


def validated_collision(scenario: Scenario, robot: RobotModel, theta0: np.ndarray,
                        sim: SimulationResult) -> CollisionSeries | None:
    """The minimum collision distance along the validated record (the scenario's collision
    geometry on the IK robot's kinematics, :func:`~uamqp.run_metrics.collision_series`), or
    None without a ``collision:`` section."""
    if scenario.collision is None:
        return None
    model = scenario.collision.build(robot, robot.configuration(theta0)).model
    return collision_series(model, sim.theta, sim.q_base)


def _report(progress: Progress | None, phase: str) -> Callable[[float], None] | None:
    return None if progress is None else (lambda f: progress(phase, f))


def run_scenario(scenario: Scenario, *, method: str | None = None,
                progress: Progress | None = None) -> RunResult:
    """Run ``scenario`` end to end (optionally with another ``method``); a singular,
    insufficient or failed step stops the run with its named status (never raises for it).

    Args:
        scenario: a validated scenario (:func:`uamqp.scenarios.load_scenario`).
        method: a method name of :data:`uamqp.methods.METHODS` (default the scenario's own).
        progress: called with (phase, fraction done) during the IK and validation phases.

    Returns:
        The :class:`RunResult`; ``.summary`` is the summary.json mapping.

    Raises:
        SolverNotFoundError: the method is unknown or not installed.
        ParameterError, ConfigurationError, ModelError: the scenario cannot be built.
    """
    robot, theta0, trajectory, payload = prepare(scenario)
    task = scenario.task_spec()
    name = method or scenario.method.name
    ik, opts = make_method_for(scenario, name, robot, task)
    hover = hover_for(scenario, robot, theta0)
    simulated = simulated_robot(scenario, robot)
    sim = ValidationSimulator(simulated, scenario.simulation_settings(), hover=hover,
                              payload=scenario.payload_params(),
                              controller_mass_kg=robot.total_mass_kg)
    common = dict(scenario=scenario, method=name, robot=robot, task=task, theta0=theta0,
                  trajectory=trajectory, payload=payload, method_options=opts,
                  simulated=simulated,
                  extra={"hover_torque_trim_Nm": list(hover.torque_trim_Nm)})
    if scenario.ik.loop == "closed":
        return _run_closed(scenario, ik, sim, common, progress)
    plan = plan_open_loop(ik, robot, trajectory, theta0, task=task,
                               options=scenario.plan_options(), hover=hover,
                               payload=payload, progress=_report(progress, "ik"))
    K = plan.steps_completed
    t_cmd, th_cmd, dth_cmd = plan.t[:max(K, 1)], plan.theta[:max(K, 1)], plan.dtheta[:max(K, 1)]
    if K < 2:  # stopped at once: replay the start held for one step
        t_cmd = np.array([0.0, scenario.ik.dt_s])
        th_cmd = np.tile(theta0, (2, 1))
        dth_cmd = np.zeros_like(th_cmd)
    t0 = time.perf_counter()
    res, diverged = validate_samples(
        lambda t, th: sim.run(t, th, desired=lambda ts: trajectory.sample_many(ts)[0],
                              payload_z_grasp_m=None if payload is None else payload.z_grasp_m,
                              progress=_report(progress, "validation")), t_cmd, th_cmd)
    sim_time = time.perf_counter() - t0
    counts: dict[str, int] = {}
    for s in plan.status[: max(K, 1)]:
        counts[str(s)] = counts.get(str(s), 0) + 1
    if plan.final_status != "completed" and K:
        counts[plan.final_status] = counts.get(plan.final_status, 0) + 1  # the stopping step
    step_us = (plan.build_time_s + plan.solve_time_s)[:K] * 1e6
    status, reason = run_status(plan.final_status, counts), plan.reason
    if diverged:
        status, reason = "diverged", diverged
    collision = validated_collision(scenario, robot, theta0, res)
    return RunResult(plan=plan, t_cmd=t_cmd, theta_cmd=th_cmd, dtheta_cmd=dth_cmd,
                            sim=res, collision=collision, status=status, reason=reason,
                            step_status_counts=counts, step_times_us=step_us,
                            ik_time_s=plan.ik_time_s, sim_time_s=sim_time, **common)


def _run_closed(scenario: Scenario, ik: IkMethod, sim: ValidationSimulator,
                common: dict[str, Any], progress: Progress | None) -> RunResult:
    """Closed loop: the simulator feeds a ClosedLoopController its state each step."""
    from uamqp.core.closed_loop import ClosedLoopController

    robot, trajectory, payload = common["robot"], common["trajectory"], common["payload"]
    opts = scenario.plan_options()
    dt = opts.dt_s
    ctrl = ClosedLoopController(robot, ik, trajectory, task=common["task"], dt_s=dt,
                                    ee_feedback_gain_per_s=opts.ee_feedback_gain_per_s,
                                    payload=payload)
    n_steps = int(round(trajectory.duration_s / dt))
    step_us = np.full(n_steps + 1, np.nan)
    cmd = np.full((n_steps + 1, robot.n), np.nan)
    statuses: dict[str, int] = {}
    final = {"status": "completed", "reason": ""}

    def controller(k, t, q, v, dtheta_prev):
        t0 = time.perf_counter()
        res = ctrl.step(t, q, v, dtheta_prev)
        step_us[k] = (time.perf_counter() - t0) * 1e6
        statuses[res.status.value] = statuses.get(res.status.value, 0) + 1
        if not res.status.usable:
            final["status"] = res.status.value
            final["reason"] = res.reason
            return None
        cmd[k] = res.dq
        return res.dq

    ctrl.reset()
    t0 = time.perf_counter()
    res, done = sim.run_closed_loop(
        controller, common["theta0"], duration_s=trajectory.duration_s, control_dt_s=dt,
        desired=lambda ts: trajectory.sample_many(ts)[0],
        payload_z_grasp_m=None if payload is None else payload.z_grasp_m,
        progress=_report(progress, "closed loop"))
    wall = time.perf_counter() - t0
    if final["status"] == "completed" and done < n_steps:
        final["status"] = StepStatus.FAILED.value
    ik_time = float(np.nansum(step_us)) * 1e-6
    N = res.t.size
    held = cmd[:N].copy()
    if done == n_steps and N > 1:  # no step follows the last sample: the rate is held
        held[N - 1] = held[N - 2]
    return RunResult(plan=None, t_cmd=res.t.copy(), theta_cmd=res.theta.copy(),
                     dtheta_cmd=np.nan_to_num(held), sim=res,
                     status=run_status(final["status"], statuses),
                     reason=final["reason"], step_status_counts=statuses,
                     step_times_us=step_us[np.isfinite(step_us)], ik_time_s=ik_time,
                     sim_time_s=wall - ik_time,
                     collision=validated_collision(scenario, robot, common["theta0"], res),
                     **common)
