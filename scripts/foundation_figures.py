"""Print the foundation's measured figures on the one core: static-equilibrium drift,
free-floating momentum drift, and the validation simulator's speed.

* static drift: the paper robot (Table 1, planar base) held at each canonical balanced start
  (``balanced_last_joint``) under the hover PID for 2 s;
* momentum drift: g = 0 and no thrust or torque (``free`` mode), the 3-DOF arm swinging
  2 s at RK4 1e-4 s, on the planar base and on the free flyer; the momentum of the 3-D
  record (Pinocchio's centroidal momentum h_G = [L; K_G] of (q_base, theta, v_base,
  dtheta)) must stay at its initial value;
* speed: a 5 s swing of the 3-DOF arm, planar base, at 1e-4 s and at the 1 ms default
  (wall and CPU time: the CPU time is the figure on a shared machine).

    python scripts/foundation_figures.py [--seconds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from uamqp import SimulationSettings, ValidationSimulator, balanced_last_joint, paper_robot
from uamqp.robot.table1 import UamParams

CANONICAL = {"line 2-DOF": (2, [0.3]), "line 3-DOF": (3, [0.6, -1.7333]),
             "circle 3-DOF": (3, [-0.6, 2.6]), "load 3-DOF": (3, [-0.4, 1.7])}


def static_drift() -> None:
    print("Static equilibrium, arm held at the canonical start, planar base, hover PID, 2 s "
          "(RK4 1 ms):")
    for label, (n, first) in CANONICAL.items():
        robot = paper_robot(UamParams.table1(n), "planar")
        q0 = balanced_last_joint(robot, first)
        t = np.linspace(0.0, 2.0, 2001)
        res = ValidationSimulator(robot).run(t, np.tile(q0, (t.size, 1)))
        m = res.metrics()
        print(f"  {label:<13} |dx| {m['max_base_dx_m']:.1e} m  |dz| {m['max_base_dz_m']:.1e} m"
              f"  |phi| {m['max_base_phi_rad']:.1e} rad  |tau| "
              f"{m['max_reaction_torque_Nm']:.1e} N m")


def centroidal_momentum(robot, res) -> np.ndarray:
    """(N, 6) h_G = [L; K_G] (world, angular about the system CoG) of every recorded
    instant, from Pinocchio's computeCentroidalMomentum on the record's (q, v)."""
    model, data = robot.model, robot.model.createData()
    out = np.empty((res.t.size, 6))
    for k in range(res.t.size):
        q = robot.configuration(res.theta[k], res.q_base[k])
        v = np.zeros(robot.nv)
        v[robot.base_v_indices] = res.v_base[k]
        v[robot.arm_v_indices] = res.dtheta_replay[k]
        out[k] = pin.computeCentroidalMomentum(model, data, q, v).vector
    return out


def momentum_drift() -> None:
    print("Free floating (g = 0, U = 0), 3-DOF arm swinging 2 s, RK4 1e-4 s, centroidal "
          "momentum of the record:")
    params = UamParams(links=UamParams.table1(3).links, gravity_mps2=0.0)
    t = np.linspace(0.0, 2.0, 2001)
    q = (1 - np.cos(np.outer(t, [1.3, 2.1, 2.9]))) * np.array([0.6, 0.5, 0.7])
    for base in ("planar", "free_flyer"):
        robot = paper_robot(params, base)
        res = ValidationSimulator(robot, SimulationSettings(mode="free", dt_s=1e-4)).run(t, q)
        h = centroidal_momentum(robot, res)
        d = np.abs(h - h[0])
        moved = np.abs(res.r_B - res.r_B[0]).max(axis=0)
        if base == "planar":  # the paper's L_x, L_z, K_G (about y)
            print(f"  {base:<10} max |L_x - L_x(0)| {d[:, 0].max():.1e} kg m/s, |L_z - L_z(0)| "
                  f"{d[:, 2].max():.1e} kg m/s, |K_G - K_G(0)| {d[:, 4].max():.1e} kg m^2/s; "
                  f"base moved {moved[0]:.3f} m in x")
        else:
            print(f"  {base:<10} max |L - L(0)| {d[:, :3].max():.1e} kg m/s, |K_G - K_G(0)| "
                  f"{d[:, 3:].max():.1e} kg m^2/s (all 3 axes); base moved "
                  f"{moved[0]:.3f} m in x, {moved[1]:.1e} m in y")


def sim_speed(seconds: float) -> None:
    robot = paper_robot(UamParams.table1(3), "planar")
    q0 = balanced_last_joint(robot, [0.6, -1.7333])
    t = np.linspace(0.0, seconds, int(round(seconds * 1000)) + 1)
    q = q0 + 0.2 * np.sin(t)[:, None]
    for dt in (1e-4, 1e-3):
        sim = ValidationSimulator(robot, SimulationSettings(dt_s=dt))
        t0, c0 = time.perf_counter(), time.process_time()
        sim.run(t, q)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"Validation simulator, planar base, {seconds:g} s trajectory at {dt:.0e} s RK4: "
              f"{wall:.2f} s wall, {cpu:.2f} s CPU ({cpu / seconds:.3f} CPU s per simulated "
              f"second)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0,
                    help="length of the timed trajectory (s)")
    args = ap.parse_args()
    static_drift()
    momentum_drift()
    sim_speed(args.seconds)
