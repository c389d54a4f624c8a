"""Print the foundation's measured figures: static-equilibrium drift, free-floating momentum
drift, and the validation simulator's speed.

    python scripts/foundation_figures.py
"""

from __future__ import annotations

import time

import numpy as np

from uamqp.model import UamConfiguration, UamParams, balanced_last_joint, build_uam_model
from uamqp.simulation import SimulationSettings, ValidationSimulator

CANONICAL = {"line 2-DOF": (2, [0.3]), "line 3-DOF": (3, [0.6, -1.7333]),
             "circle 3-DOF": (3, [-0.6, 2.6]), "load 3-DOF": (3, [-0.4, 1.7])}


def static_drift() -> None:
    print("Static equilibrium, arm held at the canonical start, hover PID, 2 s:")
    for label, (n, first) in CANONICAL.items():
        params = UamParams.table1(n)
        q0 = balanced_last_joint(build_uam_model(params), first)
        t = np.linspace(0.0, 2.0, 2001)
        res = ValidationSimulator(params).run(t, np.tile(q0, (t.size, 1)))
        m = res.metrics()
        print(f"  {label:<13} |dx| {m['max_base_dx_m']:.1e} m  |dz| {m['max_base_dz_m']:.1e} m"
              f"  |phi| {m['max_base_phi_rad']:.1e} rad  |tau| "
              f"{m['max_reaction_torque_Nm']:.1e} N m")


def momentum_drift() -> None:
    print("Free floating (g = 0, U1 = U2 = 0), 3-DOF arm swinging 2 s, RK4 1e-4 s:")
    params = UamParams(links=UamParams.table1(3).links, gravity_mps2=0.0)
    t = np.linspace(0.0, 2.0, 2001)
    q = (1 - np.cos(np.outer(t, [1.3, 2.1, 2.9]))) * np.array([0.6, 0.5, 0.7])
    res = ValidationSimulator(params, SimulationSettings(mode="free")).run(t, q)
    cfg = UamConfiguration(build_uam_model(params))
    rows = []
    for k in range(res.t.size):
        cfg.update(np.r_[res.base[k], res.q[k]], np.r_[res.base_rate[k], res.dq[k]])
        L = cfg.momentum()
        d = cfg.com - cfg.r_uav
        rows.append([L[0], L[1], L[2] - (d[0] * L[1] - d[1] * L[0])])
    rows = np.array(rows)
    drift = np.abs(rows - rows[0]).max(axis=0)
    print(f"  max |L_x - L_x(0)| {drift[0]:.1e} kg m/s, |L_z - L_z(0)| {drift[1]:.1e} kg m/s, "
          f"|K_G - K_G(0)| {drift[2]:.1e} kg m^2/s; base moved "
          f"{np.abs(res.base[:, 0]).max():.3f} m")


def sim_speed() -> None:
    params = UamParams.table1(3)
    q0 = balanced_last_joint(build_uam_model(params), [0.6, -1.7333])
    t = np.linspace(0.0, 5.0, 5001)
    q = q0 + 0.2 * np.sin(t)[:, None]
    sim = ValidationSimulator(params)
    t0 = time.perf_counter()
    sim.run(t, q)
    wall = time.perf_counter() - t0
    print(f"Validation simulator, 5 s trajectory at 1e-4 s RK4: {wall:.2f} s wall "
          f"({wall / 5:.2f} s per simulated second)")


if __name__ == "__main__":
    static_drift()
    momentum_drift()
    sim_speed()
