"""Issue 17, sweeps and bounded resources (H2-H5, T1, T2, U7, U8): workers die with their
parent, Ctrl-C is one line and exit 130, a damaged case record is rerun, --jobs / --repeats
bounded, validation of large sweeps once per distinct model with progress, one line per
problem with its count."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import test_sweep

from uamqp.cli import main
from uamqp.errors import OutputError, ParameterError, ScenarioError
from uamqp.scenarios.shipped import shipped_dir
from uamqp.sweeps import load_sweep, run_sweep
from uamqp.workers import MAX_JOBS, bounded_jobs

ROOT = Path(__file__).resolve().parents[1]
PAPER_LINE = shipped_dir() / "paper" / "s6_egj_line.yaml"
ARM7 = shipped_dir() / "spatial" / "arm7_egj_line.yaml"
SHORT = {"trajectory.half_duration_s": 0.3, "trajectory.accel_time_s": 0.1}


def write_sweep(tmp_path: Path, axes: dict, **kw) -> Path:
    """tests/test_sweep.py's sweep file, with this file's shorter line."""
    return test_sweep.write_sweep(tmp_path, axes, short=SHORT, **kw)


TWO = {"validation.model.ee_payload_kg": [0.0, 0.05]}


# ----------------------------------------------------------------- H2, T1: worker processes

PARENT = """
import os, sys, time
import uamqp.sweeps.execute as ex
marks = sys.argv[3]
def slow(sc, plots, trajectories):
    open(os.path.join(marks, str(os.getpid())), "w").close()
    time.sleep(120)
ex.run_case = slow
from uamqp.cli import main
sys.exit(main(["sweep", sys.argv[1], "--out", sys.argv[2], "--jobs", "2", "--quiet"]))
"""


def start_parent(tmp_path: Path) -> tuple[subprocess.Popen, list[int]]:
    """A ``uamqp sweep --jobs 2`` whose cases sleep; returns it once its workers run a case
    (their pids)."""
    marks = tmp_path / "marks"
    marks.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-c", PARENT, str(write_sweep(tmp_path, TWO)), str(tmp_path / "out"),
         str(marks)], env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, start_new_session=True)
    want = min(2, os.cpu_count() or 1)
    deadline = time.monotonic() + 60
    while len(list(marks.iterdir())) < want:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, "the workers never started a case"
        time.sleep(0.1)
    return proc, [int(p.name) for p in marks.iterdir()]


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def wait_gone(pids: list[int], seconds: float = 45.0) -> list[int]:
    deadline = time.monotonic() + seconds
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return [p for p in pids if alive(p)]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_H2_workers_exit_when_the_parent_is_killed(tmp_path):
    proc, workers = start_parent(tmp_path)
    try:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        assert wait_gone(workers) == []
        ready, _, _ = select.select([proc.stdout], [], [], 10)  # EOF: no one holds the pipe
        assert ready and proc.stdout.read() == b""
    finally:
        for p in workers:
            if alive(p):
                os.kill(p, signal.SIGKILL)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_T1_ctrl_c_is_one_line_and_exit_130(tmp_path):
    proc, workers = start_parent(tmp_path)
    try:
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends: the whole process group
        _, err = proc.communicate(timeout=90)
        assert proc.returncode == 130
        lines = err.decode().strip().splitlines()
        assert len(lines) == 1, lines
        assert lines[0].startswith("uamqp: interrupted: 0 of 2 cases are done under ")
        assert "run the same command again to resume" in lines[0]
        assert wait_gone(workers) == []
    finally:
        for p in workers:
            if alive(p):
                os.kill(p, signal.SIGKILL)


def test_H2_workers_of_a_fork_server_still_run_their_tasks():
    """The worker's parent is then the fork server, not this process: the initializer must
    watch this process instead of exiting."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from uamqp.workers import die_with_parent

    with ProcessPoolExecutor(1, mp_context=mp.get_context("forkserver"),
                             initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
        assert pool.submit(os.getpid).result(timeout=60) != os.getpid()


# ----------------------------------------------------------------------- T2: damaged record


@pytest.mark.parametrize("damage", ['{"scenario": "s6_egj', "[1, 2]", ""])
def test_T2_a_damaged_case_summary_is_rerun_with_a_line_naming_it(tmp_path, caplog, damage):
    path = write_sweep(tmp_path, TWO)
    out = tmp_path / "out"
    run_sweep(path, out, progress=False, plots=False)
    before = (out / "sweep.csv").read_text()
    victim = sorted((out / "cases").iterdir())[0] / "summary.json"
    victim.write_text(damage)
    caplog.clear()
    sr = run_sweep(path, out, progress=False, plots=False)
    assert sr.skipped.count(True) == 1
    err = caplog.text  # a library message: a warning of the uamqp.sweeps logger
    assert f"{victim} is damaged" in err and "the case runs again" in err
    assert (out / "sweep.csv").read_text() == before


# ------------------------------------------------------------------------- H3, H4: bounds


def test_H3_jobs_is_capped_at_the_cases_and_the_cores(tmp_path):
    sr = run_sweep(write_sweep(tmp_path, TWO), tmp_path / "out", jobs=MAX_JOBS,
                   progress=False, plots=False)
    assert sr.workers == min(2, os.cpu_count() or 1)
    assert bounded_jobs(64, 4) == min(4, os.cpu_count() or 1)


def test_H3_jobs_beyond_the_maximum_is_refused_before_validation(tmp_path, capsys,
                                                                 monkeypatch):
    def never(*a, **k):
        raise AssertionError("the cases were validated")

    monkeypatch.setattr("uamqp.sweeps.load_sweep", never)
    path = write_sweep(tmp_path, TWO)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--jobs", "100000"]) == 2
    assert f"--jobs = 100000 is invalid: expected an integer in 1 .. {MAX_JOBS}" in (
        capsys.readouterr().err)
    with pytest.raises(ParameterError):
        bounded_jobs(100000, 4)


@pytest.mark.parametrize("flag,value", [("--repeats", "1000000000"), ("--warmup", "1000")])
def test_H4_bench_repeats_and_warmup_are_bounded(tmp_path, capsys, monkeypatch, flag, value):
    import uamqp.reports.bench as bench

    def never(*a, **k):
        raise AssertionError("a case was timed")

    monkeypatch.setattr(bench, "bench_case", never)
    sc = tmp_path / "sc.yaml"
    sc.write_text(PAPER_LINE.read_text())
    assert main(["bench", str(sc), "--out", str(tmp_path / "b"), "--doc", "", flag, value]) == 2
    assert f"{flag} = {value} is invalid: expected an integer in" in capsys.readouterr().err


# ---------------------------------------------------------------------- H5: validation time


@pytest.mark.parametrize("base,builder", [(PAPER_LINE, "sections.InitialSpec"),
                                          (ARM7, "model.ModelSpec"),
                                          (ARM7, "sections.InitialSpec")])
def test_H5_the_robot_and_start_are_checked_once_per_distinct_model(tmp_path, monkeypatch,
                                                                    base, builder):
    """InitialSpec.build: the start (the 3-D balance solve); ModelSpec.build: the robot."""
    import importlib

    mod_name, cls_name = builder.split(".")
    cls = getattr(importlib.import_module(f"uamqp.scenarios.{mod_name}"), cls_name)
    real, calls = cls.build, []
    monkeypatch.setattr(cls, "build", lambda *a, **k: (calls.append(1), real(*a, **k))[1])
    axes = {"validation.model.ee_payload_kg": {"start": 0.0, "stop": 0.1, "num": 10},
            "validation.model.arm_mass_scale": {"start": 0.9, "stop": 1.1, "num": 5}}
    sweep = load_sweep(write_sweep(tmp_path, axes, base=base))
    assert len(sweep.cases) == 50
    assert len(calls) <= 3  # the base scenario's own load, and one for all the cases


def test_H5_a_large_sweep_shows_validation_progress(tmp_path, capsys):
    axes = {"validation.model.ee_payload_kg": {"start": 0.0, "stop": 0.1, "num": 40},
            "validation.model.arm_mass_scale": {"start": 0.9, "stop": 1.1, "num": 30}}
    t0 = time.perf_counter()
    (tmp_path / "out").write_text("x")
    with pytest.raises(OutputError):  # stops after validation: the output is a file
        run_sweep(write_sweep(tmp_path, axes), tmp_path / "out")
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "validating 1200" in ln]
    assert len(lines) >= 5 and lines[-1].startswith("t: validating 1200 cases: 1200/1200")
    assert time.perf_counter() - t0 < 60


# ----------------------------------------------------------------------- U7, U8: messages


def test_U7_a_bad_distribution_gives_no_samples_advice(tmp_path):
    path = write_sweep(tmp_path, {"model.uav_mass_kg": {"distribution": "normal",
                                                        "mean": 4.2, "std": -1.0}}, samples=5)
    with pytest.raises(ScenarioError) as info:
        load_sweep(path)
    keys = [k for k, _ in info.value.problems]
    assert "axes.model.uav_mass_kg.std" in keys and "samples" not in keys


def test_U8_one_line_per_problem_with_the_number_of_cases(tmp_path):
    path = write_sweep(tmp_path, {"model.uav_mass_kg": [-1.0 - i for i in range(20)]})
    with pytest.raises(ScenarioError) as info:
        load_sweep(path)
    (key, msg), = info.value.problems
    assert key == "axes.model.uav_mass_kg" and "case 0:" in msg
    assert msg.endswith("and 19 more cases with this problem")


def test_H5_the_stated_case_cap_is_enforced_at_once(tmp_path):
    from uamqp.sweeps.spec import MAX_CASES

    axes = {"validation.model.ee_payload_kg": {"start": 0.0, "stop": 0.1, "num": 201},
            "validation.model.arm_mass_scale": {"start": 0.9, "stop": 1.1, "num": 100}}
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as info:
        load_sweep(write_sweep(tmp_path, axes))
    assert time.perf_counter() - t0 < 5
    assert MAX_CASES == 20_000 and dict(info.value.problems)["axes"] == (
        "20100 cases: at most 20000")
    assert "at most 20 000 cases" in (ROOT / "docs" / "sweeps.md").read_text()
