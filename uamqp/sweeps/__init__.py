"""Robustness sweeps: a base scenario run over a grid or Monte Carlo samples of scenario
fields (model mismatch, payload, gains, method), locally or on a Dask cluster
(docs/sweeps.md)."""

from __future__ import annotations

import time
from pathlib import Path

from uamqp.sweeps.execute import (
    SweepRun,
    dask_client,
    dask_executor,
    prepare_output,
    process_pool,
    run_in_process,
    validation_progress,
)
from uamqp.sweeps.execute import execute as execute_cases
from uamqp.sweeps.report import write_reports
from uamqp.sweeps.spec import Sweep, load_sweep
from uamqp.workers import MAX_JOBS, bounded_jobs


def run_sweep(path: str | Path, out: str | Path, *, jobs: int = 1, dask: str | None = None,
              client=None, plots: bool = True, case_plots: bool | None = None,
              trajectories: bool | None = None, retry_failed: bool = False, progress: bool = True,
              command: str | None = None) -> SweepRun:
    """Load and validate the sweep at ``path`` (every case, before any runs), run the
    cases not yet under ``out`` and write the reports.

    Each case folder holds summary.json and scenario.yaml; ``trajectories`` (default: the
    file's ``case_trajectories``) adds trajectory.csv and steps.csv, ``case_plots`` the
    figures (the usual results folder).

    Execution: ``client`` (a ``dask.distributed.Client``) if given, else ``dask`` (a
    scheduler address, or ``"local"`` for a LocalCluster of ``jobs`` workers), else ``jobs``
    local processes (1: this process).

    Raises:
        ScenarioError: the sweep file, its base or a case is invalid (nothing has run).
        OutputError: ``out`` cannot be written; ConfigurationError: Dask missing/unreachable.
    """
    bounded_jobs(jobs, MAX_JOBS)  # checked before the cases are validated
    t0 = time.perf_counter()
    sweep = load_sweep(path, validation_progress(Path(path).stem, progress))
    out = prepare_output(Path(out))
    validate_s = time.perf_counter() - t0
    jobs = bounded_jobs(jobs, len({c.digest for c in sweep.cases}))
    own = None
    if client is None and dask is not None:
        client = own = dask_client(dask, jobs)
    try:
        if client is not None:
            workers = len(client.scheduler_info().get("workers", {})) or jobs
            executor, name = dask_executor(client), "dask"
        elif jobs > 1:
            executor, name, workers = process_pool(jobs), "process", jobs
        else:
            executor, name, workers = run_in_process, "in-process", 1
        sr = execute_cases(sweep, out, executor, name=name, workers=workers,
                     plots=sweep.spec.case_plots if case_plots is None else case_plots,
                     trajectories=(sweep.spec.case_trajectories if trajectories is None
                                   else trajectories),
                     retry_failed=retry_failed, progress=progress)
    finally:
        if own is not None:
            cluster = own.cluster
            own.close()
            if cluster is not None:
                cluster.close()
    cmd = command or f"uamqp sweep {path} --out {out}"
    write_reports(sr, out, cmd, validate_s, plots=plots)
    return sr


__all__ = ["Sweep", "SweepRun", "load_sweep", "run_sweep"]
