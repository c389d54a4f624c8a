"""Run one of the paper's cases and put the result beside the figure the paper reports.

The nine cases of Pasetto, Vyas & Cocuzza (2022) ship with uamqp by name (``uamqp scenarios``
lists them). This runs one through the IK and the independent validation simulator, the
procedure of ``uamqp run``, from Python.

    python examples/paper_case.py [paper/s6_egj_line] [--duration 5]

``--duration`` shortens the task (s; the path is the same, travelled faster).
"""

from __future__ import annotations

import argparse

import yaml

import uamqp


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("name", nargs="?", default="paper/s6_egj_line", help="a shipped case")
    ap.add_argument("--duration", type=float, help="task duration, s (default: the paper's)")
    args = ap.parse_args(argv)

    scenario = uamqp.load_scenario(args.name)  # a shipped name, a path or YAML text
    if args.duration:  # the same scenario, with a shorter task
        data = scenario.resolved()
        data["trajectory"].update(half_duration_s=args.duration / 2,
                                  accel_time_s=min(0.4, args.duration / 5))
        scenario = uamqp.load_scenario(yaml.safe_dump(data))

    run = uamqp.run_scenario(scenario)  # IK (open loop, as in the paper) + validation
    s = run.summary  # what summary.json holds
    print(f"{scenario.name} ({run.method}, {scenario.duration_s:g} s): {run.status}")
    paper = scenario.paper
    for key in ("max_ee_error_m", "max_base_phi_rad", "max_reaction_torque_Nm"):
        ref = getattr(paper, key, None) if paper else None
        print(f"  {key:<24} ours {s[key]:.3g}"
              + (f"   paper < {ref:.3g}" if ref is not None else ""))
    return s


if __name__ == "__main__":
    main()
