"""Benchmark of the IK step, the whole loop and the validation simulator (``uamqp bench``).

Only the IK phase is timed for a method: :func:`uamqp.core.planner.plan_open_loop` on the
objects of :func:`uamqp.runner.prepare`, after ``warmup`` untimed runs, ``repeats`` times.
Per-step figures pool the steps of every timed repeat: the step (build + solve, as the method
records it) and the whole loop per step (``Plan.loop_time_s``: one step's start to the
next's, state update, rows, solve, momentum model, integration and recording). Totals are
the median (and min/max) of the per-repeat IK wall times. Per QP backend, the steps of one
run counted by who answered (:data:`QP_SOURCES`) and the backend's iterations. On every
free-flying robot, placo's whole IK step on the same robot and path is the compiled reference
line (:mod:`uamqp.reports.placo_reference`). ``pin_cpu`` / ``gc_off`` pin the process to one
CPU and freeze + disable Python's garbage collector around every timed run. Nothing here
asserts a speed: the numbers are reported.
"""

from __future__ import annotations

import dataclasses
import gc
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from uamqp.core.closed_loop import ClosedLoopController
from uamqp.core.planner import Plan, plan_open_loop
from uamqp.errors import ParameterError
from uamqp.methods import available_methods, options_for
from uamqp.provenance import machine, package_versions
from uamqp.qp.formulation import BACKEND, QP_SOURCES
from uamqp.reports import placo_reference
from uamqp.reports.output import results_folder, write_text_file
from uamqp.reports.plots import plot_step_times
from uamqp.runner import hover_for, make_method_for, prepare
from uamqp.scenarios import Scenario
from uamqp.scenarios.loader import parse_yaml
from uamqp.simulation import ValidationSimulator

Log = Callable[[str], None]

RECORD_KEYS = ("scenario", "method", "n_joints", "status", "conditions", "steps", "repeats",
               "median_us", "mean_us", "p95_us", "p99_us", "p999_us", "max_us", "over_1ms",
               "loop_median_us", "loop_mean_us", "loop_p99_us", "loop_p999_us", "loop_max_us",
               "loop_over_1ms",
               "ctrl_median_us", "ctrl_mean_us", "ctrl_p99_us", "ctrl_p999_us", "ctrl_max_us",
               "ctrl_over_1ms", "ctrl_steps",
               "called_median_us", "called_mean_us", "called_p99_us", "called_p999_us",
               "called_max_us", "called_over_1ms", "called_steps", "build_median_us",
               "solve_median_us", "qp_sources", "qp_iterations_median", "qp_iterations_p99",
               "total_s", "total_min_s", "total_max_s", "task_duration_s", "real_time_factor",
               "paper_s", "ratio_to_paper", "paper_per_step_us", "options", "note")
"""Every key of a record (``uamqp bench``'s bench.json "records"); times in us per step."""
STEP_STATS = ("median", "mean", "p99", "p999", "max")
"""The per-step statistics reported for the step, the whole loop and the controller step."""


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
the other ways people solve it (the QP on two backends, arm-only IK, pink); every other
available QP backend follows them."""


def methods_for(scenario: Scenario, available: Sequence[str] | None = None) -> list[str]:
    """The scenario's own method, then the others that apply: on the paper's planar model
    for n >= 3 every available ``egj``, ``gj`` and ``qp-*``; on a spatial scenario whose own
    method is ``egj``, :data:`SPATIAL_PEERS` then every other available ``qp-*``; on a
    spatial QP scenario every available ``qp-*`` and pink (each backend on the same robot);
    the trolley only for its own scenarios."""
    avail = list(available if available is not None else available_methods())
    own = scenario.method.name
    out = [own]
    backends = sorted(m for m in avail if m.startswith("qp-"))
    if scenario.model.is_spatial:
        if own == "egj":
            others = list(SPATIAL_PEERS) + backends
        elif own.startswith("qp-"):
            others = backends + ["pink"]
        else:
            others = []
    elif scenario.n_joints >= 3:
        others = ["egj", "gj"] + backends
    else:
        others = []
    out += [m for m in dict.fromkeys(others) if m in avail and m not in out]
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


def planner_for(scenario: Scenario, name: str, method_options: dict[str, Any]):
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


def controller_for(scenario: Scenario):
    """``time(method, plan) -> (per-step us, steps)``: the closed-loop controller's whole step
    (:class:`~uamqp.core.closed_loop.ClosedLoopController.step`: measured q, v in, state
    update, momentum and target, rows, solve, rates out) with a fresh ``method``, fed the
    plan's own states as the measurement: q_k and the velocity that brought it there,
    v_k = (q_k (-) q_{k-1}) / dt (v_0 = 0, at rest), computed before the timing. Stops at
    the first step that is not usable."""
    robot, _, trajectory, payload = prepare(scenario)
    task, opts = scenario.task_spec(), scenario.plan_options()
    dt = opts.dt_s

    def time_it(method, plan: Plan) -> tuple[np.ndarray, int]:
        K = plan.steps_completed
        q = plan.q[:K]
        v = np.zeros((K, robot.nv))
        for k in range(1, K):
            v[k] = pin.difference(robot.model, q[k - 1], q[k]) / dt
        ctrl = ClosedLoopController(robot, method, trajectory, task=task, dt_s=dt,
                                    ee_feedback_gain_per_s=opts.ee_feedback_gain_per_s,
                                    payload=payload)
        ctrl.reset()
        out = np.full(K, np.nan)
        clock, step = time.perf_counter, ctrl.step
        for k in range(K):
            t0 = clock()
            res = step(k * dt, q[k], v[k])
            out[k] = clock() - t0
            if not res.status.usable:
                return out[:k + 1] * 1e6, k + 1
        return out * 1e6, K
    return time_it


def per_step_stats(samples_us: np.ndarray, prefix: str) -> dict[str, float | None]:
    """``<prefix>median_us``, ``mean``, ``p99``, ``p999`` (p99.9) and ``max`` of the finite
    samples (us), None when there is none; ``<prefix>over_1ms``: how many exceed 1 ms (a
    1 kHz loop's budget)."""
    a = samples_us[np.isfinite(samples_us)]
    fns = {"median": np.median, "mean": np.mean, "p99": lambda x: np.percentile(x, 99),
           "p999": lambda x: np.percentile(x, 99.9), "max": np.max}
    out = {f"{prefix}{k}_us": (float(fns[k](a)) if a.size else None) for k in STEP_STATS}
    out[f"{prefix}over_1ms"] = int((a > 1000.0).sum()) if a.size else None
    return out


def qp_counts(plan: Plan) -> tuple[dict[str, int] | None, np.ndarray]:
    """({source: steps} over the plan's steps, or None for a method that is not a QP;
    the backend's iteration counts of the steps that have one)."""
    K = plan.steps_completed
    src = plan.qp_source[:K]
    if not np.isfinite(src).any():
        return None, np.zeros(0)
    counts = {name: int(np.count_nonzero(src == i)) for i, name in enumerate(QP_SOURCES)}
    unknown = int(K - sum(counts.values()))
    if unknown:  # a step that stopped the run before the QP answered
        counts["none"] = unknown
    it = plan.qp_iterations[:K]
    return counts, it[np.isfinite(it)]


@contextmanager
def gc_frozen(gc_off: bool) -> Iterator[None]:
    """With ``gc_off``: collect, freeze the survivors and disable the collector inside."""
    if not gc_off:
        yield
        return
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


@contextmanager
def pinned_cpu(cpu: int | None) -> Iterator[None]:
    """The process runs on ``cpu`` alone inside (``os.sched_setaffinity``; child processes
    inherit it); the former CPU set is restored after."""
    if cpu is None:
        yield
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def conditions_label(pin_cpu: int | None, gc_off: bool) -> str:
    """``default``, or what was changed: ``cpu 1, gc off``."""
    parts = ([f"cpu {pin_cpu}"] if pin_cpu is not None else []) + (["gc off"] if gc_off else [])
    return ", ".join(parts) or "default"


def _time_runs(make, run_plan, repeats: int, warmup: int, gc_off: bool
               ) -> list[tuple[Plan, Any]]:
    """(plan, method) of every timed run, after ``warmup`` untimed ones."""
    runs = []
    for r in range(warmup + repeats):
        method = make()
        with gc_frozen(gc_off):
            plan = run_plan(method)
        if r >= warmup:
            runs.append((plan, method))
    return runs


def bench_case(scenario: Scenario, method_name: str, *, repeats: int = 5, warmup: int = 1,
               gc_off: bool = False, conditions: str = "default"
               ) -> tuple[dict[str, Any], np.ndarray]:
    """Time ``method_name`` on ``scenario``; returns (record, pooled per-step times in us)."""
    name, overrides = parse_method_spec(method_name)
    own = options_for(name, scenario.method.name, scenario.method.options)
    method_options = {**own, **overrides}
    make, run_plan, trajectory, n_joints = planner_for(scenario, name, method_options)
    runs = _time_runs(make, run_plan, repeats, warmup, gc_off)
    plan0, method0 = runs[0]
    time_ctrl = controller_for(scenario)
    with gc_frozen(gc_off):
        ctrl, ctrl_steps = time_ctrl(make(), plan0)
    K = plan0.steps_completed
    cat = np.concatenate
    build = cat([p.build_time_s[:p.steps_completed] for p, _ in runs]) * 1e6
    solve = cat([p.solve_time_s[:p.steps_completed] for p, _ in runs]) * 1e6
    loop = cat([p.loop_time_s[:p.steps_completed] for p, _ in runs]) * 1e6
    # the loop's steps that called a backend (neither the shortcut nor the warm set answered)
    called = cat([p.loop_time_s[:p.steps_completed][p.qp_source[:p.steps_completed] >= BACKEND]
                  for p, _ in runs]) * 1e6
    st = build + solve
    st = st[np.isfinite(st)]
    totals = [p.ik_time_s for p, _ in runs]
    counts, _ = qp_counts(plan0)
    iters = cat([qp_counts(p)[1] for p, _ in runs])

    def stat(a: np.ndarray, f: Callable[[np.ndarray], float]) -> float | None:
        a = a[np.isfinite(a)]
        return float(f(a)) if a.size else None

    total = float(np.median(totals))
    duration = float(trajectory.duration_s)
    paper = scenario.paper.computation_time_s if scenario.paper is not None else None
    paper_s = paper if (paper is not None and method_name == scenario.method.name) else None
    n_paper_steps = int(round(duration / scenario.ik.dt_s)) + 1
    rec = {
        "scenario": scenario.name, "method": method_name, "n_joints": n_joints,
        "status": plan0.final_status, "conditions": conditions, "steps": K,
        "repeats": repeats, **per_step_stats(st, ""),
        "p95_us": stat(st, lambda a: np.percentile(a, 95)),
        **per_step_stats(loop, "loop_"), **per_step_stats(ctrl, "ctrl_"),
        "ctrl_steps": ctrl_steps, **per_step_stats(called, "called_"),
        "called_steps": int(called.size) if counts else None,
        "build_median_us": stat(build, np.median), "solve_median_us": stat(solve, np.median),
        "qp_sources": counts,
        "qp_iterations_median": stat(iters, np.median) if counts else None,
        "qp_iterations_p99": stat(iters, lambda a: np.percentile(a, 99)) if counts else None,
        "total_s": total, "total_min_s": float(np.min(totals)),
        "total_max_s": float(np.max(totals)), "task_duration_s": duration,
        "real_time_factor": duration / total if total > 0 else None,
        "paper_s": paper_s,
        "ratio_to_paper": paper_s / total if (paper_s is not None and total > 0) else None,
        "paper_per_step_us": (paper_s / n_paper_steps * 1e6 if paper_s is not None else None),
        "options": _method_options(method0, scenario), "note": "",
    }
    return {k: rec[k] for k in RECORD_KEYS}, st


def placo_record(scenario: Scenario, *, repeats: int, warmup: int, gc_off: bool,
                 python: str | None, conditions: str = "default"
                 ) -> tuple[dict[str, Any], np.ndarray]:
    """The compiled reference line: placo's whole IK step on the scenario's robot and path
    (:mod:`uamqp.reports.placo_reference`); its status says why not when it cannot run."""
    rec: dict[str, Any] = {k: None for k in RECORD_KEYS}
    rec.update(scenario=scenario.name, method=placo_reference.LABEL, n_joints=scenario.n_joints,
               conditions=conditions, steps=0, repeats=repeats, options={},
               note=placo_reference.NOTE)
    try:
        case = placo_reference.placo_case(scenario, repeats=repeats, warmup=warmup,
                                          gc_off=gc_off)
    except placo_reference.NotApplicable as e:
        rec["status"] = f"not applicable: {e}"
        return rec, np.zeros(0)
    exe = python or sys.executable
    if not placo_reference.placo_python_ok(exe):
        rec["status"] = placo_reference.PLACO_HINT
        return rec, np.zeros(0)
    out = placo_reference.run_placo(case, exe)
    gap = float(np.abs(np.subtract(out["ee0_m"], case["ee0_m"])).max())
    if not gap <= 1e-9:  # the URDF written for placo is not the robot timed beside it
        rec["status"] = f"failed: placo's initial EE is {gap:.3g} m from uamqp's"
        return rec, np.zeros(0)
    st = np.concatenate([np.asarray(s, dtype=float) for s in out["step_time_s"]]) * 1e6
    loop = np.concatenate([np.asarray(s, dtype=float) for s in out["loop_time_s"]]) * 1e6
    rec.update(status="completed", steps=len(case["targets_m"]), **per_step_stats(st, ""),
               p95_us=float(np.percentile(st, 95)), **per_step_stats(loop, "loop_"),
               options={"placo": out["placo"], "pin": out["pin"],
                        "ee_error_max_m": out["ee_error_max_m"], "ee0_m": out["ee0_m"],
                        "python": exe})
    return rec, st


def bench_validation(scenario: Scenario) -> dict[str, Any]:
    """Wall time of the validation simulator per simulated second, on the plan of the
    scenario's own method (default simulator step)."""
    settings = scenario.simulation_settings()
    robot, th0, trajectory, payload = prepare(scenario)
    make, run_plan, _, _ = planner_for(scenario, scenario.method.name,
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


def check_conditions(pin_cpu: int | None, gc_off: bool, compare: bool,
                     placo_python: str | None) -> None:
    """``pin_cpu`` one of the CPUs this process may run on (or None), ``compare`` only with
    ``pin_cpu`` or ``gc_off``, ``placo_python`` (when given) an interpreter that imports placo.

    Raises:
        ParameterError: ``--pin-cpu``, ``--compare-conditions`` or ``--placo-python``.
    """
    allowed = sorted(os.sched_getaffinity(0))
    if pin_cpu is not None and (isinstance(pin_cpu, bool) or not isinstance(pin_cpu, int)
                                or pin_cpu not in allowed):
        raise ParameterError("--pin-cpu", pin_cpu, "one of the CPUs this process may run on: "
                             + ", ".join(map(str, allowed)))
    if compare and pin_cpu is None and not gc_off:
        raise ParameterError("--compare-conditions", True,
                             "with --pin-cpu N and/or --gc-off (the conditions to compare "
                             "with the default ones)")
    if placo_python is not None and not placo_reference.placo_python_ok(str(placo_python)):
        raise ParameterError("--placo-python", placo_python,
                             "a Python interpreter that runs and imports placo")


def _pairs(scenarios: Sequence[Scenario], methods: Sequence[str] | None, placo: bool,
           log: Log | None) -> list[tuple[Scenario, str | None]]:
    """(scenario, method spec) of every case; None is the scenario's placo line."""
    avail = available_methods()
    pairs: list[tuple[Scenario, str | None]] = []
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
        if placo and sc.model.is_spatial:
            pairs.append((sc, None))
    return pairs


def run_bench(scenarios: Sequence[Scenario], *, methods: Sequence[str] | None = None,
              repeats: int = 5, warmup: int = 1, validation: bool = True,
              pin_cpu: int | None = None, gc_off: bool = False,
              compare_conditions: bool = False, placo: bool = True,
              placo_python: str | None = None, log: Log | None = _stderr) -> dict[str, Any]:
    """Benchmark every (scenario, method) pair; returns the report (see module docstring).

    With ``compare_conditions`` every case is timed twice, under the default conditions and
    then under ``pin_cpu`` / ``gc_off``; the records say which (``conditions``).

    Raises:
        ParameterError: ``repeats`` not in 1 .. :data:`MAX_REPEATS` or ``warmup`` not in
            0 .. :data:`MAX_WARMUP` (each repeat is a whole run, its step times all kept);
            a bad ``pin_cpu``, ``compare_conditions`` or ``placo_python``
            (:func:`check_conditions`).
    """
    check_counts(repeats, warmup)
    check_conditions(pin_cpu, gc_off, compare_conditions, placo_python)
    label = conditions_label(pin_cpu, gc_off)
    runs = ([("default", None, False)] if compare_conditions else []) + [(label, pin_cpu,
                                                                          gc_off)]
    records: list[dict[str, Any]] = []
    samples: dict[str, list[np.ndarray]] = {}
    pairs = _pairs(scenarios, methods, placo, log)
    load = [os.getloadavg()[0]]
    for i, (sc, name) in enumerate(pairs):
        for cond, cpu, gc_flag in runs:
            if log:
                log(f"bench [{i + 1}/{len(pairs)}] {sc.name} {name or 'placo'} ({cond}) ...")
            with pinned_cpu(cpu):
                if name is None:
                    rec, st = placo_record(sc, repeats=repeats, warmup=warmup, gc_off=gc_flag,
                                           python=placo_python, conditions=cond)
                else:
                    rec, st = bench_case(sc, name, repeats=repeats, warmup=warmup,
                                         gc_off=gc_flag, conditions=cond)
            records.append(rec)
            if cond == label and st.size:
                samples.setdefault(rec["method"], []).append(st)
    load.append(os.getloadavg()[0])
    sims: list[dict[str, Any]] = []
    if validation:
        for sc in scenarios:
            if log:
                log(f"bench: validation simulator on {sc.name} ...")
            sims.append(bench_validation(sc))
    return {
        "machine": {**machine(), "packages": package_versions()},
        "settings": {"repeats": repeats, "warmup": warmup, "conditions": label,
                     "compare_conditions": compare_conditions,
                     "load_average_1min": {"start": load[0], "end": load[1]},
                     "timed": "IK phase only (plan_open_loop); step = build + solve, loop = "
                              "one step's start to the next's"},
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


def _sources(r: Mapping[str, Any]) -> str:
    """``shortcut/warm_set/backend/polish/fallback`` step counts of a QP record."""
    c = r.get("qp_sources")
    if not c:
        return "no momentum rows" if r["method"] == placo_reference.LABEL else "–"
    out = "/".join(str(c.get(k, 0)) for k in QP_SOURCES)
    return out + (f" (+{c['none']} unanswered)" if c.get("none") else "")


def _stats(r: Mapping[str, Any], prefix: str) -> str:
    return " | ".join(_f(r.get(f"{prefix}{k}_us")) for k in STEP_STATS)


def _count(r: Mapping[str, Any], prefix: str) -> str:
    """``<prefix>over_1ms`` of the samples of ``<prefix>``: a count, or – ."""
    n = r.get(f"{prefix}over_1ms")
    return "–" if n is None else str(n)


def _ik_table(records: Sequence[Mapping[str, Any]]) -> list[str]:
    lines = [
        "| scenario | method | step median | mean | p99 | p99.9 | max | loop median | mean | "
        "p99 | p99.9 | max | loop > 1 ms | build | solve | answered by "
        + "/".join(QP_SOURCES) + " | iterations median, p99 | total s [min–max] | RTF | "
        "×paper |",
        "|---|---|" + "---:|" * 15 + "---|---:|---:|"]
    for r in records:
        status = "" if r["status"] == "completed" else f" ({r['status']})"
        its = ("–" if r.get("qp_iterations_median") is None else
               f"{_f(r['qp_iterations_median'])}, {_f(r['qp_iterations_p99'])}")
        total = ("–" if r.get("total_s") is None else
                 f"{_f(r['total_s'])} [{_f(r['total_min_s'])}–{_f(r['total_max_s'])}]")
        lines.append(
            f"| {r['scenario']} | {r['method']}{status} | {_stats(r, '')} | "
            f"{_stats(r, 'loop_')} | {_count(r, 'loop_')} | {_f(r['build_median_us'])} | "
            f"{_f(r['solve_median_us'])} | {_sources(r)} | {its} | {total} | "
            f"{_f(r['real_time_factor'], '.1f')} | {_f(r['ratio_to_paper'], '.1f')} |")
    return lines


def _ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:.1f}x" if (a is not None and b) else "–"


def _backend_table(records: Sequence[Mapping[str, Any]]) -> list[str]:
    """Per QP record: the loop's p99 over DAQP's (same scenario, same conditions), and the
    loop over the steps that called the backend (past the shortcut and the warm set)."""
    daqp = {(r["scenario"], r.get("conditions")): r for r in records
            if r["method"] == "qp-daqp"}
    lines = [
        "", "## The QP backends: every step, and the steps that called the backend", "",
        "Whole loop per step, µs, of the runs above. A step past the KKT shortcut is first "
        "tried on the warm set (the last step's active set, solved exactly and certified as "
        "the step's optimum: docs/qp.md, *The warm set*); a backend is called only where that "
        "fails, i.e. where the active set changes. p99 ÷ DAQP's: the loop's p99 over qp-daqp's "
        "on the same scenario (the issue's target: at most 2x). The "
        "columns after it are the loop over the steps that called the backend (its own cost "
        "and its fallback's, for the named backend; DAQP's for qp-daqp): how a real-time "
        "loop fares on the steps where the active set changes.", "",
        "| scenario | method | loop p99 | p99 ÷ DAQP's | max | backend steps (all repeats) | "
        "their loop median | p99 | max | > 1 ms | their p99 ÷ DAQP's |",
        "|---|---|" + "---:|" * 9]
    for r in records:
        if not r.get("qp_sources"):
            continue
        d = daqp.get((r["scenario"], r.get("conditions")))
        lines.append(
            f"| {r['scenario']} | {r['method']} | {_f(r['loop_p99_us'])} | "
            f"{_ratio(r['loop_p99_us'], d and d['loop_p99_us'])} | "
            f"{_f(r['loop_max_us'])} | {r.get('called_steps')} | "
            f"{_f(r.get('called_median_us'))} | {_f(r.get('called_p99_us'))} | "
            f"{_f(r.get('called_max_us'))} | {_count(r, 'called_')} | "
            f"{_ratio(r.get('called_p99_us'), d and d.get('called_p99_us'))} |")
    return lines


def _controller_table(records: Sequence[Mapping[str, Any]]) -> list[str]:
    """The closed-loop controller's step next to the planner's loop, and pink's ÷ ours."""
    pink = {r["scenario"]: r for r in records if r["method"] == "pink"}
    lines = [
        "", "## Closed-loop controller step", "",
        "`ClosedLoopController.step` timed per call (measured q and v in, state update, "
        "momentum and zero-torque target, rows, solve, the arm rates out: what a robot's "
        "1 kHz loop calls), fed the plan's own states (q_k and the velocity that reached it), "
        "with a fresh method; next to the planner's whole loop, in µs. For the methods with a "
        "compiled step (as in the loop) the controller's step is one kernel call, "
        "`ControlStep.run`, plus the path's sample and the StepResult in Python, built from "
        "the kernel's numbers (docs/compiled-step.md, *The closed-loop controller's step*); "
        "the planner's loop runs its steps in one kernel call, so the controller pays a "
        "call, the sample and the result per step on top. pink ÷ ours: pink's "
        "median over ours in the same run (pink runs through the same loop and controller).",
        "",
        "| scenario | method | controller median | mean | p99 | p99.9 | max | > 1 ms | steps | "
        "loop median | pink ÷ ours, loop | pink ÷ ours, controller |",
        "|---|---|" + "---:|" * 10]
    for r in records:
        if r.get("ctrl_steps") is None:
            continue
        pk = pink.get(r["scenario"])
        lo = (_ratio(pk["loop_median_us"], r["loop_median_us"]) if pk and r is not pk else "–")
        ct = (_ratio(pk["ctrl_median_us"], r["ctrl_median_us"]) if pk and r is not pk else "–")
        lines.append(f"| {r['scenario']} | {r['method']} | {_stats(r, 'ctrl_')} | "
                     f"{_count(r, 'ctrl_')} | {r['ctrl_steps']} | {_f(r['loop_median_us'])} | "
                     f"{lo} | {ct} |")
    return lines


def _conditions_table(records: Sequence[Mapping[str, Any]], label: str) -> list[str]:
    """The whole loop per step under the default conditions and under ``label``."""
    default = {(r["scenario"], r["method"]): r for r in records
               if r.get("conditions") == "default"}
    lines = ["", f"## Default conditions vs {label}", "",
             "The same cases timed one after the other in this run: first as a plain process "
             f"(default), then {label} (see *Running the loop in real-time conditions*). Whole "
             "loop per step, µs.", "",
             "| scenario | method | loop median default | " + label + " | mean default | "
             + label + " | p99 default | " + label + " | p99.9 default | " + label
             + " | max default | " + label + " |",
             "|---|---|" + "---:|" * 10]
    for r in records:
        d = default.get((r["scenario"], r["method"]))
        if r.get("conditions") != label or d is None:
            continue
        cells = " | ".join(f"{_f(d.get(f'loop_{k}_us'))} | {_f(r.get(f'loop_{k}_us'))}"
                           for k in STEP_STATS)
        lines.append(f"| {r['scenario']} | {r['method']} | {cells} |")
    return lines


REALTIME_TEXT = [
    "", "## Running the loop in real-time conditions", "",
    "Two things make a Python control loop miss a 1 ms step that its median would meet: the "
    "scheduler moving or preempting the process, and Python's cyclic garbage collector "
    "pausing it to walk every tracked object. In your own loop:", "",
    "```python",
    "import gc, os",
    "os.sched_setaffinity(0, {1})  # this process runs on CPU 1 only (Linux)",
    "# ... build the robot, the method, the workspaces: everything allocated once ...",
    "gc.collect()   # collect what set-up left",
    "gc.freeze()    # move the survivors to a permanent generation: never scanned again",
    "gc.disable()   # no automatic collection inside the loop",
    "try:",
    "    for k in range(n_steps):",
    "        ...    # state update, method.solve, commit: reference counting still frees",
    "finally:",
    "    gc.enable()",
    "    gc.unfreeze()",
    "```", "",
    "or from the shell `taskset -c 1 python my_loop.py` (add `chrt -f 50` as root for a "
    "real-time scheduling class, and keep CPU 1 free of other work, e.g. `isolcpus=1` on "
    "the kernel command line). Reference counting still frees every array and result of a "
    "step with the collector off; only reference cycles wait for the next `gc.collect()`, "
    "which the loop can run where it has slack.", "",
    "`uamqp bench --pin-cpu N --gc-off` does both around every timed run (the placo worker "
    "inherits the CPU and freezes its own collector); `--compare-conditions` times every "
    "case first as a plain process and then under those conditions, in the same run, and "
    "adds the side-by-side table above. On a shared virtual machine pinning cannot keep "
    "other tenants off the physical core: the tails (p99.9, max) shrink less than on a "
    "dedicated, isolated core.", "",
    "Which step kernel ran (compiled or the numpy reference, `UAMQP_KERNEL`) is printed by "
    "the command; what the compiled kernel covers and its own before/after figures: "
    "[compiled-step.md](compiled-step.md)."]


def markdown(report: Mapping[str, Any], command: str, plot: str | None = None) -> str:
    """The Markdown page of a report."""
    m = report["machine"]
    pk = m.get("packages", {})
    settings = report["settings"]
    label = settings.get("conditions", "default")
    records = [r for r in report["records"] if r.get("conditions", "default") == label]
    lines = [
        "# Benchmarks", "", "Generated by", "", "```", command, "```", "",
        f"Machine: {m.get('cpu')}, {m.get('cores')} cores, {m.get('platform')}, "
        f"Python {m.get('python')}; " + ", ".join(f"{k} {v}" for k, v in pk.items()
                                                   if k != "python" and v != "not installed")
        + ".",
        f"Repeats: {settings['repeats']} timed after {settings['warmup']} warm-up run(s); "
        f"conditions: {label}. Only the IK phase is timed. Timings compare only within one "
        "run of this command (the same machine, the same load): never across pages or "
        "machines." + _load_line(settings), "",
        "## IK step and whole loop", "",
        "Step = build + solve of one control step as recorded by the method; loop = the whole "
        "planner loop per step, from one step's start to the next's (state update, rows, "
        "solve, momentum model, integration, recording): what a real-time loop pays per "
        "step. For gj, egj and the QP methods without limit objects the loop is the compiled "
        "whole step (one kernel call per run of steps; a QP step the KKT shortcut declines "
        "is solved in the kernel by its compiled DAQP for qp-daqp, and by the method's "
        "Python StepQp.solve and its backend for the other backends or where DAQP fails: "
        "docs/compiled-step.md, *The whole step* and *DAQP in the kernel*); pink's loop is "
        "the step-by-step route around pink's solve, so it includes uamqp's Python glue as "
        "well. The mean is shown because the QP loop is bimodal (shortcut steps and backend "
        "steps). Loop > 1 ms: how many loop steps of the timed repeats took longer than a "
        "1 kHz budget (preemption included). Median, mean, p99, p99.9 and max over "
        "every step of every timed repeat, in µs. "
        "Answered by: the steps of one run whose answer came from the KKT shortcut, the warm "
        "set (the last step's active set solved exactly, no backend called), the named "
        "backend itself, a polish of its iterate, or the fallback backend (a step answered by "
        "the fallback is never counted as the named backend's); iterations: the named "
        "backend's, over the steps it was called on. Total = median IK wall time of a repeat "
        "[min–max]; RTF = task duration / total; ×paper = the paper's MATLAB IK time / ours "
        "(only where the method is the paper's for that task).", "",
        f"**{placo_reference.LABEL}**: placo's whole IK step "
        "(kinematics + QP, C++) on the same robot (URDF written from uamqp's model), the same "
        "EE position path and task axes, the same joint position and velocity limits; the "
        "base is free and there are **no momentum rows** (no zero-reaction-torque row, no "
        "hover model), so it is a timing reference for a compiled IK step, not the same "
        "problem. It runs in its own interpreter, because placo 0.10.2 pins pin==3.8.0 "
        "(uamqp here runs on the pin above): `python -m venv .placo && .placo/bin/pip "
        "install placo==0.10.2`, then `uamqp bench ... --placo-python .placo/bin/python`; "
        "without it the line says so. Its step is timed in that process "
        "(`uamqp/reports/placo_worker.py`), pinned and with its collector off like ours "
        "under `--pin-cpu`/`--gc-off`.", "",
        *_ik_table(records),
        *_backend_table(records),
        *_controller_table(records),
    ]
    opts = {}
    for r in records:
        if r.get("options"):
            opts.setdefault(r["method"], r["options"])
    if opts:
        lines += ["", "Solver settings and tolerances:", ""]
        for name, o in opts.items():
            lines.append(f"- `{name}`: `{json.dumps(o, sort_keys=True)}`")
    if settings.get("compare_conditions"):
        lines += _conditions_table(report["records"], label)
    lines += _validation_lines(report)
    if plot:
        lines += ["", f"![per-step time distributions]({plot})"]
    lines += REALTIME_TEXT
    lines += _reading_notes(command)
    return "\n".join(lines)


def _load_line(settings: Mapping[str, Any]) -> str:
    la = settings.get("load_average_1min")
    if not la:
        return ""
    return (f" Load average (1 min) of the machine: {_f(la['start'])} at the start, "
            f"{_f(la['end'])} at the end of the timing (other work on the same cores).")


def _validation_lines(report: Mapping[str, Any]) -> list[str]:
    if not report.get("validation"):
        return []
    lines = ["", "## Validation simulator", "",
             "Wall time per simulated second at the scenario's simulator step (RK4, "
             "one run on the plan of the scenario's own method).", "",
             "| scenario | mode | dt s | simulated s | wall s | wall s / simulated s |",
             "|---|---|---:|---:|---:|---:|"]
    for s in report["validation"]:
        lines.append(f"| {s['scenario']} | {s['mode']} | {_f(s['dt_s'])} | "
                     f"{_f(s['simulated_s'])} | {_f(s['wall_s'])} | "
                     f"{_f(s['wall_s_per_simulated_s'])}"
                     + (f" ({s['note']})" if s.get("note") else "") + " |")
    return lines


def _reading_notes(command: str) -> list[str]:
    return ["", "## How to read these numbers", "",
            "- Medians are the figure to compare: a step takes a few microseconds, so one "
            "context switch or cache miss shows up in p99 and max, not in the median. "
            "p99.9/max say how often a 1 ms control budget could be missed, not how fast the "
            "algebra is.",
            "- QP rows: one strictly convex QP per step (docs/qp.md); build is the rows, "
            "box and objective, solve the backend call plus the answer check. Spatial rows "
            "(7-DOF and the shipped robots) run on the spatial core: their steps include "
            "the generic per-state kinematics and momentum (RobotState), the planar rows "
            "use the planar float path.",
            "- max includes preemption on this shared virtual machine and pauses of "
            "Python's garbage collector (see *Running the loop in real-time conditions*).",
            "- ×paper compares our whole IK phase with the MATLAB time the paper reports for "
            "the same task (a different machine, language and year); read it as an order of "
            "magnitude, not a ranking of hardware.",
            "- This machine may be shared: totals spread between repeats (see [min–max]); "
            "rerun with more `--repeats` when the spread is large. Nothing in the test "
            "suite asserts a timing.",
            f"- To get the same tables on your machine run the command at the top of this "
            f"page (`{command}`); it rewrites this file, `bench.json` and the plot. "
            "`uamqp bench` with no scenario times every shipped one (slow: tens of minutes).",
            ""]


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
