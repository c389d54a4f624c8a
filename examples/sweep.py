"""A robustness sweep: the paper's line with a load at the EE that the IK does not know,
for the generalized Jacobian (gj) and the extended one (egj).

A sweep file names a base scenario, fixed overrides (``set``) and axes (a grid here; Monte
Carlo with ``samples``); every case is validated before any runs, and a second run of the
same sweep into the same folder skips the cases already there (docs/sweeps.md).

    python examples/sweep.py [--out results/sweeps/example] [--duration 5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

import uamqp


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/sweeps/example", help="results folder")
    ap.add_argument("--duration", type=float, default=5.0, help="task duration, s")
    args = ap.parse_args(argv)

    out = Path(args.out)
    sweep = {
        "name": "example_payload",
        "base": "paper/s6_egj_line",  # a shipped scenario by name, or a path
        "set": {"trajectory.half_duration_s": args.duration / 2,
                "trajectory.accel_time_s": min(0.4, args.duration / 5)},
        "axes": {"method.name": ["gj", "egj"],
                 "validation.model.ee_payload_kg": [0.0, 0.1]},
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    path = out.parent / f"{sweep['name']}.yaml"
    path.write_text(yaml.safe_dump(sweep), encoding="utf-8")

    result = uamqp.run_sweep(path, out, plots=False, progress=False)
    print(f"{'method':<6} {'payload kg':>10} {'EE error m':>11} {'torque N m':>11}  status")
    for case, s in zip(result.sweep.cases, result.summaries):  # in case order
        kg = case.values["validation.model.ee_payload_kg"]
        print(f"{s['method']:<6} {kg:>10.2f} {s['max_ee_error_m']:>11.3g} "
              f"{s['max_reaction_torque_Nm']:>11.3g}  {s['status']}")
    print(f"-> {out}/sweep.csv")
    return result.summaries


if __name__ == "__main__":
    main()
