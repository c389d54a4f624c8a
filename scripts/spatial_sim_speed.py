"""Speed and accuracy of the 3-D validation simulator on the paper cases and a 7-DOF free flyer.

For every paper scenario the core IK plan (the scenario's method on its planar-base robot,
``uamqp.runner.prepare``) is replayed by ``ValidationSimulator`` on the robot built by
``paper_robot``, planar base and free flyer, at 1e-4 s and at a step equal to the IK sample
interval (1 ms: the imposed spline is one cubic per step, so the step integrates smooth
data). The reference is the planar base at 1e-4 s RK4. The script prints the wall time per
simulated second (best of ``--repeats``; also the CPU time, the figure on a shared machine)
and, against the reference, the largest difference along the run of the EE position (x, z),
B's position (x, z), the pitch and the phi-sense reaction torque (-tau_y), beside the
reported figures (max EE error, base motion, reaction torque); a 1 ms free-flyer run is
also compared with the free flyer at 1e-4 s, and every free-flyer run reports how far it
leaves the x-z plane (y of B and EE, roll, yaw, tau_x, tau_z). So the rows measure: planar
1 ms vs 1e-4 s (the step's accuracy), free flyer vs planar base (the two bases agree on a
planar motion) and both. A 7-DOF free flyer (parametric, mixed axes) swinging 5 s is timed
the same way, its 1 ms run compared with its own 1e-4 s run.

    python scripts/spatial_sim_speed.py [--scenarios s6_egj_line ...] [--repeats 3]
                                        [--seven-s 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from uamqp import (
    LinkSpec3D,
    ParametricUam,
    SimulationSettings,
    ValidationSimulator,
    build_parametric,
    load_scenario,
    paper_robot,
    plan_open_loop,
)
from uamqp.runner import hover_for, make_method_for, prepare

ROOT = Path(__file__).resolve().parent.parent
PAPER = ["s4_trolley_ideal", "s4_trolley_pid", "s5_gj2_line", "s5_gj3_line", "s5_gj3_circle",
         "s6_egj_line", "s6_egj_circle", "s7_gj_load", "s7_egj_load"]
FIGURES = ("max_ee_error_m", "max_base_dx_m", "max_base_dz_m", "max_base_phi_rad",
           "max_reaction_torque_Nm")
REFERENCE = ("planar", 1e-4)


def _timed(fn, repeats: int):
    """(best wall s, best CPU s, last output) over ``repeats`` calls."""
    best, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return best, cpu, out


def _planar_view(res) -> dict[str, np.ndarray]:
    """The planar quantities of a 3-D record: B's x, z; the pitch phi (= -rpy pitch, the
    paper's sense); the EE's x, z; the phi-sense reaction torque (-tau_y, body)."""
    return {"base": res.r_B[:, [0, 2]], "phi": -res.rpy[:, 1], "ee": res.ee[:, [0, 2]],
            "tau": -res.tau[:, 1]}


def _diff(a, b) -> dict[str, float]:
    pa, pb = _planar_view(a), _planar_view(b)
    return {k: float(np.abs(pa[k] - pb[k]).max()) for k in pa}


def _off_plane(res) -> float:
    """Largest out-of-plane quantity of a record: |y - y_0| of B and the EE (m), |roll|,
    |yaw change| (rad), |tau_x|, |tau_z| (N m)."""
    return float(max(np.abs(res.r_B[:, 1] - res.r_B[0, 1]).max(),
                     np.abs(res.ee[:, 1] - res.ee[0, 1]).max(),
                     np.abs(res.rpy[:, 0]).max(), np.abs(res.rpy[:, 2] - res.rpy[0, 2]).max(),
                     np.abs(res.tau[:, [0, 2]]).max()))


def paper_case(name: str, repeats: int) -> dict:
    sc = load_scenario(ROOT / "scenarios" / "paper" / f"{name}.yaml")
    robot, th0, trajectory, payload = prepare(sc)
    method, _ = make_method_for(sc, sc.method.name, robot, sc.task_spec())
    plan = plan_open_loop(method, robot, trajectory, th0, task=sc.task_spec(),
                          options=sc.plan_options(), hover=hover_for(sc, robot, th0),
                          payload=payload)
    K = max(plan.steps_completed, 2)
    t, th = plan.t[:K], plan.theta[:K]
    kw = {"desired": lambda ts: trajectory.sample_many(ts)[0],
          "payload_z_grasp_m": None if payload is None else payload.z_grasp_m}
    mode = sc.simulation_settings().mode
    pp = sc.payload_params()
    span = float(t[-1] - t[0])
    sample_dt = float(np.median(np.diff(t)))
    runs = {}
    for base in ("planar", "free_flyer"):
        rb = robot if base == robot.base else paper_robot(sc.uam_params(), base)
        hover = hover_for(sc, rb, th0)
        for dt in (1e-4, sample_dt):
            sim = ValidationSimulator(rb, SimulationSettings(mode=mode, dt_s=dt),
                                      hover=hover, payload=pp)
            runs[base, dt] = _timed(lambda sim=sim: sim.run(t, th, **kw), repeats)
    ref = runs[REFERENCE][2]
    rows = []
    for (base, dt), (wall, cpu, res) in runs.items():
        m = res.metrics()
        row = {"simulator": f"{base}{' (reference)' if (base, dt) == REFERENCE else ''}",
               "dt_s": dt, "wall_s_per_sim_s": wall / span, "cpu_s_per_sim_s": cpu / span,
               **{k: m[k] for k in FIGURES}}
        if (base, dt) != REFERENCE:
            row["diff_to_reference"] = _diff(res, ref)
        if base == "free_flyer":
            if dt != 1e-4:
                row["diff_to_free_flyer_1e-4"] = _diff(res, runs[base, 1e-4][2])
            row["off_plane_max"] = _off_plane(res)
        rows.append(row)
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
        wall, cpu, res = _timed(lambda sim=sim: sim.run(t, th), repeats)
        m = res.metrics()
        row = {"dt_s": dt, "wall_s_per_sim_s": wall / duration_s,
               "cpu_s_per_sim_s": cpu / duration_s,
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
        label = r.get("simulator", "free_flyer")
        figs = "  ".join(f"{k.replace('max_', '')} {r[k]:.4g}" for k in r
                         if k.startswith("max_"))
        print(f"  {label:<20} dt {r['dt_s']:.0e}  {r['wall_s_per_sim_s']:.3f} s/sim s "
              f"({1.0 / r['wall_s_per_sim_s']:.1f}x real time; CPU "
              f"{r['cpu_s_per_sim_s']:.3f} s/sim s)  {figs}")
        for key in ("diff_to_reference", "diff_to_free_flyer_1e-4", "diff_to_1e-4"):
            d = r.get(key)
            if d:
                print(f"      max |diff| {key[8:]}: "
                      + "  ".join(f"{k} {v:.1e}" for k, v in d.items()))
        if "off_plane_max" in r:
            print(f"      off the x-z plane: max {r['off_plane_max']:.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="*", default=PAPER)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--seven-s", type=float, default=5.0,
                    help="simulated seconds of the 7-DOF swing (0: skip it)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    cases = [paper_case(name, args.repeats) for name in args.scenarios]
    if args.seven_s > 0:
        cases.append(seven_dof_case(args.repeats, args.seven_s))
    for c in cases:
        _print(c)
    if args.json is not None:
        args.json.write_text(json.dumps(cases, indent=2))


if __name__ == "__main__":
    main()
