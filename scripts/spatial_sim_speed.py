"""Speed and accuracy of the 3-D validation simulator on the paper cases and a 7-DOF free flyer.

For every paper scenario the planar IK plan is replayed by

* the planar ``ValidationSimulator`` at 1e-4 s RK4 (today's reference),
* ``ValidationSimulator`` on the same robot built by ``paper_robot``, planar base and
  free flyer, at 1e-4 s and at a step equal to the IK sample interval (1 ms: the imposed spline
  is one cubic per step, so the step integrates smooth data);

and the script prints the wall time per simulated second (best of ``--repeats``) and, against
the reference, the largest difference along the run of the EE position, B's position, the
pitch and the reaction torque, beside the reported figures (max EE error, base motion,
reaction torque). A 7-DOF free flyer (parametric, mixed axes) swinging 5 s is timed the same
way, its 1 ms run compared with its own 1e-4 s run.

    python scripts/spatial_sim_speed.py [--scenarios s6_egj_line ...] [--repeats 3]
                                        [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from uamqp.ik.planner import plan_open_loop
from uamqp.methods import make_method
from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
from uamqp.runner import prepare
from uamqp.scenarios import load_scenario
from uamqp.simulation import SimulationSettings, ValidationSimulator
from uamqp.simulation.validation import ValidationSimulator

ROOT = Path(__file__).resolve().parent.parent
PAPER = ["s4_trolley_ideal", "s4_trolley_pid", "s5_gj2_line", "s5_gj3_line", "s5_gj3_circle",
         "s6_egj_line", "s6_egj_circle", "s7_gj_load", "s7_egj_load"]
FIGURES = ("max_ee_error_m", "max_base_dx_m", "max_base_dz_m", "max_base_phi_rad",
           "max_reaction_torque_Nm")


def _timed(fn, repeats: int):
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _planar_view(res) -> dict[str, np.ndarray]:
    """The planar quantities (x, z, phi of B; EE x, z; phi-sense torque) of either record."""
    if hasattr(res, "base"):
        return {"base": res.base[:, :2], "phi": res.base[:, 2], "ee": res.ee,
                "tau": res.tau_reaction}
    return {"base": res.r_B[:, [0, 2]], "phi": -res.rpy[:, 1], "ee": res.ee[:, [0, 2]],
            "tau": -res.tau[:, 1]}


def _diff(a, b) -> dict[str, float]:
    pa, pb = _planar_view(a), _planar_view(b)
    return {k: float(np.abs(pa[k] - pb[k]).max()) for k in pa}


def paper_case(name: str, repeats: int) -> dict:
    sc = load_scenario(ROOT / "scenarios" / "paper" / f"{name}.yaml")
    uam, q0, trajectory, payload = prepare(sc)
    method = make_method(sc.method.name, uam, sc.ik.dt_s, sc.exact_options(), sc.method.options)
    plan = plan_open_loop(method, uam, trajectory, q0, options=sc.plan_options(),
                          hover=sc.hover_params(), payload=payload)
    K = max(plan.steps_completed, 2)
    t, th = plan.t[:K], plan.q_arm[:K]
    kw = {"desired": lambda ts: trajectory.sample_many(ts)[0],
          "payload_z_grasp_m": None if payload is None else payload.z_grasp_m}
    mode = sc.simulation_settings().mode
    hover, pp = sc.hover_params(), sc.payload_params()
    span = float(t[-1] - t[0])
    ref_sim = ValidationSimulator(uam.params, SimulationSettings(mode=mode, dt_s=1e-4),
                                  hover=hover, payload=pp)
    wall, ref = _timed(lambda: ref_sim.run(t, th, **kw), repeats)
    rows = [{"simulator": "planar ValidationSimulator", "dt_s": 1e-4,
             "wall_s_per_sim_s": wall / span, **{k: ref.metrics()[k] for k in FIGURES}}]
    sample_dt = float(np.median(np.diff(t)))
    for base in ("planar", "free_flyer"):
        robot = paper_robot(uam.params, base)
        for dt in (1e-4, sample_dt):
            sim = ValidationSimulator(robot, SimulationSettings(mode=mode, dt_s=dt),
                                             hover=hover, payload=pp)
            wall, res = _timed(lambda sim=sim: sim.run(t, th, **kw), repeats)
            m = res.metrics()
            rows.append({"simulator": f"spatial, {base}", "dt_s": dt,
                         "wall_s_per_sim_s": wall / span, **{k: m[k] for k in FIGURES},
                         "diff_to_reference": _diff(res, ref)})
    return {"scenario": name, "mode": mode, "simulated_s": span, "rows": rows}


def seven_dof_case(repeats: int, duration_s: float = 5.0) -> dict:
    axes = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0), (0.6, 0.0, 0.8)]
    links = tuple(LinkSpec3D(axis=ax, offset_xyz_m=(0.02 * (i % 2), 0.0, -0.08 if i else -0.02),
                             mass_kg=0.6 - 0.05 * i, com_xyz_m=(0.01, 0.0, -0.04),
                             inertia_kgm2=(2e-3, 1.8e-3, 1.2e-3)) for i, ax in enumerate(axes))
    robot = build_parametric(ParametricUam(links=links, ee_xyz_m=(0.0, 0.0, -0.06),
                                           uav_mass_kg=3.0, uav_inertia_kgm2=(0.05, 0.06, 0.09),
                                           name="seven"), "free_flyer")
    t = np.linspace(0.0, duration_s, int(round(duration_s * 1000)) + 1)
    w = np.linspace(1.0, 2.5, robot.n)
    th = 0.5 * (1.0 - np.cos(np.outer(t, w)))
    out, ref = [], None
    for dt in (1e-4, 1e-3):
        sim = ValidationSimulator(robot, SimulationSettings(dt_s=dt))
        wall, res = _timed(lambda sim=sim: sim.run(t, th), repeats)
        m = res.metrics()
        row = {"dt_s": dt, "wall_s_per_sim_s": wall / duration_s,
               **{k: m[k] for k in ("max_base_dx_m", "max_base_dy_m", "max_base_dz_m",
                                    "max_base_phi_rad", "max_reaction_torque_Nm")}}
        if ref is None:
            ref = res
        else:
            row["diff_to_1e-4"] = {
                "r_B_m": float(np.abs(res.r_B - ref.r_B).max()),
                "ee_m": float(np.abs(res.ee - ref.ee).max()),
                "tau_Nm": float(np.abs(res.tau - ref.tau).max()),
                "rpy_rad": float(np.abs(res.rpy - ref.rpy).max())}
        out.append(row)
    return {"scenario": "seven_dof_free_flyer_swing", "mode": "pid", "simulated_s": duration_s,
            "rows": out}


def _print(case: dict) -> None:
    print(f"\n{case['scenario']} ({case['mode']}, {case['simulated_s']:.2f} s simulated)")
    for r in case["rows"]:
        label = r.get("simulator", "spatial, free_flyer")
        figs = "  ".join(f"{k.replace('max_', '')} {r[k]:.4g}" for k in r
                         if k.startswith("max_"))
        print(f"  {label:<28} dt {r['dt_s']:.0e}  {r['wall_s_per_sim_s']:.3f} s/sim s "
              f"({1.0 / r['wall_s_per_sim_s']:.1f}x real time)  {figs}")
        d = r.get("diff_to_reference") or r.get("diff_to_1e-4")
        if d:
            print("      max |diff|: " + "  ".join(f"{k} {v:.1e}" for k, v in d.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="*", default=PAPER)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    cases = [paper_case(name, args.repeats) for name in args.scenarios]
    cases.append(seven_dof_case(args.repeats))
    for c in cases:
        _print(c)
    if args.json is not None:
        args.json.write_text(json.dumps(cases, indent=2))


if __name__ == "__main__":
    main()
