"""``uamqp sweep SWEEP.yaml --out DIR [--jobs N | --dask ADDRESS|local]``: a base scenario
over a grid or Monte Carlo samples of its fields (docs/sweeps.md); resumable (the cases
already under DIR are skipped)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uamqp.cli.cli_args import EXIT_CODES, check_int
from uamqp.errors import ParameterError
from uamqp.scenarios.shipped import shipped_sweep


def cmd_sweep(args: argparse.Namespace) -> int:
    check_int("--jobs", args.jobs, 1)
    if args.dask is not None and not args.dask.strip():
        raise ParameterError("--dask", args.dask, "a scheduler address (tcp://host:8786) or "
                             "'local'")
    path = shipped_sweep(args.sweep)
    out = Path(args.out) if args.out else Path("results") / "sweeps" / path.stem
    cmd = " ".join(["uamqp", "sweep", str(args.sweep), "--out", str(out)]
                   + ([f"--jobs {args.jobs}"] if args.jobs != 1 else [])
                   + ([f"--dask {args.dask}"] if args.dask else []))
    from uamqp.sweeps import run_sweep  # validates every case, then runs them
    from uamqp.sweeps.execute import ERROR

    sr = run_sweep(path, out, jobs=args.jobs, dask=args.dask, plots=not args.no_plots,
                   case_plots=True if args.case_plots else None,
                   trajectories=True if args.trajectories else None,
                   retry_failed=args.retry_failed, progress=not args.quiet, command=cmd)
    n_err = sum(s.get("status") == ERROR for s in sr.summaries)
    stopped = sum(s.get("status") not in ("completed", "degraded", ERROR)
                  for s in sr.summaries)
    print(f"{sr.sweep.spec.name}: {len(sr.summaries)} cases ({sum(sr.skipped)} skipped, "
          f"{n_err} failed, {stopped} stopped early) -> {out}/sweep.csv", file=sys.stdout)
    return EXIT_CODES["stopped"] if n_err else EXIT_CODES["completed"]
