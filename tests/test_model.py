"""The Pinocchio model against hand-written planar kinematics and finite differences."""

import math

import numpy as np
import pytest

from uamqp.errors import ConfigurationError, ParameterError
from uamqp.model import (
    LinkParams,
    UamConfiguration,
    UamParams,
    balanced_last_joint,
    build_uam_model,
)


def hand_points(params: UamParams, q: np.ndarray):
    """Planar forward kinematics by hand (docs/conventions.md): joint, link-CoG, EE points."""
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


def test_ee_and_com_match_hand_formula(uam_n, rng):
    cfg = UamConfiguration(uam_n)
    p = uam_n.params
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, uam_n.nv)
        q[:2] = rng.normal(size=2)
        cfg.update(q)
        ee, cogs = hand_points(p, q)
        np.testing.assert_allclose(cfg.ee, ee, atol=1e-12)
        masses = [lk.mass_kg for lk in p.links]
        arm_com = sum(m * c for m, c in zip(masses, cogs)) / sum(masses)
        np.testing.assert_allclose(cfg.arm_com, arm_com, atol=1e-12)
        com = (p.uav_mass_kg * q[:2] + sum(masses) * arm_com) / p.total_mass_kg
        np.testing.assert_allclose(cfg.com, com, atol=1e-12)
        g_moment = -(arm_com[0] - q[0]) * sum(masses) * p.gravity_mps2
        assert cfg.arm_gravity_moment == pytest.approx(g_moment, abs=1e-12)


def test_ee_jacobian_finite_difference(uam_n, rng):
    cfg = UamConfiguration(uam_n)
    eps = 1e-6
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, uam_n.nv)
        cfg.update(q)
        J = cfg.J_ee.copy()
        Jfd = np.zeros_like(J)
        for k in range(uam_n.nv):
            dq = np.zeros(uam_n.nv)
            dq[k] = eps
            ep = cfg.update(q + dq).ee.copy()
            em = cfg.update(q - dq).ee.copy()
            Jfd[:, k] = (ep - em) / (2 * eps)
        np.testing.assert_allclose(J, Jfd, atol=1e-9)


def test_momentum_matrix_matches_hand_sums(uam_n, rng):
    """[L; K_B] = H v against sum m_i v_ci and sum (I_i w_i + m_i (c_i - r_B) x v_ci),
    with the link-CoG velocities from central differences of the hand kinematics."""
    p = uam_n.params
    cfg = UamConfiguration(uam_n)
    eps = 1e-6
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, uam_n.nv)
        v = rng.normal(size=uam_n.nv)
        cfg.update(q, v)
        _, cogs = hand_points(p, q)
        _, cp = hand_points(p, q + eps * v)
        _, cm = hand_points(p, q - eps * v)
        L = p.uav_mass_kg * v[:2]
        K_arm = 0.0
        L_arm = np.zeros(2)
        for link, c, c1, c2 in zip(p.links, cogs, cp, cm):
            vc = (c1 - c2) / (2 * eps)
            L_arm += link.mass_kg * vc
            r = c - q[:2]
            K_arm += link.mass_kg * (r[0] * vc[1] - r[1] * vc[0])
        omegas = v[2] + np.cumsum(v[3:])
        K_arm += sum(lk.inertia_kgm2 * om for lk, om in zip(p.links, omegas))
        L = L + L_arm
        K = K_arm + p.uav_inertia_kgm2 * v[2]
        np.testing.assert_allclose(cfg.momentum(), np.r_[L, K], atol=1e-8)
        np.testing.assert_allclose(cfg.arm_momentum(), np.r_[L_arm, K_arm], atol=1e-8)


def test_balanced_initial_configurations_match_the_issue():
    cases = [(2, [0.3], -1.3899), (3, [0.6, -1.7333], 1.0273), (3, [-0.6, 2.6], -1.9045),
             (3, [-0.4, 1.7], -2.5333)]
    for n, first, last in cases:
        uam = build_uam_model(UamParams.table1(n))
        q = balanced_last_joint(uam, first)
        assert q[-1] == pytest.approx(last, abs=1e-4)
        cfg = UamConfiguration(uam).update(uam.neutral(q))
        assert abs(cfg.arm_com[0]) < 1e-14
        assert abs(cfg.arm_gravity_moment) < 1e-12


def test_balanced_last_joint_errors():
    uam = build_uam_model(UamParams.table1(3))
    with pytest.raises(ParameterError, match="initial_q"):
        balanced_last_joint(uam, [0.1])
    heavy_tip = UamParams(links=(LinkParams(mass_kg=5.0, com_m=0.13), LinkParams(mass_kg=0.1)))
    with pytest.raises(ConfigurationError):
        balanced_last_joint(build_uam_model(heavy_tip), [1.2])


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


def test_payload_model_adds_mass_at_the_tip():
    params = UamParams.table1(3)
    plain, loaded = build_uam_model(params), build_uam_model(params, payload_kg=0.2)
    q = plain.neutral(np.array([0.3, 0.2, -0.4]))
    a = UamConfiguration(plain).update(q)
    b = UamConfiguration(loaded).update(q)
    assert b.total_mass_kg == pytest.approx(a.total_mass_kg + 0.2)
    expected = (a.arm_com * a.arm_mass_kg + 0.2 * a.ee) / (a.arm_mass_kg + 0.2)
    np.testing.assert_allclose(b.arm_com, expected, atol=1e-12)
    with pytest.raises(ParameterError, match="payload_kg"):
        build_uam_model(params, payload_kg=-1.0)


def test_momentum_about_any_point_and_its_rate_law(uam_n, rng):
    """K_P from the matrix equals the hand sum about P; about the system CoG it matches
    Pinocchio's centroidal momentum; K_P - K_Q = (Q - P) x L."""
    import pinocchio as pin

    cfg = UamConfiguration(uam_n)
    q = rng.uniform(-1.0, 1.0, uam_n.nv)
    v = rng.normal(size=uam_n.nv)
    cfg.update(q, v)
    L = cfg.momentum()[:2]
    P, Q = rng.normal(size=2), rng.normal(size=2)
    KP = cfg.momentum_matrix_about(P)[2] @ v
    KQ = cfg.momentum_matrix_about(Q)[2] @ v
    d = Q - P
    assert KP - KQ == pytest.approx(d[0] * L[1] - d[1] * L[0], abs=1e-12)
    hg = pin.computeCentroidalMomentum(uam_n.model, uam_n.model.createData(), q, v)
    KG = cfg.momentum_matrix_about(cfg.com)[2] @ v
    assert KG == pytest.approx(-hg.angular[1], abs=1e-12)
    np.testing.assert_allclose(cfg.momentum_matrix_about(cfg.r_uav), cfg.H, atol=1e-15)
