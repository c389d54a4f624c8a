"""``uamqp reproduce``: every paper scenario, ours beside the paper's figures, as Markdown.

Each case is run as the paper did (open-loop IK, explicit Euler, dt = 1 ms, no feedback,
validated in the independent simulator), then, beyond the paper, with the drift-removing
options (Heun integration of the internal model; and a closed loop with EE feedback).
The verdict of every figure is computed here from the claim's kind (an upper bound such as
"smaller than 8e-5 m", a lower bound, or an approximate value); the reason for every
difference comes from ``REASONS`` below, written after studying the runs, and the table says
when a case has no written reason.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uamqp.errors import ScenarioError
from uamqp.methods import known_method_names
from uamqp.provenance import machine, package_versions
from uamqp.reports.formatting import fmt
from uamqp.reports.output import results_folder, write_text_file
from uamqp.reports.progress import Progress
from uamqp.reports.results import write_results
from uamqp.runner import run_scenario
from uamqp.scenarios import Scenario, load_scenario
from uamqp.workers import bounded_jobs, stop_pool, worker_pool

# Paper order of the cases (Secs. 4.2, 4.3, 5.2, 6.2, 7.3).
ORDER = ["s4_trolley_ideal", "s4_trolley_pid", "s5_gj2_line", "s5_gj3_line", "s5_gj3_circle",
         "s6_egj_line", "s6_egj_circle", "s7_gj_load", "s7_egj_load"]
CLOSED_GAIN = 50.0  # 1/s, EE feedback of the closed-loop reruns

METRICS = [
    ("max_ee_error_m", "max EE error [m]"),
    ("max_base_dx_m", "max base |dx| [m]"),
    ("max_base_dz_m", "max base |dz| [m]"),
    ("max_base_phi_rad", "max base |phi| [rad]"),
    ("max_reaction_torque_Nm", "max reaction torque [N m]"),
]

# Kind of each claim the paper makes ("upper": "smaller than", "lower": "bigger than",
# "approx": "about" / "up to"); default "upper".
KINDS: dict[tuple[str, str], str] = {
    ("s4_trolley_ideal", "max_base_dx_m"): "approx",
    ("s4_trolley_ideal", "max_reaction_torque_Nm"): "approx",
    ("s4_trolley_pid", "max_ee_error_m"): "approx",
    ("s4_trolley_pid", "max_base_dx_m"): "approx",
    ("s5_gj2_line", "max_base_dx_m"): "lower",
    ("s5_gj3_circle", "max_base_dx_m"): "approx",
    ("s5_gj3_circle", "max_base_dz_m"): "lower",
    ("s6_egj_circle", "max_base_dz_m"): "approx",
    ("s7_gj_load", "max_reaction_torque_Nm"): "approx",
    ("s7_gj_load", "max_base_dx_m"): "approx",
}

EULER = ("The paper-mode IK integrates its momentum model with explicit Euler at 1 ms; its "
         "O(dt) drift is the whole error (the Heun rerun below removes it), so the exact value "
         "depends on integration details the paper does not give.")
REASONS: dict[tuple[str, str], str] = {
    ("s5_gj2_line", "max_ee_error_m"): EULER,
    ("s5_gj3_line", "max_ee_error_m"): EULER,
    ("s5_gj3_circle", "max_ee_error_m"): EULER,
    ("s6_egj_line", "max_ee_error_m"): EULER,
    ("s6_egj_line", "max_base_phi_rad"): EULER,
    ("s4_trolley_pid", "max_ee_error_m"):
        "Same failure mode (the EE error is the UAV's horizontal drift); the magnitude depends "
        "on the start pose, which the paper shows only in a figure.",
    ("s4_trolley_pid", "max_base_dx_m"):
        "Same failure mode; the drift magnitude depends on the start pose.",
    ("s5_gj3_circle", "max_base_dz_m"):
        "Our circle direction and start pose are our own (the paper gives them only in "
        "figures); the vertical motion follows the arm's vertical CoG motion, which they set.",
    ("s6_egj_circle", "max_base_dz_m"):
        "Vertical motion follows the arm CoG's vertical travel, set by our own start pose and "
        "circle direction.",
    ("s7_gj_load", "max_reaction_torque_Nm"):
        "Start pose is our own; GJ's torque is set by how far the arm CoG swings sideways in "
        "the first second, which depends on it.",
    ("s7_gj_load", "max_base_dx_m"):
        "Follows from the smaller torque peak with our start pose (same qualitative motion).",
}


@dataclass
class CaseResult:
    scenario: Scenario
    paper_mode: dict[str, Any]
    heun: dict[str, Any] | None
    closed: dict[str, Any] | None


def verdict(kind: str, ours: float | None, paper: float) -> str:
    if ours is None:
        return "not measured"
    if kind == "upper":
        if ours <= paper:
            return "meets bound"
        return "within 3x" if ours <= 3 * paper else (
            "same order" if ours <= 10 * paper else "differs")
    if kind == "lower":
        if ours >= paper:
            return "meets bound"
        return "within 3x" if ours >= paper / 3 else "differs"
    r = ours / paper if paper else float("inf")
    if 0.5 <= r <= 2.0:
        return "matches"
    return "same order" if 0.1 <= r <= 10 else "differs"


def _variant(sc: Scenario, **ik: Any) -> Scenario:
    return sc.model_copy(update={"ik": sc.ik.model_copy(update=ik)})


def speed_ratio(reference_s: float, ours_s: float | None) -> str:
    """``2.3x faster`` when ours is shorter, ``0.8x: slower`` when it is longer (the ratio
    reference / ours either way), ``-`` when not measured."""
    if not ours_s or ours_s <= 0:
        return "-"
    r = reference_s / ours_s
    return f"{r:.2g}x faster" if r >= 1 else f"{r:.2g}x: slower"


def _case_table(case: CaseResult) -> list[str]:
    sc, m = case.scenario, case.paper_mode
    paper = sc.paper.model_dump() if sc.paper is not None else {}
    sym = {"upper": "< ", "lower": "> ", "approx": "~ "}
    lines = ["| figure | paper | ours (paper mode) | verdict | reason |", "|---|---|---|---|---|"]
    for key, label in METRICS:
        pv = paper.get(key)
        ours = m.get(key)
        if pv is None:
            lines.append(f"| {label} | (not reported) | {fmt(ours)} | - | |")
            continue
        kind = KINDS.get((sc.name, key), "upper")
        v = verdict(kind, ours, pv)
        reason = ""
        if v not in ("meets bound", "matches"):
            reason = REASONS.get((sc.name, key), "no reason written yet: investigate")
            if reason is EULER and case.heun is not None:
                reason += f" With Heun: {fmt(case.heun.get(key))}."
        lines.append(f"| {label} | {sym[kind]}{fmt(pv)} | {fmt(ours)} | {v} | {reason} |")
    pt = paper.get("computation_time_s")
    ik = m.get("ik_time_s")
    if pt:
        lines.append(f"| IK computation time [s] | {pt:.3g} (MATLAB) | {fmt(ik)} (Python) | "
                     f"{speed_ratio(pt, ik)} | timing on this machine; see docs/benchmarks.md |")
    return lines


def _beyond_table(cases: list[CaseResult]) -> list[str]:
    lines = ["| case | paper mode EE error [m] | Heun open loop EE error [m] | "
             "Heun torque [N m] | closed loop + feedback EE error [m] | "
             "closed-loop torque [N m] | <= 1e-5 m? |",
             "|---|---|---|---|---|---|---|"]
    for c in cases:
        h = c.heun or {}
        cl = c.closed or {}
        best = min((x for x in (h.get("max_ee_error_m"), cl.get("max_ee_error_m"))
                    if x is not None), default=None)
        ok = "-" if best is None else ("yes" if best <= 1e-5 else "no")
        lines.append(
            f"| {c.scenario.name} | {fmt(c.paper_mode.get('max_ee_error_m'))} | "
            f"{fmt(h.get('max_ee_error_m'))} | {fmt(h.get('max_reaction_torque_Nm'))} | "
            f"{fmt(cl.get('max_ee_error_m'))} | {fmt(cl.get('max_reaction_torque_Nm'))} | "
            f"{ok} |")
    return lines


def render(cases: list[CaseResult], command: str, figures_rel: str | None,
           elapsed_s: float) -> str:
    ver = package_versions()
    mach = machine()
    out = [
        "# Reproduction of Pasetto, Vyas & Cocuzza (2022)",
        "",
        f"Generated by `{command}` in {elapsed_s:.0f} s on {mach['cpu']} ({mach['cores']} "
        f"cores), Python {ver['python']}, pin {ver['pin']}, numpy {ver['numpy']}. "
        "Do not edit by hand.",
        "",
        "Every figure below comes from the independent validation simulator "
        "(`uamqp.simulation`, RK4 at 1e-4 s on Pinocchio's rigid-body algorithms) replaying "
        "the joint trajectory that the IK produced, as the paper replays its MATLAB joint "
        "velocities in ADAMS. *Paper mode* is the paper's procedure: open-loop IK on its own "
        "momentum model, explicit Euler, dt = 1 ms, no feedback. Bounds the paper states as "
        "'smaller than' are marked <, 'bigger than' >, approximate values ~. The initial "
        "configurations and the circle direction are our own (docs/conventions.md), so "
        "magnitudes that depend on them may differ; the verdict says how the number compares "
        "and the reason column explains every difference.",
        "",
    ]
    egj = {c.scenario.name: c for c in cases}
    for c in cases:
        sc = c.scenario
        p = sc.paper
        out += [f"## {sc.name}: {p.section if p else ''} {p.figures if p else ''}".rstrip(),
                "", sc.description.strip(), "",
                f"Method `{sc.method.name}`, validation `{sc.validation.mode}`, status "
                f"`{c.paper_mode.get('status')}`, scenario digest `{sc.digest()}`.", ""]
        out += _case_table(c)
        if p is not None and p.notes:
            out += ["", f"*Paper:* {p.notes.strip()}"]
        if figures_rel:
            out += ["", f"![{sc.name} strobe]({figures_rel}/{sc.name}_strobe.png)",
                    f"![{sc.name} time series]({figures_rel}/{sc.name}_time_series.png)"]
        out.append("")
    # Cross-case claims of the paper.
    gj, eg = egj.get("s5_gj3_line"), egj.get("s6_egj_line")
    out += ["## Cross-case claims", ""]
    if gj and eg:
        r = gj.paper_mode["max_reaction_torque_Nm"] / max(eg.paper_mode[
            "max_reaction_torque_Nm"], 1e-300)
        out.append(f"- Sec. 6.2: EGJ torque on the 3-DOF line is **{r:.0f}x** smaller than GJ's "
                   f"({eg.paper_mode['max_reaction_torque_Nm']:.3g} vs "
                   f"{gj.paper_mode['max_reaction_torque_Nm']:.3g} N m); the paper says four "
                   "orders of magnitude.")
    gl, el = egj.get("s7_gj_load"), egj.get("s7_egj_load")
    if gl and el:
        r = gl.paper_mode["max_reaction_torque_Nm"] / max(el.paper_mode[
            "max_reaction_torque_Nm"], 1e-300)
        out.append(f"- Sec. 7.3: EGJ torque in load picking is **{r:.0f}x** smaller than GJ's; "
                   "the paper says two orders of magnitude.")
    tp = egj.get("s4_trolley_pid")
    if tp:
        out.append(f"- Sec. 4.3: the trolley IK under PID fails to track: EE error "
                   f"{tp.paper_mode['max_ee_error_m']:.3g} m (paper 1.3 m).")
    out += ["", "## Beyond the paper: removing the open-loop drift", "",
            "Same cases, same validation simulator. *Heun*: the internal momentum model is "
            "integrated with Heun's second-order method (`ik.integrator: heun`). *Closed "
            "loop*: the controller reads the simulated state every 1 ms step (momentum from "
            "the measured velocities) with EE feedback "
            f"{CLOSED_GAIN:g} 1/s (`ik.loop: closed`, `ik.ee_feedback_gain_per_s: "
            f"{CLOSED_GAIN:g}`). In closed loop the joint rates are held over "
            "each 1 ms step (an ideal velocity servo), which adds torque pulses of zero mean; "
            "that is why its torque is larger than open loop's. The trolley under PID is left "
            "out of the target: its model ignores the base rotation that the PID allows.", ""]
    out += _beyond_table(cases)
    out += ["", "## Provenance", "", "```", json.dumps({"versions": ver, "machine": mach},
                                                       indent=2), "```", ""]
    return "\n".join(out)


def _run_case(path: Path, out_dir: Path, fig_dir: Path, plots: bool, beyond: bool,
              label: str, progress_enabled: bool) -> CaseResult:
    """One paper case: paper mode (results folder + figures) and the beyond-paper reruns."""
    sc = load_scenario(path, methods=known_method_names())
    run = run_scenario(sc, progress=Progress(label, progress_enabled))
    paths = write_results(run, out_dir / sc.name, plots=plots)
    if plots:
        fig_dir.mkdir(parents=True, exist_ok=True)
        for role in ("strobe", "time_series"):
            shutil.copyfile(paths[role], fig_dir / f"{sc.name}_{role}.png")
    heun = closed = None
    if beyond:
        heun = run_scenario(_variant(sc, integrator="heun"),
                            progress=Progress(label + " heun", progress_enabled)).summary
        closed = run_scenario(
            _variant(sc, loop="closed", ee_feedback_gain_per_s=CLOSED_GAIN),
            progress=Progress(label + " closed", progress_enabled)).summary
    return CaseResult(sc, run.summary, heun, closed)


def reproduce(paper_dir: Path, *, out_dir: Path, doc_path: Path, plots: bool = True,
              beyond: bool = True, progress_enabled: bool = True, jobs: int = 1
              ) -> list[CaseResult]:
    """Run every scenario in ``paper_dir``, write results under ``out_dir`` (one results
    folder, whole or not at all) and the report.

    ``jobs`` > 1 runs the cases in that many worker processes (each case is independent).

    Raises:
        ScenarioError: ``paper_dir`` holds no scenario file.
        OutputError: ``out_dir`` or ``doc_path`` cannot be written.
    """
    t0 = time.perf_counter()
    fig_dir = doc_path.parent / "figures"
    files = sorted(Path(paper_dir).glob("*.yaml"),
                   key=lambda p: (ORDER.index(p.stem) if p.stem in ORDER else len(ORDER), p.stem))
    if not files:
        raise ScenarioError(str(paper_dir), [("<file>", "no scenario files (*.yaml) found: "
                                              "nothing to reproduce")])
    cmd = "uamqp reproduce" + ("" if plots else " --no-plots") + (
        "" if beyond else " --paper-only") + (f" --jobs {jobs}" if jobs > 1 else "")
    with results_folder(out_dir, "reproduce") as tmp:
        cases = _run_cases(files, tmp, _within(fig_dir, out_dir, tmp), plots, beyond,
                           progress_enabled, jobs, t0)
        (tmp / "reproduction.json").write_text(json.dumps(
            [{"scenario": c.scenario.name, "paper_mode": c.paper_mode, "heun": c.heun,
              "closed": c.closed} for c in cases], indent=2), encoding="utf-8")
        text = render(cases, cmd, "figures" if plots else None, time.perf_counter() - t0)
        write_text_file(_within(doc_path, out_dir, tmp), text)
    return cases


def _within(path: Path, out_dir: Path, tmp: Path) -> Path:
    """``path``, or its place in ``tmp`` when it lies inside ``out_dir`` (which ``tmp``
    replaces as a whole)."""
    try:
        return tmp / Path(path).resolve().relative_to(Path(out_dir).resolve())
    except ValueError:
        return Path(path)


def _run_cases(files: list[Path], out_dir: Path, fig_dir: Path, plots: bool, beyond: bool,
               progress_enabled: bool, jobs: int, t0: float) -> list[CaseResult]:
    """Every case, in order, in this process or in ``jobs`` worker processes."""
    args = [(path, out_dir, fig_dir, plots, beyond, f"[{i}/{len(files)}] {path.stem}",
             progress_enabled and jobs <= 1) for i, path in enumerate(files, 1)]
    if jobs <= 1:
        return [_run_case(*a) for a in args]

    cases = []
    pool, finished = worker_pool(bounded_jobs(jobs, len(args))), False
    try:
        futures = [pool.submit(_run_case, *a) for a in args]
        for a, fut in zip(args, futures):
            cases.append(fut.result())
            if progress_enabled:
                sys.stderr.write(f"{a[5]}: done ({time.perf_counter() - t0:.0f} s)\n")
        finished = True
    finally:
        stop_pool(pool, finished)
    return cases
