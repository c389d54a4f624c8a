"""Issue 17, item 5: a real Dask cluster -- a ``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1, started here with the CLIs of this environment -- runs a sweep sent
with ``--dask tcp://127.0.0.1:PORT``; one worker is killed while the cases run: every case
completes and sweep.csv equals the local run's."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

distributed = pytest.importorskip("dask.distributed", reason="the dask extra")

from uamqp.cli import main  # noqa: E402
from uamqp.scenarios.shipped import shipped_dir  # noqa: E402
from uamqp.sweeps import run_sweep  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DASK = Path(sys.executable).with_name("dask")
pytestmark = pytest.mark.skipif(not DASK.is_file(), reason="no dask CLI beside the python")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(args: list[str], log: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([str(DASK), *args], env=env, stdout=open(log, "wb"),
                            stderr=subprocess.STDOUT, start_new_session=True)


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(10)


@pytest.fixture
def cluster(tmp_path):
    """(address, [worker processes]) of a scheduler and two one-thread workers."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [start(["scheduler", "--host", "127.0.0.1", "--port", str(port),
                    "--no-dashboard"], tmp_path / "scheduler.log")]
    try:
        workers = [start(["worker", address, "--nthreads", "1", "--no-nanny",
                          "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{i}"],
                         tmp_path / f"worker{i}.log") for i in range(2)]
        procs += workers
        with distributed.Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=90)
        yield address, workers
    finally:
        for p in procs:
            stop(p)


def sweep_file(tmp_path: Path) -> Path:
    doc = {"name": "cluster", "base": str(shipped_dir() / "paper" / "s6_egj_line.yaml"),
           # 5x faster on a 5x shorter path: the shipped case's rates, within the limits
           "set": {"trajectory.half_duration_s": 0.5, "trajectory.accel_time_s": 0.1,
                   "trajectory.displacement_m": [0.02, 0.012]},
           "axes": {"method.name": ["gj", "egj"],
                    "validation.model.ee_payload_kg": [0.0, 0.02, 0.04, 0.06]}}
    path = tmp_path / "cluster.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_a_sweep_on_a_real_cluster_survives_a_killed_worker(tmp_path, cluster, capsys):
    address, workers = cluster
    path = sweep_file(tmp_path)
    out = tmp_path / "cluster_out"
    killed = threading.Event()
    done_at_kill: list[int] = []

    def kill_one_worker_after_the_first_case() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            cases = out / "cases"
            done = [p for p in cases.iterdir() if p.is_dir() and not p.name.startswith(".")
                    ] if cases.is_dir() else []
            if done:
                os.killpg(workers[0].pid, signal.SIGKILL)
                done_at_kill.append(len(done))
                killed.set()
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one_worker_after_the_first_case, daemon=True)
    killer.start()
    assert main(["sweep", str(path), "--out", str(out), "--dask", address, "--quiet",
                 "--no-plots"]) == 0
    killer.join(5)
    assert killed.is_set() and workers[0].wait(10) == -signal.SIGKILL
    assert done_at_kill[0] < 8  # the worker died while cases were still to run
    assert "8 cases (0 skipped, 0 failed, 0 stopped early)" in capsys.readouterr().out
    local = run_sweep(path, tmp_path / "local", progress=False, plots=False)
    assert all(s["status"] == "completed" for s in local.summaries)
    assert (out / "sweep.csv").read_text() == (tmp_path / "local" / "sweep.csv").read_text()
    assert len(list((out / "cases").iterdir())) == 8
