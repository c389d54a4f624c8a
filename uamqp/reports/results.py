"""The results folder of one run: trajectory.csv, steps.csv (open loop), summary.json,
scenario.yaml and the figures."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uamqp.provenance import json_safe
from uamqp.reports.output import results_folder, run_destination
from uamqp.runner import RunResult


def trajectory_columns(run: RunResult) -> tuple[list[str], np.ndarray]:
    """Column names and (N, C) data of trajectory.csv (SI units, rad; issue 8 item 7).

    t, q1..qn (arm coordinates), dq1..dqn (the commanded rates, forward convention
    q_{k+1} = q_k + dq_k dt), base x, y, z (UAV CoG), qx, qy, qz, qw, roll, pitch, yaw, EE and
    desired EE, ee_error, tau_x, tau_y, tau_z (body frame), tau_reaction (norm), U1..U4,
    contact_force, then in open loop the replay's spline slopes dq1_replay..dqn_replay (the
    closed loop holds each command: nothing is interpolated), then with a ``collision:``
    section min_collision_distance (m, the smallest distance over every checked pair at the
    validated configuration; < 0: penetrating) and min_collision_pair (that pair's index
    into summary.json's ``collision_pairs``), computed on every
    ``collision_sample_stride``-th sample (10, :data:`~uamqp.run_metrics.COLLISION_SAMPLE_STRIDE`)
    and the last, nan between, then the validated joint torques, one column per arm joint
    named with its unit: tau_<joint>_Nm (force_<joint>_N for a prismatic joint), the arm
    rows of the equations of motion at the validated state and accelerations (ideal
    actuators: the torques the imposed motion takes, by inverse dynamics; servos: the servo
    torques; docs/actuators.md); summary.json's max_joint_torque_ratio is their largest
    |tau_j| / effort_j. On a planar base y, roll, yaw
    and tau_x, tau_z are 0 and the paper's phi is -pitch (phi-sense torque -tau_y)."""
    s = run.sim
    N, n = s.t.size, s.theta.shape[1]
    cmd = np.full((N, n), np.nan)
    m = min(N, run.dtheta_cmd.shape[0])
    cmd[:m] = run.dtheta_cmd[:m]
    names = (["t"] + [f"q{i}" for i in range(1, n + 1)] + [f"dq{i}" for i in range(1, n + 1)]
             + ["x", "y", "z", "qx", "qy", "qz", "qw", "roll", "pitch", "yaw",
                "ee_x", "ee_y", "ee_z", "ee_des_x", "ee_des_y", "ee_des_z", "ee_error",
                "tau_x", "tau_y", "tau_z", "tau_reaction", "U1", "U2", "U3", "U4",
                "contact_force"])
    cols = [s.t[:, None], s.theta, cmd, s.r_B, s.quat, s.rpy, s.ee, s.ee_des,
            s.ee_error[:, None], s.tau, s.tau_norm[:, None], s.U, s.contact_force[:, None]]
    if run.plan is not None:
        names += [f"dq{i}_replay" for i in range(1, n + 1)]
        cols.append(s.dtheta_replay)
    if run.collision is not None:
        names += ["min_collision_distance", "min_collision_pair"]
        cols += [run.collision.distance_m[:N, None], run.collision.pair[:N, None]]
    if s.joint_torque is not None:
        names += joint_torque_columns(run.simulated or run.robot)
        cols.append(s.joint_torque)
    return names, np.hstack(cols)


def joint_torque_columns(robot) -> list[str]:
    """trajectory.csv's joint-torque column names (:func:`trajectory_columns`)."""
    return [f"force_{j.name}_N" if j.kind == "prismatic" else f"tau_{j.name}_Nm"
            for j in robot.arm]


def steps_csv_rows(run: RunResult) -> tuple[list[str], list[list[Any]]]:
    """steps.csv: t, status, condition, tracking and torque row residuals per IK step."""
    head = ["t", "status", "condition", "tracking_residual", "torque_residual"]
    plan = run.plan
    if plan is None:
        return head, []
    rows = []
    for k in range(max(plan.steps_completed, 1)):
        rows.append([f"{plan.t[k]:.6f}", plan.status[k], f"{plan.condition[k]:.4g}",
                     f"{plan.tracking_residual[k]:.4g}", f"{plan.torque_residual[k]:.4g}"])
    return head, rows


def _write_rows(path: Path, head: list[str], rows) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        w.writerows(rows)


def _write_numbers(path: Path, head: list[str], data: np.ndarray) -> None:
    """A CSV of a header and (N, C) numbers, each as ``%.10g`` (one format call per row:
    about 3x faster than formatting every value, the same text)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\r\n").writerow(head)
    row = ",".join(["%.10g"] * data.shape[1]) + "\r\n"
    buf.write("".join(row % tuple(r) for r in data.tolist()))
    with open(path, "w", newline="", encoding="utf-8") as fh:
        fh.write(buf.getvalue())


def write_trajectory_csv(path: Path, run: RunResult) -> None:
    """trajectory.csv (:func:`trajectory_columns`) and, in open loop, steps.csv (the per-step
    statuses, :func:`steps_csv_rows`) beside it."""
    names, data = trajectory_columns(run)
    steps = steps_csv_rows(run) if run.plan is not None else None
    _write_numbers(path, names, data)
    if steps is not None:  # per-step statuses as text, beside the numbers
        _write_rows(path.with_name("steps.csv"), *steps)


def write_results(run: RunResult, out_dir: Path | str, *, plots: bool | None = None
                  ) -> dict[str, Path]:
    """Write the results folder, whole or not at all (:func:`results_folder`); returns the
    written paths by role. A run that stopped early goes beside a completed earlier run in
    ``out_dir`` (:func:`~uamqp.reports.output.run_destination`), not over it.

    Raises:
        OutputError: ``out_dir`` cannot be written or is not a uamqp run's results folder.
    """
    out = run_destination(out_dir, run.status)  # a stopped run never replaces a completed one
    with results_folder(out, "run") as tmp:
        names = _write_files(run, tmp, plots)
    return {role: out / name for role, name in names.items()}


def _write_files(run: RunResult, out: Path, plots: bool | None) -> dict[str, str]:
    """The files of a results folder into ``out``; returns their names by role."""
    write_trajectory_csv(out / "trajectory.csv", run)
    (out / "summary.json").write_text(json.dumps(run.summary, indent=2) + "\n",
                                      encoding="utf-8")
    (out / "scenario.yaml").write_text(scenario_yaml(run), encoding="utf-8")
    names = {"trajectory": "trajectory.csv", "summary": "summary.json",
             "scenario": "scenario.yaml"}
    if run.plan is not None:
        names["steps"] = "steps.csv"
    do_plots = run.scenario.output.plots if plots is None else plots
    if do_plots:
        names.update({role: p.name for role, p in write_plots(run, out).items()})
    return names


def scenario_yaml(run: RunResult) -> str:
    """scenario.yaml: the resolved scenario as run (the method used, its options, absolute
    URDF paths), which reloads to the same run."""
    resolved = dict(run.scenario.resolved())
    resolved["method"] = {**resolved.get("method", {}), "name": run.method,
                          "options": json_safe(run.method_options)}
    resolved["model"] = _absolute_paths(run.scenario, resolved.get("model", {}))
    return yaml.safe_dump(resolved, sort_keys=False)


def _absolute_paths(scenario: Any, model: dict[str, Any]) -> dict[str, Any]:
    """The model section with its URDF paths made absolute, so that the saved scenario.yaml
    rebuilds the same robot from any folder (``uamqp animate``)."""
    base = getattr(scenario, "_base_dir", None)
    out = dict(model)
    for key in ("urdf", "uav_urdf", "arm_urdf"):
        if out.get(key) and base is not None and not Path(out[key]).is_absolute():
            out[key] = str((Path(base) / out[key]).resolve())
    return out


def write_plots(run: RunResult, out: Path) -> dict[str, Path]:
    """strobe.png and time_series.png of the run (:mod:`uamqp.reports.plots`); a load
    picking's strobe is split at the grasp and the contact release, its spring drawn."""
    from uamqp.reports.plots import plot_strobe, plot_time_series

    sc = run.scenario
    title = f"{sc.name} - {run.method}"
    spring = marks = splits = None
    if run.payload is not None:
        spring, marks = run.payload.z_spring_m, [run.payload.params.grasp_time_s]
        if sc.trajectory.type == "load_picking":
            splits = [0.0, run.payload.params.grasp_time_s, sc.trajectory.contact_free_s,
                      float(run.sim.t[-1])]
    return {
        "strobe": plot_strobe(out / "strobe.png", run.robot, run.sim, title=title,
                              frames=sc.output.strobe_frames, spring_z_m=spring,
                              splits=splits),
        "time_series": plot_time_series(out / "time_series.png", run.sim, title=title,
                                        joint_names=run.robot.arm_names, marks=marks),
    }
