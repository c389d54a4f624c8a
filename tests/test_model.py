"""The paper's planar robot (``paper_robot(UamParams, "planar")``, a RobotModel) against
hand-written planar kinematics and finite differences, through RobotState.

Planar convention (docs/conventions.md): the robot moves in the world x-z plane; phi turns
+x toward +z, i.e. it is a rotation about -y, so a planar angular quantity in the phi sense
is minus the world y component of its 3-D counterpart.
"""

import math

import numpy as np
import pytest

from uamqp.errors import ConfigurationError, ParameterError
from uamqp.robot import RobotState, paper_robot
from uamqp.robot.initial import balanced_last_joint
from uamqp.robot.table1 import LinkParams, UamParams

XZ = [0, 2]


def hand_points(params: UamParams, q: np.ndarray):
    """Planar forward kinematics by hand (docs/conventions.md): EE and link-CoG points in
    (x, z), for q = (x, z, phi of the UAV CoG, q_1..q_n)."""
    x, z, phi = q[:3]
    c, s = math.cos(phi), math.sin(phi)
    p = np.array([x + params.mount_x_m * c - params.mount_z_m * s,
                  z + params.mount_x_m * s + params.mount_z_m * c])
    th = phi
    cogs = []
    for link, qi in zip(params.links, q[3:]):
        th += qi
        u = np.array([math.sin(th), -math.cos(th)])
        cogs.append(p + link.com_m * u)
        p = p + link.length_m * u
    return p, cogs


def _params(robot) -> UamParams:
    return UamParams.table1(robot.n)


def _random_q(robot, rng) -> np.ndarray:
    q = rng.uniform(-math.pi, math.pi, robot.nv)
    q[:2] = rng.normal(size=2)
    return q


def test_paper_robot_layout(paper_n):
    """nb = 3 base DOF (x, z, phi) then the n arm joints; q and v coincide (no Lie group)."""
    assert paper_n.base == "planar" and paper_n.nb == 3
    assert paper_n.nq == paper_n.nv == 3 + paper_n.n
    p = _params(paper_n)
    assert paper_n.total_mass_kg == pytest.approx(p.total_mass_kg, abs=1e-12)
    assert paper_n.uav_mass_kg == pytest.approx(p.uav_mass_kg, abs=1e-12)
    q = np.r_[0.1, -0.2, 0.3, np.arange(paper_n.n) * 0.1]
    np.testing.assert_array_equal(paper_n.configuration(q[3:], q[:3]), q)


def test_ee_and_com_match_hand_formula(paper_n, rng):
    st = RobotState(paper_n)
    p = _params(paper_n)
    masses = [lk.mass_kg for lk in p.links]
    for _ in range(20):
        q = _random_q(paper_n, rng)
        st.update(q)
        ee, cogs = hand_points(p, q)
        np.testing.assert_allclose(st.ee[XZ], ee, atol=1e-12)
        assert st.ee[1] == pytest.approx(0.0, abs=1e-15)
        np.testing.assert_allclose(st.r_B[XZ], q[:2], atol=1e-15)
        arm_com = sum(m * c for m, c in zip(masses, cogs)) / sum(masses)
        np.testing.assert_allclose(st.arm_com[XZ], arm_com, atol=1e-12)
        com = (p.uav_mass_kg * q[:2] + sum(masses) * arm_com) / p.total_mass_kg
        np.testing.assert_allclose(st.com[XZ], com, atol=1e-12)
        # the arm weight's moment about B, phi sense: -(x_arm - x_B) m_arm g
        g_moment = -(arm_com[0] - q[0]) * sum(masses) * p.gravity_mps2
        assert -st.arm_gravity_moment[1] == pytest.approx(g_moment, abs=1e-12)
        np.testing.assert_allclose(st.arm_gravity_moment[[0, 2]], 0.0, atol=1e-15)


def test_ee_jacobian_finite_difference(paper_n, rng):
    st = RobotState(paper_n)
    eps = 1e-6
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, paper_n.nv)
        st.update(q)
        J = st.J_e.copy()
        Jfd = np.zeros((3, paper_n.nv))
        for k in range(paper_n.nv):
            dq = np.zeros(paper_n.nv)
            dq[k] = eps
            ep = RobotState(paper_n).update(q + dq).ee
            em = RobotState(paper_n).update(q - dq).ee
            Jfd[:, k] = (ep - em) / (2 * eps)
        np.testing.assert_allclose(J[:3], Jfd, atol=1e-9)
        # the EE turns about -y with phi' + q_1' + ... + q_n': wy = -1 for every column but x, z
        np.testing.assert_allclose(J[4], np.r_[0.0, 0.0, -np.ones(paper_n.n + 1)], atol=1e-15)
        np.testing.assert_allclose(J[[1, 3, 5]], 0.0, atol=1e-15)
        np.testing.assert_allclose(st.J_eb, J[:, :3], atol=0)
        np.testing.assert_allclose(st.J_em, J[:, 3:], atol=0)


def _hand_momentum(p: UamParams, q: np.ndarray, v: np.ndarray, P: np.ndarray, eps=1e-6):
    """(L (x, z), K about P in the phi sense, L_arm, K_arm about P) by hand: sums of
    m_i v_ci and I_i w_i + m_i (c_i - P) x v_ci, the link-CoG velocities by central
    differences of the hand kinematics."""
    _, cogs = hand_points(p, q)
    _, cp = hand_points(p, q + eps * v)
    _, cm = hand_points(p, q - eps * v)
    L_arm, K_arm = np.zeros(2), 0.0
    for link, c, c1, c2 in zip(p.links, cogs, cp, cm):
        vc = (c1 - c2) / (2 * eps)
        L_arm += link.mass_kg * vc
        r = c - P
        K_arm += link.mass_kg * (r[0] * vc[1] - r[1] * vc[0])
    omegas = v[2] + np.cumsum(v[3:])
    K_arm += sum(lk.inertia_kgm2 * om for lk, om in zip(p.links, omegas))
    rB = q[:2] - P
    L = p.uav_mass_kg * v[:2] + L_arm
    K = (K_arm + p.uav_inertia_kgm2 * v[2]
         + p.uav_mass_kg * (rB[0] * v[1] - rB[1] * v[0]))
    return L, K, L_arm, K_arm


def test_momentum_matrix_matches_hand_sums(paper_n, rng):
    """[L; K_B] = A_B v and the arm's H_arm v against the hand sums about B; the base rows of
    the joint-space inertia give the paper's [L_x, L_z, K_phi] (Eq. 23)."""
    p = _params(paper_n)
    st = RobotState(paper_n)
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, paper_n.nv)
        v = rng.normal(size=paper_n.nv)
        st.update(q, v)
        L, K, L_arm, K_arm = _hand_momentum(p, q, v, q[:2])
        h = st.momentum()
        np.testing.assert_allclose(h[XZ], L, atol=1e-8)
        assert -h[4] == pytest.approx(K, abs=1e-8)
        np.testing.assert_allclose(h[[1, 3, 5]], 0.0, atol=1e-12)
        ha = st.arm_momentum()
        np.testing.assert_allclose(ha[XZ], L_arm, atol=1e-8)
        assert -ha[4] == pytest.approx(K_arm, abs=1e-8)
        p_b = st.M_bb @ v[:3] + st.M_bm @ v[3:]
        np.testing.assert_allclose(p_b, [L[0], L[1], K], atol=1e-8)
        np.testing.assert_allclose(st.base_momentum(h), p_b, atol=1e-12)


def test_momentum_about_any_point_and_its_rate_law(paper_n, rng):
    """The hand sum about any point P equals K_B + (r_B - P) x L (the shift law of the
    momentum about B that the core stores); about the system CoG it matches Pinocchio's
    centroidal momentum."""
    import pinocchio as pin

    p = _params(paper_n)
    st = RobotState(paper_n)
    q = rng.uniform(-1.0, 1.0, paper_n.nv)
    v = rng.normal(size=paper_n.nv)
    st.update(q, v)
    h = st.momentum()
    L3, KB3 = h[:3], h[3:]
    for P in (rng.normal(size=2), rng.normal(size=2), st.com[XZ]):
        _, K_hand, _, _ = _hand_momentum(p, q, v, P)
        P3 = np.array([P[0], 0.0, P[1]])
        KP3 = KB3 + np.cross(st.r_B - P3, L3)
        assert -KP3[1] == pytest.approx(K_hand, abs=1e-8)
    hg = pin.computeCentroidalMomentum(paper_n.model, paper_n.model.createData(), q, v)
    KG3 = KB3 + np.cross(st.r_B - st.com, L3)
    np.testing.assert_allclose(KG3, hg.angular, atol=1e-12)
    np.testing.assert_allclose(L3, hg.linear, atol=1e-12)


def test_balanced_initial_configurations_match_the_issue():
    cases = [(2, [0.3], -1.3899), (3, [0.6, -1.7333], 1.0273), (3, [-0.6, 2.6], -1.9045),
             (3, [-0.4, 1.7], -2.5333)]
    for n, first, last in cases:
        robot = paper_robot(UamParams.table1(n), "planar")
        theta = balanced_last_joint(robot, first)
        assert theta.shape == (n,)
        np.testing.assert_array_equal(theta[:-1], first)
        assert theta[-1] == pytest.approx(last, abs=1e-4)
        st = RobotState(robot).update(robot.configuration(theta))
        assert abs(st.arm_com[0] - st.r_B[0]) < 1e-14
        assert np.abs(st.arm_gravity_moment).max() < 1e-12


def test_balanced_last_joint_errors():
    robot = paper_robot(UamParams.table1(3), "planar")
    with pytest.raises(ParameterError, match="initial.q_rad") as err:
        balanced_last_joint(robot, [0.1])
    assert err.value.field == "initial.q_rad"
    with pytest.raises(ParameterError, match="initial.q_rad"):
        balanced_last_joint(robot, [0.1, float("nan")])
    heavy_tip = UamParams(links=(LinkParams(mass_kg=5.0, com_m=0.13), LinkParams(mass_kg=0.1)))
    with pytest.raises(ConfigurationError):
        balanced_last_joint(paper_robot(heavy_tip, "planar"), [1.2])


@pytest.mark.parametrize("kwargs, field", [
    ({"uav_mass_kg": 0.0}, "uav_mass_kg"),
    ({"uav_mass_kg": float("nan")}, "uav_mass_kg"),
    ({"uav_inertia_kgm2": -1.0}, "uav_inertia_kgm2"),
    ({"links": ()}, "links"),
    ({"mount_z_m": float("inf")}, "mount_z_m"),
])
def test_bad_uam_parameters_name_the_field(kwargs, field):
    with pytest.raises(ParameterError) as err:
        UamParams(**kwargs)
    assert err.value.field == field
    assert field in str(err.value)


@pytest.mark.parametrize("kwargs, field", [
    ({"mass_kg": -1.0}, "mass_kg"),
    ({"inertia_kgm2": 0.0}, "inertia_kgm2"),
    ({"length_m": float("nan")}, "length_m"),
    ({"q_min_rad": 1.0, "q_max_rad": 0.5}, "q_min_rad"),
    ({"dq_max_rad_s": 0.0}, "dq_max_rad_s"),
])
def test_bad_link_parameters_name_the_field(kwargs, field):
    with pytest.raises(ParameterError) as err:
        LinkParams(**kwargs)
    assert err.value.field.endswith(field)
    with pytest.raises(ParameterError, match="n_links"):
        UamParams.table1(0)


def test_table1_limits_reach_the_robot():
    """Each link's q_min/q_max/dq_max become the arm joint's limits of the RobotModel."""
    links = (LinkParams(q_min_rad=-1.0, q_max_rad=2.0, dq_max_rad_s=3.0), LinkParams(),
             LinkParams(q_min_rad=0.5, q_max_rad=0.7))
    robot = paper_robot(UamParams(links=links), "planar")
    np.testing.assert_array_equal(robot.q_min, [-1.0, -2.9, 0.5])
    np.testing.assert_array_equal(robot.q_max, [2.0, 2.9, 0.7])
    np.testing.assert_array_equal(robot.dq_max, [3.0, 4.0, 4.0])


def test_payload_model_adds_mass_at_the_tip():
    robot = paper_robot(UamParams.table1(3), "planar")
    loaded = robot.with_payload(0.2)
    theta = np.array([0.3, 0.2, -0.4])
    a = RobotState(robot).update(robot.configuration(theta))
    b = RobotState(loaded).update(loaded.configuration(theta))
    assert b.total_mass_kg == pytest.approx(a.total_mass_kg + 0.2)
    assert loaded.payload_kg == pytest.approx(0.2)
    np.testing.assert_allclose(b.ee, a.ee, atol=1e-15)
    expected = (a.arm_com * a.arm_mass_kg + 0.2 * a.ee) / (a.arm_mass_kg + 0.2)
    np.testing.assert_allclose(b.arm_com, expected, atol=1e-12)
    assert robot.with_payload(0.0) is robot
    with pytest.raises(ParameterError, match="payload"):
        robot.with_payload(-1.0)
