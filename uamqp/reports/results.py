"""The results folder of one run: trajectory.csv, summary.json, scenario.yaml, plots."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uamqp.reports.output import results_folder, run_destination
from uamqp.reports.provenance import machine, package_versions
from uamqp.runner import RunResult


def _clean(obj: Any) -> Any:
    """JSON-safe copy: NaN/inf become None, numpy scalars become Python numbers."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def trajectory_columns(run: RunResult) -> tuple[list[str], np.ndarray]:
    """Column names and (N, C) data of trajectory.csv (SI units, rad).

    ``dq<i>`` are the commanded rates (forward convention, q_k+1 = q_k + dq_k dt); in open
    loop ``dq<i>_replay`` are the slopes of the simulator's spline through the samples."""
    s = run.sim
    n = s.q.shape[1]
    idx = range(1, n + 1)
    names = (["t"] + [f"q{i}" for i in idx] + [f"dq{i}" for i in idx]
             + ["x", "z", "phi", "ee_x", "ee_z", "ee_theta", "ee_des_x", "ee_des_z", "ee_error",
                "tau_reaction", "U1", "U2", "R_x", "R_z", "contact_force"])
    cols = [s.t[:, None], s.q, run.dq_commanded, s.base, s.ee, s.ee_angle[:, None], s.ee_des,
            s.ee_error[:, None],
            s.tau_reaction[:, None], s.U1[:, None], s.U2[:, None], s.reaction_force,
            s.contact_force[:, None]]
    if run.plan is not None:
        names += [f"dq{i}_replay" for i in idx]
        cols.append(s.dq)
    data = np.hstack(cols)
    if run.plan is not None and run.plan.t.size >= s.t.size:
        N = s.t.size
        names += ["ik_torque_row_residual", "ik_tracking_row_residual", "ik_step_us"]
        extra = np.column_stack([run.plan.torque_residual[:N], run.plan.tracking_residual[:N],
                                 (run.plan.build_time_s[:N] + run.plan.solve_time_s[:N]) * 1e6])
        data = np.hstack([data, extra])
    return names, data


def _is_spatial(run: Any) -> bool:
    from uamqp.spatial_runner import SpatialRunResult

    return isinstance(run, SpatialRunResult)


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
    """trajectory.csv (and steps.csv, the per-step statuses, in open loop) of a planar or a
    spatial run (:func:`uamqp.reports.spatial_results.spatial_trajectory_columns`)."""
    if _is_spatial(run):
        from uamqp.reports.spatial_results import spatial_step_rows, spatial_trajectory_columns

        names, data = spatial_trajectory_columns(run)
        steps = spatial_step_rows(run) if run.plan is not None else None
    else:
        names, data = trajectory_columns(run)
        steps = None
        if run.plan is not None:
            steps = (["t", "status", "condition"],
                     [[f"{run.plan.t[k]:.6f}", run.plan.status[k],
                       f"{run.plan.condition[k]:.4g}"]
                      for k in range(run.plan.steps_completed)])
    _write_numbers(path, names, data)
    if steps is not None:  # per-step statuses as text, beside the numbers
        _write_rows(path.with_name("steps.csv"), *steps)


def summary(run: RunResult) -> dict[str, Any]:
    """summary.json content: the metrics plus provenance."""
    sc = run.scenario
    return _clean({
        "scenario": sc.name,
        "scenario_digest": sc.digest(),
        **run.metrics(),
        "method_options": run.method_options,
        "ik": {"dt_s": sc.ik.dt_s, "integrator": sc.ik.integrator, "loop": sc.ik.loop,
               "ee_feedback_gain_per_s": sc.ik.ee_feedback_gain_per_s},
        "validation": {"mode": sc.validation.mode, "dt_s": sc.validation.dt_s},
        "model": run.model_record(),
        "versions": package_versions(),
        "machine": machine(),
    })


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
    (out / "summary.json").write_text(json.dumps(summary(run), indent=2) + "\n",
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
                          "options": _clean(run.method_options)}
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
    if _is_spatial(run):
        from uamqp.reports.spatial_results import write_spatial_plots

        return write_spatial_plots(run, out)
    from uamqp.reports.plots import plot_strobe, plot_time_series

    sc = run.scenario
    title = f"{sc.name} - {run.method}"
    spring = None if run.payload is None else run.payload.z_spring_m
    marks = None if run.payload is None else [run.payload.params.grasp_time_s]
    splits = None
    if run.payload is not None and sc.trajectory.type == "load_picking":
        splits = [0.0, run.payload.params.grasp_time_s, sc.trajectory.contact_free_s,
                  run.sim.t[-1]]
    return {
        "strobe": plot_strobe(out / "strobe.png", run.uam.params, run.sim, title=title,
                              frames=sc.output.strobe_frames, spring_z_m=spring, splits=splits),
        "time_series": plot_time_series(out / "time_series.png", run.sim, title=title,
                                        marks=marks),
    }
