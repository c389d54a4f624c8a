"""Physics of the validation simulator on the paper's planar robot (``paper_robot(...,
"planar")``): equilibrium, free-floating momentum, statics, torque sign, and the base
accelerations against Pinocchio's ABA.

The record is 3-D: the planar torque in the phi sense is -tau[:, 1] (phi turns +x toward +z,
a rotation about -y; docs/conventions.md).
"""

import numpy as np
import pytest

from uamqp.errors import ParameterError, SimulationError
from uamqp.robot import RobotState, paper_robot
from uamqp.robot.initial import balanced_last_joint
from uamqp.robot.table1 import UamParams
from uamqp.simulation import SimulationSettings, ValidationSimulator

CANONICAL = [(2, [0.3]), (3, [0.6, -1.7333]), (3, [-0.6, 2.6]), (3, [-0.4, 1.7])]


def _robot(n: int, **kw) -> tuple:
    params = UamParams(links=UamParams.table1(n).links, **kw)
    return params, paper_robot(params, "planar")


@pytest.mark.parametrize("n, first", CANONICAL, ids=["line2", "line3", "circle3", "load3"])
@pytest.mark.parametrize("mode", ["pid", "ideal"])
def test_static_equilibrium_at_canonical_start(n, first, mode):
    params, robot = _robot(n)
    q0 = balanced_last_joint(robot, first)
    t = np.linspace(0.0, 2.0, 201)
    q = np.tile(q0, (t.size, 1))
    res = ValidationSimulator(robot, SimulationSettings(mode=mode)).run(t, q)
    m = res.metrics()
    assert m["max_base_dx_m"] < 1e-9
    assert m["max_base_dy_m"] == 0.0
    assert m["max_base_dz_m"] < 1e-9
    assert m["max_base_phi_rad"] < 1e-9
    assert m["max_reaction_torque_Nm"] < 1e-9
    # The arm's weight is all the UAV carries: R = (0, 0, -m_arm g); hover thrust = m_T g.
    np.testing.assert_allclose(res.reaction_force[:, 2], -params.arm_mass_kg * 9.81, rtol=1e-9)
    np.testing.assert_allclose(res.reaction_force[:, :2], 0.0, atol=1e-9)
    if mode == "pid":
        np.testing.assert_allclose(res.U[:, 0], params.total_mass_kg * 9.81, rtol=1e-9)


def _momentum_about_com(robot, res):
    """Per record: (L (3), K_G (3), system CoG (3)) from RobotState at the recorded (q, v)."""
    st = RobotState(robot)
    out = []
    for k in range(res.t.size):
        q = robot.configuration(res.theta[k], res.q_base[k])
        v = np.r_[res.v_base[k], res.dtheta_replay[k]]
        st.update(q, v)
        h = st.momentum()
        L, K_B = h[:3], h[3:]
        K_G = K_B - np.cross(st.com - st.r_B, L)
        out.append(np.r_[L, K_G, st.com])
    return np.array(out)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_free_floating_conserves_momentum(n):
    """g = 0, U1 = U2 = 0: L and K_G stay constant, the system CoG moves uniformly.

    (They start near zero, not exactly: the spline's slope at t = 0 is not exactly zero.)"""
    params, robot = _robot(n, gravity_mps2=0.0)
    t = np.linspace(0.0, 2.0, 401)
    rng = np.random.default_rng(n)
    amp, w = rng.uniform(0.3, 0.8, n), rng.uniform(1.0, 3.0, n)
    q = (1 - np.cos(np.outer(t, w))) * amp  # starts at rest
    res = ValidationSimulator(robot, SimulationSettings(mode="free", dt_s=1e-4)).run(t, q)
    np.testing.assert_allclose(res.U, 0.0, atol=0)
    mom = _momentum_about_com(robot, res)
    scale = params.total_mass_kg * 0.13 * 3.0  # ~ typical momentum magnitudes
    assert np.abs(mom[0, :6]).max() < 1e-6 * scale
    assert np.abs(mom[:, :6] - mom[0, :6]).max() < 1e-10 * scale
    v_com = mom[0, :3] / params.total_mass_kg
    drift = mom[:, 6:] - mom[0, 6:] - np.outer(res.t - res.t[0], v_com)
    assert np.abs(drift).max() < 1e-10
    # ...while the base really moved and turned: the test is not vacuous.
    assert np.abs(res.q_base[:, 0]).max() > 1e-3
    assert np.abs(res.q_base[:, 2]).max() > 1e-3
    np.testing.assert_allclose(res.r_B[:, 1], 0.0, atol=1e-15)  # stays in its plane


def test_slow_arm_reaction_torque_is_its_gravity_moment():
    """Quasi-static swing with the base held (ideal): the arm's torque on the UAV is the
    moment of its weight about B (3-D, body = world at the locked attitude)."""
    _, robot = _robot(3)
    q0 = balanced_last_joint(robot, [0.6, -1.7333])
    t = np.linspace(0.0, 4.0, 401)
    q = q0 + 0.4 * np.sin(2 * np.pi * t / 40.0)[:, None] * np.array([1.0, -0.5, 0.8])
    res = ValidationSimulator(robot, SimulationSettings(mode="ideal")).run(t, q)
    st = RobotState(robot)
    g_moment = np.array([st.update(robot.configuration(qq, b)).arm_gravity_moment
                         for b, qq in zip(res.q_base, res.theta)])
    assert np.abs(g_moment[:, 1]).max() > 0.1  # the arm really swung its CoG sideways
    np.testing.assert_allclose(res.tau, g_moment, atol=2e-3 * np.abs(g_moment).max())
    np.testing.assert_array_equal(res.q_base[:, 1:], np.tile(res.q_base[0, 1:], (t.size, 1)))


def test_reaction_torque_sign_follows_gravity_moment():
    """Arm CoG to +x of the UAV CoG: its weight turns the UAV clockwise (negative phi sense,
    positive about world y)."""
    _, robot = _robot(2)
    t = np.linspace(0.0, 0.01, 11)
    q = np.tile([0.5, 0.2], (t.size, 1))
    st = RobotState(robot).update(robot.configuration(q[0]))
    assert st.arm_com[0] > st.r_B[0] + 0.05
    res = ValidationSimulator(robot, SimulationSettings(mode="ideal")).run(t, q)
    assert -res.tau[0, 1] < -0.5
    assert abs(res.tau[0, 0]) < 1e-12 and abs(res.tau[0, 2]) < 1e-12


def test_simulator_rejects_bad_input():
    sim = ValidationSimulator(paper_robot(UamParams.table1(2), "planar"))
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
    with pytest.raises(ParameterError, match="robot"):  # the Table 1 numbers are not a robot
        ValidationSimulator(UamParams.table1(2))  # type: ignore[arg-type]


@pytest.mark.parametrize("mode", ["pid", "free"])
def test_base_accelerations_agree_with_pinocchio_aba(mode, rng):
    """Cross-check of the simulator's base solve with an independent algorithm: the joint
    torques RNEA needs for (a_b, q'') fed to ABA give back exactly (a_b, q''), and the base
    rows of those torques are the applied thrust/torque in the planar form
    (-U1 sin phi, U1 cos phi, U2), U2 = -U[2] in the phi sense."""
    import pinocchio as pin

    robot = paper_robot(UamParams.table1(3), "planar")
    sim = ValidationSimulator(robot, SimulationSettings(mode=mode))
    sim._prepare(robot.base_configuration(), np.zeros(3), None)
    ws = sim._free
    model, data = robot.model, robot.model.createData()
    for _ in range(10):
        qb = rng.normal(size=3) * [0.1, 0.1, 0.2]
        y = np.r_[np.zeros(3), rng.normal(size=3), 0.1 * rng.normal(size=4)]
        qm, dqm, ddqm = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        a_b, U1, tau_body, _ = sim._deriv(ws, qb, y, qm, dqm, ddqm, np.zeros(10))
        q = np.r_[qb, qm]
        v = np.r_[y[3:6], dqm]
        a = np.r_[a_b, ddqm]
        tau = pin.rnea(model, data, q, v, a)
        U2 = -tau_body[1]
        np.testing.assert_allclose(tau[:3], [-U1 * np.sin(qb[2]), U1 * np.cos(qb[2]), U2],
                                   atol=1e-9)
        np.testing.assert_allclose(pin.aba(model, data, q, v, tau), a, atol=1e-9)
        if mode == "pid":
            assert U1 > 1.0
        else:
            assert U1 == 0.0 and U2 == 0.0
