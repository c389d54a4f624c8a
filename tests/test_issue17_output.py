"""Issue 17, data lost (D1-D3, H6, stopped runs, ``--out`` naming the working directory):
results folders of every kind, swapped whole, repaired after a kill."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from paper_paths import SHORT

from uamqp.cli import main
from uamqp.errors import OutputError, ScenarioError
from uamqp.methods import known_method_names
from uamqp.reports.output import (
    MARKER,
    check_output_folder,
    folder_kind,
    recover_folder,
    results_folder,
)
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

SINGULAR = SHORT.replace("q_rad: [0.6, -1.7333]", "q_rad: [0.0, 0.0]")
ROOT = Path(__file__).resolve().parents[1]


def write(tmp_path: Path, text: str, name: str = "sc.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*")
            if p.is_file()}


def fake_folder(path: Path, kind: str, files: dict[str, str]) -> Path:
    path.mkdir(parents=True)
    (path / MARKER).write_text(json.dumps({"kind": kind}) + "\n")
    for name, text in files.items():
        (path / name).parent.mkdir(parents=True, exist_ok=True)
        (path / name).write_text(text)
    return path


def sweep_file(tmp_path: Path) -> Path:
    doc = {"name": "t", "base": str(shipped_dir() / "paper" / "s6_egj_line.yaml"),
           "set": {"trajectory.half_duration_s": 0.3, "trajectory.accel_time_s": 0.1},
           "axes": {"validation.model.ee_payload_kg": [0.0, 0.05]}}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path




# ----------------------------------------------------------------------------- D1, D2: kinds


def test_D1_run_refuses_a_sweep_folder(tmp_path, capsys, no_run):
    sweep = fake_folder(tmp_path / "sw", "sweep", {"sweep.csv": "a\n1\n",
                                                     "cases/abc/summary.json": "{}"})
    (sweep / "cases" / "abc" / MARKER).write_text('{"kind": "run"}\n')
    before = snapshot(sweep)
    assert main(["run", str(write(tmp_path, SHORT)), "--out", str(sweep), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "'sweep'" in err and "not of 'run'" in err
    assert snapshot(sweep) == before


def test_D2_sweep_refuses_a_run_folder(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["run", str(write(tmp_path, SHORT)), "--out", str(run), "--quiet"]) == 0
    before = snapshot(run)
    capsys.readouterr()
    assert main(["sweep", str(sweep_file(tmp_path)), "--out", str(run), "--quiet"]) == 2
    assert "the results of a 'run' command" in capsys.readouterr().err
    assert snapshot(run) == before and not (run / "cases").exists()


@pytest.mark.parametrize("argv,kind", [
    (["compare", "{sc}", "--methods", "egj"], "compare"),
    (["bench", "{sc}", "--doc", "", "--plot", "", "--repeats", "1"], "bench"),
    (["reproduce", "--doc", "{tmp}/r.md", "--no-plots"], "reproduce"),
    (["spatial", "--doc", "", "--no-plots"], "spatial"),
])
def test_D1_every_command_refuses_a_folder_of_another_kind(argv, kind, tmp_path, capsys,
                                                           no_run):
    sc = write(tmp_path, SHORT)
    other = fake_folder(tmp_path / "other", "sweep" if kind != "sweep" else "run",
                        {"sweep.csv": "x\n"})
    argv = [a.format(sc=sc, tmp=tmp_path) for a in argv] + ["--out", str(other)]
    assert main(argv) == 2
    assert f"not of {kind!r}" in capsys.readouterr().err
    assert snapshot(other) == {MARKER: b'{"kind": "sweep"}\n', "sweep.csv": b"x\n"}


def test_D1_the_library_refuses_another_kind_too(tmp_path):
    fake_folder(tmp_path / "b", "bench", {"bench.json": "{}"})
    with pytest.raises(OutputError, match="not of 'run'"):
        with results_folder(tmp_path / "b", "run"):
            pass
    assert folder_kind(tmp_path / "b") == "bench"


# ------------------------------------------------------------------------ D3, H6: the swap

KILLED_WRITE = """
import os, signal, sys
from pathlib import Path
import uamqp.reports.output as output
out, where, kind = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
if where == "between":  # no exchange call: the two renames, killed between them
    output._exchange = lambda a, b: False
    real = os.replace
    def replace(a, b):
        real(a, b)
        if str(b).endswith("/x"):
            os.kill(os.getpid(), signal.SIGKILL)
    output.os.replace = replace
with output.results_folder(out, kind) as tmp:
    (tmp / "summary.json").write_text('{"status": "completed", "new": true}')
    if where == "writing":
        os.kill(os.getpid(), signal.SIGKILL)
"""


def killed_write(out: Path, where: str, kind: str = "run") -> None:
    proc = subprocess.run([sys.executable, "-c", KILLED_WRITE, str(out), where, kind],
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()


def test_D3_a_kill_between_the_two_renames_is_repaired_at_the_next_start(tmp_path):
    out = fake_folder(tmp_path / "out", "run", {"summary.json": '{"status": "completed"}'})
    before = snapshot(out)
    killed_write(out, "between")
    assert not out.exists()  # the state the kill left: the earlier run only in .out.old-*
    done = recover_folder(out)
    assert snapshot(out) == before and any("restored" in d for d in done)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_D3_the_swap_is_one_exchange_where_the_system_has_it(tmp_path, monkeypatch):
    import uamqp.reports.output as output

    out = fake_folder(tmp_path / "out", "run", {"summary.json": "{}"})
    calls = []
    monkeypatch.setattr(output.os, "replace", lambda a, b: calls.append((a, b)))
    with results_folder(out, "run") as tmp:
        (tmp / "summary.json").write_text('{"new": 1}')
    assert calls == []  # no window where the folder is missing
    assert json.loads((out / "summary.json").read_text()) == {"new": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_D3_the_next_run_restores_and_then_checks_the_kind(tmp_path, capsys, no_run):
    sweep = fake_folder(tmp_path / "sw", "sweep", {"sweep.csv": "a\n"})
    killed_write(sweep, "between", "sweep")
    assert not sweep.exists()
    assert main(["run", str(write(tmp_path, SHORT)), "--out", str(sweep), "--quiet"]) == 2
    assert (sweep / "sweep.csv").read_text() == "a\n"
    assert "restored" in capsys.readouterr().err


def test_H6_a_killed_write_leaves_no_temporary_copy_after_the_next_start(tmp_path):
    out = fake_folder(tmp_path / "out", "run", {"summary.json": '{"status": "completed"}'})
    before = snapshot(out)
    killed_write(out, "writing")
    assert any(p.name.startswith(".out.tmp-") for p in tmp_path.iterdir())
    check_output_folder(out, "run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert snapshot(out) == before


def test_H6_a_live_writer_s_temporary_copy_is_left_alone(tmp_path):
    live = tmp_path / f".out.tmp-{os.getpid()}-abcd"
    live.mkdir()
    dead = tmp_path / ".out.tmp-abcd1234"  # an earlier version's name: no process recorded
    dead.mkdir()
    check_output_folder(tmp_path / "out", "run")
    assert live.is_dir() and not dead.exists()


def test_H6_a_sweep_repairs_its_case_folders_at_the_start(tmp_path):
    from uamqp.sweeps.execute import prepare_output

    out = fake_folder(tmp_path / "sw", "sweep", {})
    case = fake_folder(out / "cases" / "abc", "run", {"summary.json": "{}"})
    killed_write(case, "writing")
    killed_write(case, "between")
    prepare_output(out)
    assert sorted(p.name for p in (out / "cases").iterdir()) == ["abc"]
    assert (case / "summary.json").read_text() == "{}"


# --------------------------------------------------------------------- stopped runs, --out .


def test_a_stopped_run_never_replaces_a_completed_one(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, SHORT)), "--out", str(out), "--quiet"]) == 0
    before = snapshot(out)
    capsys.readouterr()
    bad = write(tmp_path, SINGULAR, "singular.yaml")
    assert main(["run", str(bad), "--out", str(out), "--quiet"]) == 3
    cap = capsys.readouterr()
    assert snapshot(out) == before
    beside = tmp_path / "out.singular"
    assert json.loads((beside / "summary.json").read_text())["status"] == "singular"
    assert str(beside) in cap.out and f"record is in {beside}" in cap.err
    # a stopped run does replace an earlier stopped one
    assert main(["run", str(bad), "--out", str(beside), "--quiet"]) == 3
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == ["out", "out.singular"]


def test_a_stopped_closed_loop_start_keeps_the_completed_run(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, SHORT)), "--out", str(out), "--quiet"]) == 0
    before = snapshot(out)
    bad = write(tmp_path, SINGULAR + "ik: {loop: closed}\n", "closed.yaml")
    assert main(["run", str(bad), "--out", str(out), "--quiet"]) == 3
    assert snapshot(out) == before and (tmp_path / "out.singular" / "summary.json").is_file()


def test_an_ik_step_longer_than_the_task_names_ik_dt_s():
    with pytest.raises(ScenarioError) as info:
        load_scenario(SHORT.replace("half_duration_s: 0.3", "half_duration_s: 0.02")
                      .replace("accel_time_s: 0.1", "accel_time_s: 0.01")
                      + "ik: {dt_s: 0.05}\n", methods=known_method_names())
    problems = dict(info.value.problems)
    assert "longer than the 0.04 s task" in problems["ik.dt_s"]


@pytest.mark.parametrize("where", [".", ".."])
def test_out_never_names_the_working_directory_or_a_parent(where, tmp_path, monkeypatch,
                                                           capsys, no_run):
    here = tmp_path / "empty" / "cwd"
    here.mkdir(parents=True)
    monkeypatch.chdir(here)
    sc = write(tmp_path, SHORT)
    assert main(["bench", str(sc), "--out", where, "--doc", "", "--repeats", "1"]) == 2
    assert "working directory" in capsys.readouterr().err
    assert here.is_dir() and Path.cwd() == here


def test_U11_compare_refuses_bench_options_before_running_anything(tmp_path, capsys, no_run):
    sc = write(tmp_path, SHORT)
    cmp = fake_folder(tmp_path / "cmp", "compare", {"comparison.json": "{}"})
    before = snapshot(cmp)
    assert main(["compare", str(sc), "--methods", "egj,gj:damping=0.1", "--out",
                 str(cmp)]) == 2
    err = capsys.readouterr().err
    assert "'gj:damping=0.1': name:options is bench's syntax" in err
    assert snapshot(cmp) == before
