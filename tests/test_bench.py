"""`uamqp bench` on short scenarios: the report is well formed, the loop contains the step,
the QP sources count every step, the placo line is there or says why not, bad options are
refused (no timing is asserted)."""

import gc
import json
import math
import os

import numpy as np
import pytest

from uamqp.cli import main
from uamqp.scenarios.shipped import shipped_dir

SHORT = """\
name: short_line
model:
  n_joints: 3
initial:
  q_rad: [0.6, -1.7333]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.02, 0.01]
  half_duration_s: 0.5
  accel_time_s: 0.2
method:
  name: egj
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-4
paper:
  computation_time_s: 3.89
"""

NUM = (int, float)


@pytest.fixture
def report(tmp_path):
    sc = tmp_path / "short_line.yaml"
    sc.write_text(SHORT)
    out = tmp_path / "out"
    doc = tmp_path / "docs" / "benchmarks.md"
    plot = tmp_path / "docs" / "figures" / "bench.png"
    pytest.importorskip("daqp", reason="the dense extra provides qp-daqp")
    rc = main(["bench", str(sc), "--methods", "gj,egj,qp-daqp:max_iter=50",
               "--repeats", "2", "--out", str(out),
               "--doc", str(doc), "--plot", str(plot), "--quiet"])
    assert rc == 0
    assert plot.is_file() and plot.stat().st_size > 0
    return json.loads((out / "bench.json").read_text()), doc.read_text()


def test_report_schema(report):
    data, _ = report
    assert set(data) >= {"machine", "records", "validation", "settings", "command"}
    m = data["machine"]
    assert isinstance(m["cpu"], str) and isinstance(m["cores"], int)
    assert isinstance(m["python"], str) and isinstance(m["packages"], dict)
    assert "numpy" in m["packages"]
    recs = data["records"]
    assert [r["method"] for r in recs] == ["gj", "egj", "qp-daqp:max_iter=50"]
    assert recs[2]["options"]["max_iter"] == 50  # the override reached the QP
    for r in recs:
        assert r["scenario"] == "short_line"
        assert r["status"] == "completed"
        assert r["repeats"] == 2 and isinstance(r["steps"], int) and r["steps"] > 0
        for k in ("median_us", "p95_us", "p99_us", "p999_us", "max_us", "loop_median_us",
                  "loop_p99_us", "loop_p999_us", "loop_max_us", "build_median_us",
                  "solve_median_us", "total_s", "total_min_s", "total_max_s",
                  "task_duration_s", "real_time_factor"):
            assert isinstance(r[k], NUM) and math.isfinite(r[k]), k
        assert r["median_us"] <= r["p99_us"] <= r["p999_us"] <= r["max_us"]
        assert r["loop_median_us"] <= r["loop_p99_us"] <= r["loop_p999_us"] <= r["loop_max_us"]
        for k in ("over_1ms", "loop_over_1ms", "ctrl_over_1ms"):  # steps over a 1 kHz budget
            assert isinstance(r[k], int) and 0 <= r[k] <= r["steps"] * r["repeats"], k
        # the closed-loop controller, fed the plan's states, ran every step
        assert r["ctrl_steps"] == r["steps"]
        assert 0 < r["ctrl_median_us"] <= r["ctrl_p99_us"] <= r["ctrl_p999_us"] <= r["ctrl_max_us"]
        assert r["conditions"] == "default"
        assert isinstance(r["options"], dict)
    assert recs[0]["qp_sources"] is None and recs[1]["qp_sources"] is None  # exact methods
    qp = recs[2]["qp_sources"]
    assert set(qp) >= {"shortcut", "warm_set", "backend", "polish", "fallback"}
    assert sum(qp.values()) == recs[2]["steps"]  # every step answered by exactly one
    # the loop over the steps that called the backend: those of every timed repeat
    called = recs[2]["called_steps"]
    assert isinstance(called, int) and called <= recs[2]["steps"] * recs[2]["repeats"]
    assert (recs[2]["called_max_us"] is None) == (called == 0)
    assert recs[0]["called_steps"] is None  # an exact method has no backend
    gj, egj = recs[:2]
    # The paper figure belongs to the scenario's own method only.
    assert gj["paper_s"] is None and gj["ratio_to_paper"] is None
    assert egj["paper_s"] == 3.89 and isinstance(egj["ratio_to_paper"], NUM)
    (v,) = data["validation"]
    assert v["scenario"] == "short_line" and v["mode"] == "pid"
    for k in ("dt_s", "simulated_s", "wall_s", "wall_s_per_simulated_s"):
        assert isinstance(v[k], NUM), k


def test_markdown_page(report):
    data, doc = report
    assert "uamqp bench" in doc
    assert "| short_line | gj |" in doc and "| short_line | egj |" in doc
    assert "How to read these numbers" in doc
    assert "Validation simulator" in doc
    header = next(line for line in doc.splitlines() if line.startswith("| scenario | method"))
    for col in ("step median", "loop median", "p99.9", "max", "loop > 1 ms",
                "answered by shortcut/warm_set/backend/polish/fallback", "iterations median, p99"):
        assert col in header, col
    assert "## Running the loop in real-time conditions" in doc
    backends = doc[doc.index("## The QP backends"):doc.index("## Closed-loop controller step")]
    assert "| short_line | qp-daqp:max_iter=50 |" in backends and "p99 ÷ DAQP's" in backends
    ctrl = doc[doc.index("## Closed-loop controller step"):]
    for m in ("gj", "egj", "qp-daqp:max_iter=50"):
        assert f"| short_line | {m} |" in ctrl, m
    for how in ("gc.freeze()", "gc.disable()", "taskset -c 1", "os.sched_setaffinity",
                "--pin-cpu", "--gc-off", "compare only within one run"):
        assert how in doc, how


def test_default_methods_per_scenario():

    from uamqp.methods import known_method_names
    from uamqp.reports.bench import methods_for
    from uamqp.scenarios import load_scenario

    root = shipped_dir() / "paper"
    avail = ["trolley", "gj", "egj", "qp-osqp"]
    two = load_scenario(root / "s5_gj2_line.yaml", methods=known_method_names())
    assert methods_for(two, avail) == ["gj"]
    three = load_scenario(root / "s5_gj3_line.yaml", methods=known_method_names())
    assert methods_for(three, avail) == ["gj", "egj", "qp-osqp"]
    spatial = load_scenario(shipped_dir() / "spatial" / "arm7_egj_line.yaml")
    assert methods_for(spatial, avail + ["qp-daqp", "fixed-base"]) == [
        "egj", "gj", "qp-daqp", "fixed-base", "qp-osqp"]  # the same 3-D task, every way
    spatial_qp = load_scenario(shipped_dir() / "spatial" / "hextilt_qp_line.yaml")
    assert methods_for(spatial_qp, avail + ["qp-daqp", "qp-quadprog", "pink"]) == [
        "qp-daqp", "qp-osqp", "qp-quadprog", "pink"]  # every backend and pink, same robot
    trolley = load_scenario(root / "s4_trolley_ideal.yaml", methods=known_method_names())
    assert methods_for(trolley, avail) == ["trolley"]


def test_method_spec_overrides_and_bad_spec():
    from uamqp.errors import ParameterError
    from uamqp.reports.bench import parse_method_spec

    assert parse_method_spec("qp-daqp") == ("qp-daqp", {})
    assert parse_method_spec("qp-daqp:torque_mode=soft;max_iter=50") == (
        "qp-daqp", {"torque_mode": "soft", "max_iter": 50})
    with pytest.raises(ParameterError, match="--methods"):
        parse_method_spec("qp-daqp:kkt_shortcut")


# ------------------------------------------------------------------ the whole loop, the QP's
# sources, placo, the real-time conditions


def _short_arm7(tmp_path, seconds=0.2):
    src = (shipped_dir() / "spatial" / "arm7_qp_limits_circle.yaml").read_text()
    text = (src.replace("name: arm7_qp_limits_circle", "name: arm7_short")
            .replace("duration_s: 5.0", f"duration_s: {seconds}")
            # the circle shrunk with the time, so the rates stay those of the shipped case
            .replace("diameter_m: 0.10", f"diameter_m: {0.10 * seconds / 5.0:.6g}")
            .replace("accel_time_s: 0.4", "accel_time_s: 0.05"))
    path = tmp_path / "arm7_short.yaml"
    path.write_text(text)
    return path


def test_loop_contains_the_step_and_sources_count_every_step(tmp_path):
    """Plan.loop_time_s: each step's whole loop encloses its build + solve, and the loops add
    up to the IK wall time; Plan.qp_source names one source per QP step, none for EGJ."""
    from uamqp.methods import known_method_names, options_for
    from uamqp.reports.bench import QP_SOURCES, planner_for, qp_counts
    from uamqp.scenarios import load_scenario

    sc = load_scenario(_short_arm7(tmp_path), methods=known_method_names())
    for name in ("qp-daqp", "egj"):
        make, run, _, _ = planner_for(sc, name, options_for(name, sc.method.name,
                                                         sc.method.options))
        plan = run(make())
        K = plan.steps_completed
        assert plan.final_status == "completed" and K == len(plan.t)
        loop, step = plan.loop_time_s[:K], plan.build_time_s[:K] + plan.solve_time_s[:K]
        assert np.isfinite(loop).all() and (loop >= step).all()
        assert math.isclose(loop.sum(), plan.ik_time_s, rel_tol=1e-3)
        counts, iters = qp_counts(plan)
        if name == "egj":
            assert counts is None and np.isnan(plan.qp_source).all()
            continue
        src = plan.qp_source[:K]
        assert set(np.unique(src)) <= set(range(len(QP_SOURCES)))
        assert sum(counts.values()) == K and "none" not in counts
        assert counts["shortcut"] + counts["backend"] > 0
        assert (iters >= 0).all()


@pytest.fixture
def spatial_report(tmp_path):
    pytest.importorskip("daqp", reason="the dense extra provides qp-daqp")
    out = tmp_path / "out"
    doc = tmp_path / "bench.md"
    argv = ["bench", str(_short_arm7(tmp_path, 0.1)), "--methods", "qp-daqp", "--repeats",
            "1", "--warmup", "0", "--gc-off", "--compare-conditions", "--no-validation",
            "--out", str(out), "--doc", str(doc), "--plot", str(tmp_path / "p.png"),
            "--quiet"]
    placo_python = os.environ.get("UAMQP_PLACO_PYTHON")  # an interpreter with placo
    if placo_python:
        argv += ["--placo-python", placo_python]
    assert main(argv) == 0
    return json.loads((out / "bench.json").read_text()), doc.read_text()


def test_placo_line_and_conditions(spatial_report):
    from uamqp.reports.placo_reference import LABEL, PLACO_HINT

    data, doc = spatial_report
    recs = data["records"]
    assert [(r["method"], r["conditions"]) for r in recs] == [
        ("qp-daqp", "default"), ("qp-daqp", "gc off"), (LABEL, "default"), (LABEL, "gc off")]
    assert data["settings"]["conditions"] == "gc off"
    for r in recs[2:]:
        assert r["qp_sources"] is None and "no momentum rows" in r["note"]
        if r["status"] == "completed":
            for k in ("median_us", "p99_us", "p999_us", "max_us", "loop_median_us",
                      "loop_p99_us", "loop_p999_us", "loop_max_us"):
                assert isinstance(r[k], NUM) and math.isfinite(r[k]), k
            assert r["steps"] == recs[0]["steps"]  # the same path, step for step
            assert r["options"]["ee_error_max_m"] < 1e-4  # placo tracks the same task
        else:
            assert r["status"] == PLACO_HINT and "pip install placo" in r["status"]
            assert r["median_us"] is None
    assert f"| arm7_short | {LABEL}" in doc and "no momentum rows" in doc
    assert "## Default conditions vs gc off" in doc
    assert "| arm7_short | qp-daqp |" in doc.split("## Default conditions vs gc off")[1]


def test_robot_urdf_is_the_same_robot():
    """The URDF given to placo rebuilds uamqp's kinematics: the EE pose at random
    configurations agrees to 1e-12 (the same joints, axes, placements and limits)."""
    import pinocchio as pin

    from uamqp.reports.placo_reference import EE_LINK, NotApplicable, robot_urdf
    from uamqp.robot.library import robots_available
    from uamqp.scenarios import load_scenario

    rng = np.random.default_rng(15)
    names = ["arm7_qp_limits_circle", "paper_counterweight_reach"]  # unaligned axes, prismatic
    if robots_available():
        names.append("hextilt_qp_line")  # a URDF robot, JointModelRZ joints
    for name in names:
        robot = load_scenario(shipped_dir() / "spatial" / f"{name}.yaml").build_robot()
        model = pin.buildModelFromXML(robot_urdf(robot), pin.JointModelFreeFlyer())
        data, ref = model.createData(), robot.model.createData()
        fid = model.getFrameId(EE_LINK)
        for j in robot.arm:
            k = model.getJointId(j.name)
            assert model.lowerPositionLimit[model.idx_qs[k]] == j.q_min
            assert model.velocityLimit[model.idx_vs[k]] == j.dq_max
        for _ in range(5):
            theta = rng.uniform(robot.q_min, robot.q_max)
            q_ref = robot.configuration(theta)
            q_ref[:3] = rng.normal(size=3)
            q_ref[3:7] = pin.Quaternion(pin.exp3(rng.normal(size=3))).coeffs()
            pin.framesForwardKinematics(robot.model, ref, q_ref)
            q = pin.neutral(model)
            q[:7] = pin.SE3ToXYZQUAT(ref.oMi[robot.uav_joint])
            for j in robot.arm:
                q[model.idx_qs[model.getJointId(j.name)]] = q_ref[j.idx_q]
            pin.framesForwardKinematics(model, data, q)
            assert np.allclose(data.oMf[fid].homogeneous, ref.oMf[robot.ee_frame].homogeneous,
                               atol=1e-12)
    planar = load_scenario(shipped_dir() / "paper" / "s5_gj3_line.yaml").build_robot()
    with pytest.raises(NotApplicable, match="free-flying base"):
        robot_urdf(planar)


def test_gc_and_cpu_conditions_are_restored():
    from uamqp.reports.bench import conditions_label, gc_frozen, pinned_cpu

    cpus = os.sched_getaffinity(0)
    frozen = gc.get_freeze_count()
    with gc_frozen(True):
        assert not gc.isenabled()
    assert gc.isenabled() and gc.get_freeze_count() == frozen
    cpu = min(cpus)
    with pinned_cpu(cpu):
        assert os.sched_getaffinity(0) == {cpu}
    assert os.sched_getaffinity(0) == cpus
    assert conditions_label(None, False) == "default"
    assert conditions_label(cpu, True) == f"cpu {cpu}, gc off"


@pytest.mark.parametrize("extra,flag", [
    (["--pin-cpu", "4096"], "--pin-cpu = 4096 is invalid: expected one of the CPUs"),
    (["--pin-cpu", "-1"], "--pin-cpu = -1 is invalid"),
    (["--compare-conditions"], "--compare-conditions = True is invalid: expected with "
                               "--pin-cpu N and/or --gc-off"),
    (["--placo-python", "/no/such/python"], "--placo-python = '/no/such/python' is invalid: "
                                            "expected a Python interpreter that runs and "
                                            "imports placo"),
])
def test_bad_timing_options_are_refused(tmp_path, capsys, monkeypatch, extra, flag):
    import uamqp.reports.bench as bench

    def never(*a, **k):
        raise AssertionError("a case was timed")

    monkeypatch.setattr(bench, "bench_case", never)
    sc = tmp_path / "sc.yaml"
    sc.write_text(SHORT)
    assert main(["bench", str(sc), "--out", str(tmp_path / "b"), "--doc", "", *extra]) == 2
    assert flag in capsys.readouterr().err


@pytest.mark.parametrize("info,source,iterations", [
    ({"qp_source": 3.0, "qp_iterations": 7.0}, "polish", 7.0),  # the formulation's keys
    ({"qp_source": 1.0, "qp_iterations": float("nan")}, "warm_set", None),
    ({"qp_shortcut": 0.0, "qp_fallback": 1.0}, "fallback", None),  # the keys before them
    ({"qp_shortcut": 1.0, "qp_fallback": 0.0}, "shortcut", None),
])
def test_planner_records_the_step_answer_source(tmp_path, info, source, iterations):
    """Plan.qp_source / qp_iterations come from each step's StepResult.info, either key set."""
    from uamqp.methods import known_method_names, options_for
    from uamqp.reports.bench import planner_for, qp_counts
    from uamqp.scenarios import load_scenario

    sc = load_scenario(_short_arm7(tmp_path, 0.1), methods=known_method_names())
    make, run, _, _ = planner_for(sc, "egj", options_for("egj", "egj", {}))
    method = make()
    exact = method.solve

    def solve(*args, **kwargs):
        res = exact(*args, **kwargs)
        res.info.update(info)
        return res

    method.solve = solve
    plan = run(method)
    counts, iters = qp_counts(plan)
    assert counts[source] == plan.steps_completed == sum(counts.values())
    if iterations is None:
        assert iters.size == 0
    else:
        assert iters.size == plan.steps_completed and (iters == iterations).all()


def test_the_plot_goes_beside_the_doc_by_default(tmp_path, monkeypatch):
    """Without --plot, the figure is written to figures/ beside --doc (docs/figures/ for the
    default docs/benchmarks.md), never into another folder of the working directory."""
    monkeypatch.chdir(tmp_path)
    sc = tmp_path / "short_line.yaml"
    sc.write_text(SHORT)
    doc = tmp_path / "elsewhere" / "b.md"
    rc = main(["bench", str(sc), "--methods", "gj", "--repeats", "1", "--warmup", "0",
               "--out", str(tmp_path / "out"), "--doc", str(doc), "--no-validation",
               "--no-placo", "--quiet"])
    assert rc == 0
    assert (tmp_path / "elsewhere" / "figures" / "bench_step_times.png").is_file()
    assert not (tmp_path / "docs").exists()
    assert "figures/bench_step_times.png" in doc.read_text()


def test_without_a_doc_the_page_and_plot_go_into_the_results(tmp_path, monkeypatch):
    """No --doc: OUT/benchmarks.md with the plot beside it; nothing else in the working
    directory (a checkout's docs/benchmarks.md is rewritten only with --docs)."""
    monkeypatch.chdir(tmp_path)
    sc = tmp_path / "short_line.yaml"
    sc.write_text(SHORT)
    out = tmp_path / "out"
    rc = main(["bench", str(sc), "--methods", "gj", "--repeats", "1", "--warmup", "0",
               "--out", str(out), "--no-validation", "--no-placo", "--quiet"])
    assert rc == 0
    page = (out / "benchmarks.md").read_text()
    assert "](bench_step_times.png)" in page and (out / "bench_step_times.png").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "short_line.yaml"]


def test_the_steps_over_a_1ms_budget_are_counted():
    from uamqp.reports.bench import per_step_stats

    got = per_step_stats(np.array([1.0, 999.0, 1000.0, 1000.5, np.nan, 5000.0]), "loop_")
    assert got["loop_over_1ms"] == 2 and got["loop_max_us"] == 5000.0
    assert per_step_stats(np.array([np.nan]), "")["over_1ms"] is None
