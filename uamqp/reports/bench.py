"""Benchmark of the IK step and of the validation simulator (``uamqp bench``).

Only the IK phase is timed for a method: :func:`uamqp.core.planner.plan_open_loop` on the
objects of :func:`uamqp.runner.prepare`, after ``warmup`` untimed runs, ``repeats`` times.
Per-step figures pool the steps of every timed repeat; totals are the median (and min/max)
of the per-repeat IK wall times. Nothing here asserts a speed: the numbers are reported.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uamqp.core.planner import plan_open_loop
from uamqp.errors import ParameterError
from uamqp.methods import available_methods, options_for
from uamqp.provenance import machine, package_versions
from uamqp.reports.output import results_folder, write_text_file
from uamqp.reports.plots import plot_step_times
from uamqp.runner import hover_for, make_method_for, prepare
from uamqp.scenarios import Scenario
from uamqp.scenarios.loader import parse_yaml
from uamqp.simulation import ValidationSimulator

Log = Callable[[str], None]

RECORD_KEYS = ("scenario", "method", "n_joints", "status", "steps", "repeats", "median_us",
               "p95_us", "p99_us", "max_us", "build_median_us", "solve_median_us",
               "loop_median_us_per_step", "total_s", "total_min_s", "total_max_s",
               "task_duration_s", "real_time_factor", "paper_s", "ratio_to_paper",
               "paper_per_step_us", "options")


def _stderr(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def parse_method_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """``name[:key=value[,key=value...]]`` -> (name, option overrides); values are YAML.

    E.g. ``qp-daqp:max_iter=50`` times the DAQP backend with another iteration cap.
    """
    name, _, rest = spec.partition(":")
    overrides: dict[str, Any] = {}
    for item in filter(None, (s.strip() for s in rest.split(";"))):
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise ParameterError("--methods", spec, "name[:key=value;key=value...]")
        try:
            overrides[key.strip()] = parse_yaml(value)  # a scenario file's value rules
        except yaml.YAMLError as e:
            raise ParameterError("--methods", spec, "key=value with a YAML value") from e
    return name.strip(), overrides


SPATIAL_PEERS = ("gj", "qp-daqp", "qp-proxqp", "fixed-base", "pink")
"""Methods timed beside a spatial scenario whose own method is ``egj``: the same task with
the other ways people solve it (the QP on two backends, arm-only IK, pink)."""


def methods_for(scenario: Scenario, available: Sequence[str] | None = None) -> list[str]:
    """The scenario's own method, then the others that apply: on the paper's planar model
    for n >= 3 every available ``egj``, ``gj`` and ``qp-*``; on a spatial scenario whose own
    method is ``egj``, :data:`SPATIAL_PEERS`; the trolley only for its own scenarios."""
    avail = list(available if available is not None else available_methods())
    own = scenario.method.name
    out = [own]
    if scenario.model.is_spatial:
        others = list(SPATIAL_PEERS) if own == "egj" else []
    elif scenario.n_joints >= 3:
        others = ["egj", "gj"] + sorted(m for m in avail if m.startswith("qp-"))
    else:
        others = []
    out += [m for m in others if m in avail and m not in out]
    return out


def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _jsonable(dataclasses.asdict(value))
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return repr(value)


def _method_options(method: Any, scenario: Scenario) -> dict[str, Any]:
    """Solver settings and tolerances the method runs with."""
    opts: dict[str, Any] = {}
    raw = getattr(method, "options", None)
    if raw is not None:
        conv = _jsonable(raw)
        opts = conv if isinstance(conv, dict) else {"options": conv}
    if scenario.method.options:
        opts.setdefault("scenario_options", _jsonable(scenario.method.options))
    return opts


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _planner(scenario: Scenario, name: str, method_options: dict[str, Any]):
    """(make a fresh method, run the IK phase with it, the trajectory, n) of ``name`` with
    ``method_options`` on the scenario's robot, task and path."""
    robot, th0, trajectory, payload = prepare(scenario)
    task, hover = scenario.task_spec(), hover_for(scenario, robot, th0)
    own = scenario.method.model_copy(update={"name": name, "options": method_options})
    sc = scenario.model_copy(update={"method": own})

    def make():
        return make_method_for(sc, name, robot, task)[0]

    def plan(method):
        return plan_open_loop(method, robot, trajectory, th0, task=task,
                              options=scenario.plan_options(), hover=hover, payload=payload)
    return make, plan, trajectory, robot.n


def bench_case(scenario: Scenario, method_name: str, *, repeats: int = 5, warmup: int = 1
               ) -> tuple[dict[str, Any], np.ndarray]:
    """Time ``method_name`` on ``scenario``; returns (record, pooled per-step times in us)."""
    name, overrides = parse_method_spec(method_name)
    own = options_for(name, scenario.method.name, scenario.method.options)
    method_options = {**own, **overrides}
    make, run_plan, trajectory, n_joints = _planner(scenario, name, method_options)
    steps_us: list[np.ndarray] = []
    loop_us: list[float] = []
    build: list[np.ndarray] = []
    solve: list[np.ndarray] = []
    totals: list[float] = []
    status = "completed"
    steps = 0
    options: dict[str, Any] = {}
    for r in range(warmup + repeats):
        method = make()
        plan = run_plan(method)
        if r < warmup:
            continue
        options = _method_options(method, scenario)
        K = plan.steps_completed
        status, steps = plan.final_status, K
        b = plan.build_time_s[:K] * 1e6
        s = plan.solve_time_s[:K] * 1e6
        build.append(b)
        solve.append(s)
        steps_us.append(b + s)
        totals.append(plan.ik_time_s)
        loop_us.append(plan.ik_time_s / max(K, 1) * 1e6)
    st = np.concatenate(steps_us) if steps_us else np.zeros(0)
    st = st[np.isfinite(st)]

    def stat(a: np.ndarray, f: Callable[[np.ndarray], float]) -> float | None:
        a = a[np.isfinite(a)]
        return float(f(a)) if a.size else None

    total = float(np.median(totals))
    duration = float(trajectory.duration_s)
    paper = scenario.paper.computation_time_s if scenario.paper is not None else None
    paper_s = paper if (paper is not None and method_name == scenario.method.name) else None
    n_paper_steps = int(round(duration / scenario.ik.dt_s)) + 1
    rec = {
        "scenario": scenario.name,
        "method": method_name,
        "n_joints": n_joints,
        "status": status,
        "steps": steps,
        "repeats": repeats,
        "median_us": stat(st, np.median),
        "p95_us": stat(st, lambda a: np.percentile(a, 95)),
        "p99_us": stat(st, lambda a: np.percentile(a, 99)),
        "max_us": stat(st, np.max),
        "build_median_us": stat(np.concatenate(build), np.median),
        "solve_median_us": stat(np.concatenate(solve), np.median),
        "loop_median_us_per_step": float(np.median(loop_us)),
        "total_s": total,
        "total_min_s": float(np.min(totals)),
        "total_max_s": float(np.max(totals)),
        "task_duration_s": duration,
        "real_time_factor": duration / total if total > 0 else None,
        "paper_s": paper_s,
        "ratio_to_paper": paper_s / total if (paper_s is not None and total > 0) else None,
        "paper_per_step_us": (paper_s / n_paper_steps * 1e6 if paper_s is not None else None),
        "options": options,
    }
    return rec, st


def bench_validation(scenario: Scenario) -> dict[str, Any]:
    """Wall time of the validation simulator per simulated second, on the plan of the
    scenario's own method (default simulator step)."""
    settings = scenario.simulation_settings()
    robot, th0, trajectory, payload = prepare(scenario)
    make, run_plan, _, _ = _planner(scenario, scenario.method.name,
                                    dict(scenario.method.options))
    plan = run_plan(make())
    K = max(plan.steps_completed, 2)
    sim = ValidationSimulator(robot, settings, hover=hover_for(scenario, robot, th0),
                              payload=scenario.payload_params())
    samples = plan.theta[:K]
    if plan.steps_completed < 2:  # nothing to replay: the method stopped at once
        return {"scenario": scenario.name, "mode": settings.mode, "dt_s": settings.dt_s,
                "simulated_s": 0.0, "wall_s": None, "wall_s_per_simulated_s": None,
                "note": f"{scenario.method.name} stopped at step {plan.steps_completed} "
                        f"({plan.final_status})"}
    t0 = time.perf_counter()
    sim.run(plan.t[:K], samples,
            payload_z_grasp_m=None if payload is None else payload.z_grasp_m)
    wall = time.perf_counter() - t0
    simulated = float(plan.t[K - 1] - plan.t[0])
    return {"scenario": scenario.name, "mode": settings.mode, "dt_s": settings.dt_s,
            "simulated_s": simulated, "wall_s": wall,
            "wall_s_per_simulated_s": wall / simulated if simulated > 0 else None}


MAX_REPEATS = 100
"""Most timed repeats per case (``--repeats``): each is a whole run, its step times kept."""
MAX_WARMUP = 100
"""Most untimed warm-up runs per case (``--warmup``)."""


def check_counts(repeats: int, warmup: int) -> None:
    """``repeats`` in 1 .. :data:`MAX_REPEATS`, ``warmup`` in 0 .. :data:`MAX_WARMUP`."""
    from uamqp.errors import ParameterError

    for flag, value, low, high in (("--repeats", repeats, 1, MAX_REPEATS),
                                   ("--warmup", warmup, 0, MAX_WARMUP)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ParameterError(flag, value, f"an integer in {low} .. {high}")


def run_bench(scenarios: Sequence[Scenario], *, methods: Sequence[str] | None = None,
              repeats: int = 5, warmup: int = 1, validation: bool = True,
              log: Log | None = _stderr) -> dict[str, Any]:
    """Benchmark every (scenario, method) pair; returns the report (see module docstring).

    Raises:
        ParameterError: ``repeats`` not in 1 .. :data:`MAX_REPEATS` or ``warmup`` not in
            0 .. :data:`MAX_WARMUP` (each repeat is a whole run, its step times all kept).
    """
    check_counts(repeats, warmup)
    avail = available_methods()
    records: list[dict[str, Any]] = []
    samples: dict[str, list[np.ndarray]] = {}
    pairs = []
    for sc in scenarios:
        names = list(methods) if methods else methods_for(sc, avail)
        for name in names:
            base = parse_method_spec(name)[0]
            if base == "egj" and not sc.model.is_spatial and sc.n_joints < 3:  # 3 rows, 2 DOF
                continue
            if base == "trolley" and sc.method.name != "trolley":
                continue
            if base not in avail:
                if log:
                    log(f"bench: skip {sc.name}/{name}: not installed")
                continue
            pairs.append((sc, name))
    for i, (sc, name) in enumerate(pairs):
        if log:
            log(f"bench [{i + 1}/{len(pairs)}] {sc.name} {name} ...")
        rec, st = bench_case(sc, name, repeats=repeats, warmup=warmup)
        records.append(rec)
        samples.setdefault(name, []).append(st)
    sims: list[dict[str, Any]] = []
    if validation:
        for sc in scenarios:
            if log:
                log(f"bench: validation simulator on {sc.name} ...")
            sims.append(bench_validation(sc))
    return {
        "machine": {**machine(), "packages": package_versions()},
        "settings": {"repeats": repeats, "warmup": warmup,
                     "timed": "IK phase only (plan_open_loop); step = build + solve"},
        "records": [_jsonable(r) for r in records],
        "validation": [_jsonable(s) for s in sims],
        "_samples": {k: np.concatenate(v) for k, v in samples.items()},
    }


def _f(v: Any, fmt: str = ".3g") -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return format(v, fmt)
    return str(v)


def markdown(report: Mapping[str, Any], command: str, plot: str | None = None) -> str:
    """The Markdown page of a report."""
    m = report["machine"]
    pk = m.get("packages", {})
    lines = [
        "# Benchmarks",
        "",
        "Generated by",
        "",
        "```",
        command,
        "```",
        "",
        f"Machine: {m.get('cpu')}, {m.get('cores')} cores, {m.get('platform')}, "
        f"Python {m.get('python')}; " + ", ".join(f"{k} {v}" for k, v in pk.items()
                                                   if k != "python" and v != "not installed")
        + ".",
        f"Repeats: {report['settings']['repeats']} timed after "
        f"{report['settings']['warmup']} warm-up run(s). Only the IK phase is timed.",
        "",
        "## IK step",
        "",
        "Step = build + solve of one control step as recorded by the method (median, p95, "
        "p99, max over every step of every timed repeat, in µs); loop = the whole planner "
        "loop per step (kinematics, momentum model, recording). Total = median IK wall time "
        "of a repeat [min–max]; RTF = task duration / total; ×paper = the paper's MATLAB "
        "IK time / ours (only where the method is the paper's for that task).",
        "",
        "| scenario | method | step median | p95 | p99 | max | build | solve | loop/step | "
        "total s [min–max] | RTF | paper s | ×paper |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for r in report["records"]:
        status = "" if r["status"] == "completed" else f" ({r['status']})"
        lines.append(
            f"| {r['scenario']} | {r['method']}{status} | {_f(r['median_us'])} | "
            f"{_f(r['p95_us'])} | {_f(r['p99_us'])} | {_f(r['max_us'])} | "
            f"{_f(r['build_median_us'])} | {_f(r['solve_median_us'])} | "
            f"{_f(r['loop_median_us_per_step'])} | {_f(r['total_s'])} "
            f"[{_f(r['total_min_s'])}–{_f(r['total_max_s'])}] | "
            f"{_f(r['real_time_factor'], '.1f')} | {_f(r['paper_s'])} | "
            f"{_f(r['ratio_to_paper'], '.1f')} |")
    opts = {}
    for r in report["records"]:
        if r.get("options"):
            opts.setdefault(r["method"], r["options"])
    if opts:
        lines += ["", "Solver settings and tolerances:", ""]
        for name, o in opts.items():
            lines.append(f"- `{name}`: `{json.dumps(o, sort_keys=True)}`")
    if report.get("validation"):
        lines += ["", "## Validation simulator", "",
                  "Wall time per simulated second at the scenario's simulator step (RK4, "
                  "one run on the plan of the scenario's own method).", "",
                  "| scenario | mode | dt s | simulated s | wall s | wall s / simulated s |",
                  "|---|---|---:|---:|---:|---:|"]
        for s in report["validation"]:
            lines.append(f"| {s['scenario']} | {s['mode']} | {_f(s['dt_s'])} | "
                         f"{_f(s['simulated_s'])} | {_f(s['wall_s'])} | "
                         f"{_f(s['wall_s_per_simulated_s'])}"
                         + (f" ({s['note']})" if s.get("note") else "") + " |")
    if plot:
        lines += ["", f"![per-step time distributions]({plot})"]
    lines += ["", "## How to read these numbers", "",
              "- Medians are the figure to compare: a step takes a few microseconds, so one "
              "context switch or cache miss shows up in p99 and max, not in the median. "
              "p99/max say how often a 1 ms control budget could be missed, not how fast the "
              "algebra is.",
              "- QP rows: one strictly convex QP per step (docs/qp.md); build is the rows, "
              "box and objective, solve the backend call plus the answer check. Spatial rows "
              "(7-DOF and the shipped robots) run on the spatial core: their steps include "
              "the generic per-state kinematics and momentum (RobotState), the planar rows "
              "use the planar float path.",
              "- max includes preemption on this shared virtual machine and pauses of "
              "Python's garbage collector. On a robot, run the control loop in a process "
              "pinned to a core (taskset, chrt) with the collector frozen (gc.freeze(), "
              "gc.disable()) around it.",
              "- ×paper compares our whole IK phase with the MATLAB time the paper reports for "
              "the same task (a different machine, language and year); read it as an order of "
              "magnitude, not a ranking of hardware.",
              "- This machine may be shared: totals spread between repeats (see [min–max]); "
              "rerun with more `--repeats` when the spread is large. Nothing in the test "
              "suite asserts a timing.",
              "- To get the same table on your machine run the command at the top of this "
              "page (`uamqp bench --repeats 3`); it rewrites this file, `bench.json` and the "
              "plot.", ""]
    return "\n".join(lines)


def write_report(report: dict[str, Any], out_dir: Path, doc_path: Path | None, command: str,
                 plot_path: Path | None = None) -> dict[str, Path]:
    """bench.json into ``out_dir`` (one results folder, whole or not at all), the Markdown
    page and the step-time plot."""
    samples = report.get("_samples", {})
    data = {k: v for k, v in report.items() if not k.startswith("_")}
    data["command"] = command
    written: dict[str, Path] = {}
    plot_rel = None
    with results_folder(out_dir, "bench") as tmp:
        if plot_path is not None and samples and any(np.size(v) for v in samples.values()):
            written["plot"] = _write_plot(plot_path, out_dir, tmp, samples)
            if doc_path is not None:
                try:
                    plot_rel = str(Path(written["plot"]).resolve().relative_to(
                        doc_path.resolve().parent))
                except ValueError:
                    plot_rel = str(written["plot"])
        (tmp / "bench.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n",
                                        encoding="utf-8")
    written["json"] = out_dir / "bench.json"
    if doc_path is not None:
        written["doc"] = write_text_file(doc_path, markdown(data, command, plot_rel))
    return written


def _write_plot(plot_path: Path, out_dir: Path, tmp: Path, samples: Mapping[str, Any]) -> Path:
    """The step-time plot; one inside ``out_dir`` is written into its temporary copy."""
    inside = plot_path.resolve().parent == out_dir.resolve()
    target = tmp / plot_path.name if inside else plot_path
    plot_step_times(target, samples, title="IK step time per method (all scenarios)",
                    budget_us=1000.0)
    return plot_path
