"""The results folder content of a spatial run: trajectory.csv columns, steps.csv rows,
summary.json and the figures (the folder itself is written by :mod:`uamqp.reports.results`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from uamqp.reports.spatial_plots import plot_strobe_3d, plot_time_series_3d
from uamqp.spatial_runner import SpatialRunResult


def spatial_trajectory_columns(run: SpatialRunResult) -> tuple[list[str], np.ndarray]:
    """Column names and (N, C) data of trajectory.csv (SI units, rad; issue 8 item 7).

    t, q1..qn (arm coordinates), dq1..dqn (the commanded rates, forward convention
    q_{k+1} = q_k + dq_k dt), base x, y, z (UAV CoG), qx, qy, qz, qw, roll, pitch, yaw, EE and
    desired EE, ee_error, tau_x, tau_y, tau_z (body frame), tau_reaction (norm), U1..U4,
    contact_force, then the replay's spline slopes dq1_replay..dqn_replay."""
    s = run.sim
    N, n = s.t.size, s.theta.shape[1]
    cmd = np.full((N, n), np.nan)
    m = min(N, run.dtheta_cmd.shape[0])
    cmd[:m] = run.dtheta_cmd[:m]
    names = (["t"] + [f"q{i}" for i in range(1, n + 1)] + [f"dq{i}" for i in range(1, n + 1)]
             + ["x", "y", "z", "qx", "qy", "qz", "qw", "roll", "pitch", "yaw",
                "ee_x", "ee_y", "ee_z", "ee_des_x", "ee_des_y", "ee_des_z", "ee_error",
                "tau_x", "tau_y", "tau_z", "tau_reaction", "U1", "U2", "U3", "U4",
                "contact_force"]
             + [f"dq{i}_replay" for i in range(1, n + 1)])
    data = np.hstack([s.t[:, None], s.theta, cmd, s.r_B, s.quat, s.rpy, s.ee, s.ee_des,
                      s.ee_error[:, None], s.tau, s.tau_norm[:, None], s.U,
                      s.contact_force[:, None], s.dtheta_replay])
    return names, data


def spatial_step_rows(run: SpatialRunResult) -> tuple[list[str], list[list[Any]]]:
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


def write_spatial_plots(run: SpatialRunResult, out: Path) -> dict[str, Path]:
    title = f"{run.scenario.name} - {run.method}"
    return {
        "strobe": plot_strobe_3d(out / "strobe.png", run.robot, run.sim, title=title,
                                 frames=run.scenario.output.strobe_frames),
        "time_series": plot_time_series_3d(out / "time_series.png", run.sim, title=title,
                                           joint_names=run.robot.arm_names),
    }
