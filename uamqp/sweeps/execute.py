"""Run a sweep's cases: in this process, in local worker processes, or on a Dask cluster.

Every case runs :func:`uamqp.runner.run_scenario` on a worker, which returns the files of
its results folder (as bytes) with its summary; this process writes each case folder whole
under ``DIR/cases/<digest>/`` as results arrive, so any executor (a remote Dask worker
without the output disk included) gives the same folders. A case whose folder exists is
skipped (resume); a case that raises is recorded (status ``error`` and its message) and
the sweep goes on.
"""

from __future__ import annotations

import json
import logging
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from uamqp.errors import ConfigurationError
from uamqp.reports.output import MARKER, check_output_folder, recover_folder, results_folder
from uamqp.reports.results import scenario_yaml, write_results
from uamqp.runner import run_scenario
from uamqp.scenarios.schema import Scenario
from uamqp.sweeps.spec import Case, Sweep
from uamqp.workers import stop_pool, worker_pool

logger = logging.getLogger(__name__)

ERROR = "error"
"""Status of a case that raised (its message is recorded)."""
DASK_HINT = 'Dask is an optional extra: pip install "uamqp-ik[dask]"'


@dataclass
class CaseOutput:
    """What a worker returns for one case: the digest, summary.json's content, the results
    folder's files by name, the run and write times (s, on the worker)."""

    digest: str
    summary: dict[str, Any]
    files: dict[str, bytes] = field(default_factory=dict)
    run_s: float = 0.0
    write_s: float = 0.0


def run_case(scenario: Scenario, plots: bool = False, trajectories: bool = False
             ) -> CaseOutput:
    """Run one case and render its results folder: summary.json and scenario.yaml, with
    ``trajectories`` (or ``plots``) the whole usual folder (trajectory.csv, steps.csv, and
    the figures if ``plots``). Never raises for the case itself: an exception becomes
    status ``error`` with its message."""
    digest = scenario.digest()
    t0 = time.perf_counter()
    try:
        run = run_scenario(scenario)
    except Exception as e:  # noqa: BLE001 - any failure of one case is recorded, not fatal
        return _error_output(scenario, e, time.perf_counter() - t0)
    t1 = time.perf_counter()
    summ = run.summary
    if not (trajectories or plots):
        files = {"summary.json": (json.dumps(summ, indent=2) + "\n").encode(),
                 "scenario.yaml": scenario_yaml(run).encode()}
        return CaseOutput(digest, summ, files, t1 - t0, time.perf_counter() - t1)
    tmp = Path(tempfile.mkdtemp(prefix="uamqp-case-"))
    try:
        write_results(run, tmp / "case", plots=plots)
        files = {p.name: p.read_bytes() for p in (tmp / "case").iterdir()
                 if p.is_file() and p.name != MARKER}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return CaseOutput(digest, summ, files, t1 - t0, time.perf_counter() - t1)


def _error_output(scenario: Scenario, err: Exception, run_s: float) -> CaseOutput:
    summ = {"scenario": scenario.name, "scenario_digest": scenario.digest(), "status": ERROR,
            "message": f"{type(err).__name__}: {err}", "method": scenario.method.name}
    files = {"summary.json": (json.dumps(summ, indent=2) + "\n").encode(),
             "scenario.yaml": yaml.safe_dump(scenario.resolved(), sort_keys=False).encode(),
             "traceback.txt": traceback.format_exc().encode()}
    return CaseOutput(scenario.digest(), summ, files, run_s, 0.0)


def case_dir(out: Path, digest: str) -> Path:
    return out / "cases" / digest


def done_summary(out: Path, digest: str, retry_failed: bool = False,
                 damaged: list[str] | None = None) -> dict[str, Any] | None:
    """The summary of a case already written under ``out`` (None if it must run: absent,
    damaged -- then a line naming it is added to ``damaged`` -- or an ``error`` case with
    ``retry_failed``)."""
    d = case_dir(out, digest)
    if not (d / MARKER).is_file() or not (d / "summary.json").is_file():
        return None
    try:
        summ = json.loads((d / "summary.json").read_text(encoding="utf-8"))
        why = None if isinstance(summ, dict) and isinstance(summ.get("status"), str) else (
            f"a JSON {type(summ).__name__} without a status, not a case summary")
    except (OSError, UnicodeDecodeError, ValueError) as e:
        why = f"{type(e).__name__}: {e}"
    if why is not None:
        if damaged is not None:
            damaged.append(f"{d / 'summary.json'} is damaged ({why}); the case runs again")
        return None
    if retry_failed and summ.get("status") == ERROR:
        return None
    return summ


def write_case(out: Path, res: CaseOutput) -> None:
    """The case folder ``DIR/cases/<digest>/``, whole or not at all."""
    # the leftovers of killed writes in cases/ are repaired once, by prepare_output
    with results_folder(case_dir(out, res.digest), "run", recover=False) as tmp:
        for name, data in res.files.items():
            (tmp / name).write_bytes(data)


def prepare_output(out: Path) -> Path:
    """Check ``out`` (empty, absent or an earlier sweep's folder) and mark it as a sweep's.

    Raises:
        OutputError: it is a file or a folder uamqp did not write.
    """
    out = check_output_folder(out, "sweep")
    (out / "cases").mkdir(parents=True, exist_ok=True)
    recover_folder(out / "cases", children=True)
    if not (out / MARKER).is_file():
        (out / MARKER).write_text(json.dumps({"kind": "sweep"}) + "\n", encoding="utf-8")
    return out


# ---------------------------------------------------------------------------------------------
# executors: each yields CaseOutputs as they complete


Executor = Callable[[list[Scenario], bool, bool], Iterator[CaseOutput]]
"""(scenarios, plots, trajectories) -> the cases' outputs in the order they complete."""


def run_in_process(scenarios: list[Scenario], plots: bool, trajectories: bool
                   ) -> Iterator[CaseOutput]:
    for sc in scenarios:
        yield run_case(sc, plots, trajectories)


def process_pool(jobs: int) -> Executor:
    """``jobs`` local worker processes (they exit if this process dies)."""
    def run(scenarios: list[Scenario], plots: bool, trajectories: bool
            ) -> Iterator[CaseOutput]:

        pool, finished = worker_pool(jobs), False
        try:
            futures = [pool.submit(run_case, sc, plots, trajectories) for sc in scenarios]
            for fut in as_completed(futures):
                yield fut.result()
            finished = True
        finally:
            stop_pool(pool, finished)
    return run


def dask_client(address: str, jobs: int, processes: bool = True) -> Any:
    """A Dask client: of a new LocalCluster (``address == "local"``: ``jobs`` workers of one
    thread each) or of the scheduler at ``address`` (``tcp://host:8786``).

    Raises:
        ConfigurationError: Dask is not installed, or the scheduler cannot be reached.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as e:
        raise ConfigurationError(f"--dask: {DASK_HINT} ({e})") from e
    try:
        if address == "local":
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=processes,
                                   dashboard_address=None)
            return Client(cluster)
        return Client(address, timeout="20s")
    except (OSError, TimeoutError) as e:
        raise ConfigurationError(f"--dask {address}: cannot reach the Dask scheduler ({e}); "
                                 "start one with 'dask scheduler' and workers with "
                                 "'dask worker ADDRESS'") from e


def dask_executor(client: Any) -> Executor:
    """The cases as Dask tasks of ``client`` (each case one task, results as they finish)."""
    def run(scenarios: list[Scenario], plots: bool, trajectories: bool
            ) -> Iterator[CaseOutput]:
        from dask.distributed import as_completed as dask_completed

        futures = client.map(run_case, scenarios, plots=plots, trajectories=trajectories,
                             pure=False)
        try:
            for fut in dask_completed(futures):
                yield fut.result()
        finally:
            client.cancel(futures)
    return run


# ---------------------------------------------------------------------------------------------
# progress


class ProgressBar:
    """One line on stderr: cases done of all, failed, the rate (cases/min) and the time
    left; redrawn in place on a terminal, a line per 10 % otherwise."""

    def __init__(self, label: str, total: int, enabled: bool = True) -> None:
        self.label, self.total, self.enabled = label, total, enabled
        self.done = self.failed = self.skipped = 0
        self.t0 = time.perf_counter()
        self.tty = sys.stderr.isatty()
        self._next = 0.1

    def update(self, status: str, skipped: bool = False) -> None:
        self.done += 1
        self.skipped += skipped
        self.failed += status == ERROR
        if not self.enabled:
            return
        frac = self.done / max(self.total, 1)
        if not self.tty and frac < self._next and self.done < self.total:
            return
        self._next = frac + 0.1
        ran = self.done - self.skipped
        el = time.perf_counter() - self.t0
        rate = 60.0 * ran / el if el > 0 and ran else 0.0
        left = (self.total - self.done) * 60.0 / rate if rate else float("nan")
        bar = "#" * int(30 * frac)
        line = (f"{self.label}: [{bar:<30}] {self.done}/{self.total} done"
                f"{f' ({self.skipped} skipped)' if self.skipped else ''}, {self.failed} failed, "
                f"{rate:.1f} cases/min, {left:.0f} s left")
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def validation_progress(label: str, enabled: bool = True, at_least: int = 1000
                        ) -> Callable[[int, int], None]:
    """``progress(done, total)`` for the validation of a sweep's cases: a line on stderr per
    10 % (none for fewer than ``at_least`` cases, which take a second or less)."""
    t0, state = time.perf_counter(), {"next": 0.0}

    def progress(done: int, total: int) -> None:
        if not enabled or total < at_least or done == 0 or (
                done < total and done / total < state["next"]):
            return
        state["next"] = done / total + 0.1
        el = time.perf_counter() - t0
        left = el * (total - done) / done if done else float("nan")
        sys.stderr.write(f"{label}: validating {total} cases: {done}/{total} "
                         f"({100 * done / total:.0f} %), {el:.0f} s, {left:.0f} s left\n")
        sys.stderr.flush()
    return progress


# ---------------------------------------------------------------------------------------------
# the sweep


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep; the message says how many cases are kept and how to resume."""


@dataclass
class SweepRun:
    """The outcome: each case's summary (in case order), which were skipped, the per-case
    worker times, and the wall times (s) of validation and execution."""

    sweep: Sweep
    summaries: list[dict[str, Any]]
    skipped: list[bool]
    run_s: dict[str, float]
    write_s: dict[str, float]
    parent_write_s: float
    exec_wall_s: float
    executor: str
    workers: int


def execute(sweep: Sweep, out: Path, executor: Executor, *, name: str, workers: int,
            plots: bool = False, trajectories: bool = False, retry_failed: bool = False,
            progress: bool = True) -> SweepRun:
    """Run every case of ``sweep`` not already under ``out`` with ``executor``; write each
    case folder as it completes."""
    unique: dict[str, Case] = {}
    for c in sweep.cases:
        unique.setdefault(c.digest, c)
    damaged: list[str] = []
    done = {d: done_summary(out, d, retry_failed, damaged) for d in unique}
    for line in damaged:
        logger.warning(line)
    todo = [c.scenario for d, c in unique.items() if done[d] is None]
    bar = ProgressBar(sweep.spec.name, len(unique), progress)
    for s in done.values():
        if s is not None:
            bar.update(s.get("status", ""), skipped=True)
    run_s, write_s, parent_w = {}, {}, 0.0
    t0 = time.perf_counter()
    try:
        for res in (executor(todo, plots, trajectories) if todo else ()):
            tw = time.perf_counter()
            write_case(out, res)
            parent_w += time.perf_counter() - tw
            done[res.digest] = res.summary
            run_s[res.digest], write_s[res.digest] = res.run_s, res.write_s
            bar.update(res.summary.get("status", ""))
    except KeyboardInterrupt:
        n = sum(s is not None for s in done.values())
        raise SweepInterrupted(f"interrupted: {n} of {len(unique)} cases are done under "
                               f"{out / 'cases'}; run the same command again to resume"
                               ) from None
    wall = time.perf_counter() - t0
    summaries = [done[c.digest] for c in sweep.cases]
    skipped = [c.digest not in run_s for c in sweep.cases]
    return SweepRun(sweep, summaries, skipped, run_s, write_s, parent_w, wall, name, workers)

