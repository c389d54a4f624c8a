"""Physics of the validation simulator: equilibrium, free-floating momentum, statics."""

import numpy as np
import pytest

from uamqp.errors import ParameterError, SimulationError
from uamqp.model import UamConfiguration, UamParams, balanced_last_joint, build_uam_model
from uamqp.simulation import SimulationSettings, ValidationSimulator

CANONICAL = [(2, [0.3]), (3, [0.6, -1.7333]), (3, [-0.6, 2.6]), (3, [-0.4, 1.7])]


@pytest.mark.parametrize("n, first", CANONICAL, ids=["line2", "line3", "circle3", "load3"])
@pytest.mark.parametrize("mode", ["pid", "ideal"])
def test_static_equilibrium_at_canonical_start(n, first, mode):
    params = UamParams.table1(n)
    q0 = balanced_last_joint(build_uam_model(params), first)
    t = np.linspace(0.0, 2.0, 201)
    q = np.tile(q0, (t.size, 1))
    res = ValidationSimulator(params, SimulationSettings(mode=mode)).run(t, q)
    m = res.metrics()
    assert m["max_base_dx_m"] < 1e-9
    assert m["max_base_dz_m"] < 1e-9
    assert m["max_base_phi_rad"] < 1e-9
    assert m["max_reaction_torque_Nm"] < 1e-9
    # The arm's weight is all the UAV carries: R = (0, -m_arm g); hover thrust = m_T g.
    np.testing.assert_allclose(res.reaction_force[:, 1], -params.arm_mass_kg * 9.81, rtol=1e-9)
    if mode == "pid":
        np.testing.assert_allclose(res.U1, params.total_mass_kg * 9.81, rtol=1e-9)


def _momentum_about_com(params, res):
    uam = build_uam_model(params)
    cfg = UamConfiguration(uam)
    out = []
    for k in range(res.t.size):
        qf = np.r_[res.base[k], res.q[k]]
        vf = np.r_[res.base_rate[k], res.dq[k]]
        cfg.update(qf, vf)
        L = cfg.momentum()
        d = cfg.com - cfg.r_uav
        K_G = L[2] - (d[0] * L[1] - d[1] * L[0])
        out.append([L[0], L[1], K_G, cfg.com[0], cfg.com[1]])
    return np.array(out)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_free_floating_conserves_momentum(n):
    """g = 0, U1 = U2 = 0: L and K_G stay constant, the system CoG moves uniformly.

    (They start near zero, not exactly: the spline's slope at t = 0 is not exactly zero.)"""
    params = UamParams(links=UamParams.table1(n).links, gravity_mps2=0.0)
    t = np.linspace(0.0, 2.0, 401)
    rng = np.random.default_rng(n)
    amp, w = rng.uniform(0.3, 0.8, n), rng.uniform(1.0, 3.0, n)
    q = (1 - np.cos(np.outer(t, w))) * amp  # starts at rest
    res = ValidationSimulator(params, SimulationSettings(mode="free", dt_s=1e-4)).run(t, q)
    mom = _momentum_about_com(params, res)
    scale = params.total_mass_kg * 0.13 * 3.0  # ~ typical momentum magnitudes
    assert np.abs(mom[0, :3]).max() < 1e-6 * scale
    assert np.abs(mom[:, :3] - mom[0, :3]).max() < 1e-10 * scale
    v_com = mom[0, :2] / params.total_mass_kg
    drift = mom[:, 3:] - mom[0, 3:] - np.outer(res.t - res.t[0], v_com)
    assert np.abs(drift).max() < 1e-10
    # ...while the base really moved: the test is not vacuous.
    assert np.abs(res.base[:, 0]).max() > 1e-3


def test_slow_arm_reaction_torque_is_its_gravity_moment():
    params = UamParams.table1(3)
    uam = build_uam_model(params)
    q0 = balanced_last_joint(uam, [0.6, -1.7333])
    t = np.linspace(0.0, 4.0, 401)
    q = q0 + 0.4 * np.sin(2 * np.pi * t / 40.0)[:, None] * np.array([1.0, -0.5, 0.8])
    res = ValidationSimulator(params, SimulationSettings(mode="ideal")).run(t, q)
    cfg = UamConfiguration(uam)
    g_moment = np.array([cfg.update(np.r_[b, qq]).arm_gravity_moment
                         for b, qq in zip(res.base, res.q)])
    assert np.abs(g_moment).max() > 0.1  # the arm really swung its CoG sideways
    np.testing.assert_allclose(res.tau_reaction, g_moment, atol=2e-3 * np.abs(g_moment).max())


def test_reaction_torque_sign_follows_gravity_moment():
    """Arm CoG to +x of the UAV CoG: its weight turns the UAV clockwise (negative phi sense)."""
    params = UamParams.table1(2)
    t = np.linspace(0.0, 0.01, 11)
    q = np.tile([0.5, 0.2], (t.size, 1))
    res = ValidationSimulator(params, SimulationSettings(mode="ideal")).run(t, q)
    assert res.tau_reaction[0] < -0.5


def test_simulator_rejects_bad_input():
    sim = ValidationSimulator(UamParams.table1(2))
    with pytest.raises(SimulationError, match="shape"):
        sim.run(np.linspace(0, 1, 5), np.zeros((5, 3)))
    with pytest.raises(SimulationError, match="increasing"):
        sim.run(np.array([0.0, 0.0, 1.0]), np.zeros((3, 2)))
    with pytest.raises(SimulationError, match="NaN"):
        sim.run(np.linspace(0, 1, 3), np.array([[0, 0], [np.nan, 0], [0, 0]]))
    with pytest.raises(ParameterError, match="simulation.mode"):
        SimulationSettings(mode="adams")
    with pytest.raises(ParameterError, match="simulation.dt_s"):
        SimulationSettings(dt_s=0.0)


@pytest.mark.parametrize("mode", ["pid", "free"])
def test_base_accelerations_agree_with_pinocchio_aba(mode, rng):
    """Cross-check of the simulator's base solve with an independent algorithm: the joint
    torques RNEA needs for (a_b, q'') fed to ABA give back exactly (a_b, q''), and the base
    rows of those torques are the applied thrust/torque."""
    import pinocchio as pin

    from uamqp.simulation.validation import _Dynamics

    params = UamParams.table1(3)
    sim = ValidationSimulator(params, SimulationSettings(mode=mode))
    sim._prepare(None, 0.0)
    dyn = sim._free
    for _ in range(10):
        y = np.r_[rng.normal(size=3) * [0.1, 0.1, 0.2], rng.normal(size=3), rng.normal(size=2)]
        qm, dqm, ddqm = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        out = np.zeros(8)
        ax, az, ap, U1, U2, _ = sim._deriv(dyn, y, qm, dqm, ddqm, out)
        q = np.r_[y[:3], qm]
        v = np.r_[y[3:6], dqm]
        a = np.r_[ax, az, ap, ddqm]
        model, data = dyn.model, dyn.model.createData()
        tau = pin.rnea(model, data, q, v, a)
        Q_b = [-U1 * np.sin(y[2]), U1 * np.cos(y[2]), U2]
        np.testing.assert_allclose(tau[:3], Q_b, atol=1e-9)
        np.testing.assert_allclose(pin.aba(model, data, q, v, tau), a, atol=1e-9)
    assert isinstance(dyn, _Dynamics)
