"""Where the closed loop's reaction torque comes from (docs/closed_loop.md).

Runs the paper line (s6_egj_line, egj) open loop and closed loop (EE feedback 20 1/s and 0),
nominal and with +10 % arm mass in the simulated robot, and splits the closed loop's
recorded reaction torque: between control steps the arm rates are held (theta'' = 0), so
the recorded torque lacks the arm's inertial term, which the ideal velocity servo delivers as
an impulse at each rate change. Adding that impulse, spread over its control interval,
gives the interval-mean torque the UAV actually receives.

    PYTHONPATH=. python scripts/closed_loop_torque.py
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import yaml

from uamqp.runner import prepare, run_scenario
from uamqp.scenarios import load_scenario
from uamqp.scenarios.mismatch import simulated_robot
from uamqp.scenarios.shipped import shipped_dir
from uamqp.simulation.validation import arm_configuration


def scenario(loop: str, gain: float = 20.0, arm_mass_scale: float | None = None,
             integrator: str | None = None):
    data = yaml.safe_load((shipped_dir() / "paper" / "s6_egj_line.yaml").read_text())
    data["ik"] = {**data.get("ik", {}), "loop": loop}
    if loop == "closed":
        data["ik"]["ee_feedback_gain_per_s"] = gain
    if integrator:
        data["ik"]["integrator"] = integrator
    if arm_mass_scale is not None:
        data["validation"] = {**data["validation"], "model": {"arm_mass_scale": arm_mass_scale}}
    data.pop("paper", None)
    return load_scenario(yaml.safe_dump(data))


def impulse_torque(robot, sim) -> np.ndarray:
    """(N, 3) body moment about B of the arm's impulsive wrench on the UAV at each rate
    change (N m s): RNEA with v = 0, no gravity, a = (dv_b, d dtheta), the base velocity
    jump dv_b = -M_bb^-1 M_bm d dtheta (what the simulator applies)."""
    model = robot.model.copy()
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    nb, uav = robot.nb, robot.uav_joint
    B = model.frames[robot.uav_frame].placement.translation
    children = [j.joint_id for j in robot.arm if model.parents[j.joint_id] == uav]
    out = np.zeros((sim.t.size, 3))
    qa = arm_configuration(robot, sim.theta)
    for k in range(1, sim.t.size):
        d = sim.dtheta_replay[k] - sim.dtheta_replay[k - 1]
        q = np.concatenate([sim.q_base[k], qa[k]])
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        dvb = -np.linalg.solve(M[:nb, :nb], M[:nb, nb:] @ d)
        pin.rnea(model, data, q, np.zeros(model.nv), np.concatenate([dvb, d]))
        f = pin.Force.Zero()
        for j in children:
            f += data.liMi[j].act(data.f[j])
        F, n = -f.linear, -f.angular
        out[k] = n - np.cross(B, F)
    return out


def report(label: str, run) -> None:
    s = run.sim
    tau = np.linalg.norm(s.tau, axis=1)
    k = int(np.argmax(tau))
    m = run.metrics()
    print(f"{label:<34} max|tau| {tau.max():.3g} N m at t = {s.t[k]:.3f} s, "
          f"EE error {m['max_ee_error_m']:.3g} m, base phi {m['max_base_phi_rad']:.3g} rad")


def split(label: str, sc, run) -> None:
    """The closed loop's recorded torque, the impulses, and the interval means."""
    robot = prepare(sc)[0]
    sim_robot = simulated_robot(sc, robot)
    s, dt = run.sim, sc.ik.dt_s
    imp = impulse_torque(sim_robot, s)
    rec = np.linalg.norm(s.tau, axis=1)
    # the jump at t_k opens the interval [t_k, t_k+1) whose held torque is recorded at t_k;
    # the held torque changes over the interval, so the mean uses both ends
    mean = 0.5 * (s.tau[1:-1] + s.tau[2:]) + imp[1:-1] / dt
    ang = np.abs(np.diff(s.rpy[:, 1]))
    print(f"{label:<34} recorded {rec.max():.3g}, impulses/dt "
          f"{np.linalg.norm(imp / dt, axis=1).max():.3g}, interval mean "
          f"{np.linalg.norm(mean, axis=1).max():.3g} N m; corr(recorded, -impulse/dt) = "
          f"{np.corrcoef(s.tau[1:, 1], -imp[1:, 1] / dt)[0, 1]:.6f}; max pitch step "
          f"{ang.max():.3g} rad")


def main() -> None:
    cases = [("open loop (euler)", scenario("open")),
             ("open loop (heun)", scenario("open", integrator="heun")),
             ("closed loop, K = 20 1/s", scenario("closed", 20.0)),
             ("closed loop, K = 0", scenario("closed", 0.0)),
             ("open loop, +10 % arm mass", scenario("open", arm_mass_scale=1.1)),
             ("closed loop K = 20, +10 % arm mass", scenario("closed", 20.0, 1.1))]
    runs = {}
    for label, sc in cases:
        runs[label] = (sc, run_scenario(sc))
        report(label, runs[label][1])
    for label, (sc, run) in runs.items():
        if sc.ik.loop == "closed":
            split(label, sc, run)


if __name__ == "__main__":
    main()
