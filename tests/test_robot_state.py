"""RobotState: the per-state momentum and kinematics of the core, against Pinocchio's own
algorithms (the paper robot's hand formulas are in tests/test_model.py)."""

import numpy as np
import pinocchio as pin
import pytest

from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
from uamqp.robot.state import RobotState, skew


def seven_dof() -> ParametricUam:
    axes = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 1, 0), (1, 0, 0)]
    rng = np.random.default_rng(7)
    links = []
    for i, ax in enumerate(axes):
        A = rng.normal(size=(3, 3)) * 2e-4
        inertia = A @ A.T + np.eye(3) * 3e-4
        links.append(LinkSpec3D(axis=ax, offset_xyz_m=(0.01 * i, 0.0, -0.08 if i else 0.0),
                                mass_kg=0.3 - 0.02 * i, com_xyz_m=(0.005, -0.003, -0.04),
                                inertia_kgm2=inertia.tolist()))
    return ParametricUam(links=tuple(links), ee_xyz_m=(0.0, 0.0, -0.06), uav_mass_kg=4.0,
                         uav_inertia_kgm2=[[0.08, 0.001, 0.0], [0.001, 0.09, 0.0],
                                           [0.0, 0.0, 0.15]],
                         mount_xyz_m=(0.02, 0.0, -0.08), mount_rpy_rad=(0.0, 0.1, 0.0))


ROBOTS = {
    "paper_planar": lambda: paper_robot(base="planar"),
    "paper_free_flyer": lambda: paper_robot(base="free_flyer"),
    "seven_dof_free_flyer": lambda: build_parametric(seven_dof(), "free_flyer"),
    "seven_dof_planar_base": lambda: build_parametric(seven_dof(), "planar"),
}


def random_state(robot, rng):
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    if robot.base == "free_flyer":
        q[:3] = rng.normal(size=3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
    return q, rng.normal(size=robot.nv)


@pytest.mark.parametrize("name", ROBOTS)
def test_momentum_identities(name):
    robot = ROBOTS[name]()
    st = RobotState(robot)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, v = random_state(robot, rng)
        st.update(q, v)
        h = st.momentum()
        data = robot.model.createData()
        hg = pin.computeCentroidalMomentum(robot.model, data, q, v)
        np.testing.assert_allclose(h[:3], hg.linear, atol=1e-12)
        np.testing.assert_allclose(h[3:], hg.angular + np.cross(st.com - st.r_B, hg.linear),
                                   atol=1e-12)
        # the base rows of M are the base momentum: p_b = J_Bb^T h (Eq. 23)
        np.testing.assert_allclose(st.M[: robot.nb] @ v, st.J_Bb.T @ h, atol=1e-12)
        np.testing.assert_allclose(np.hstack([st.M_bb, st.M_bm]), st.M[: robot.nb], atol=1e-14)
        # the UAV body's own momentum, from its spatial velocity and inertia
        pin.forwardKinematics(robot.model, data, q, v)
        Y = robot.model.inertias[robot.uav_joint]
        oMu = data.oMi[robot.uav_joint]
        hu = oMu.act(Y * data.v[robot.uav_joint])  # world frame, about the world origin
        L_u = hu.linear
        K_u_B = hu.angular - np.cross(st.r_B, L_u)
        np.testing.assert_allclose(h - st.H_arm @ v, np.hstack([L_u, K_u_B]), atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_ee_jacobian_matches_finite_differences(name):
    robot = ROBOTS[name]()
    st = RobotState(robot)
    rng = np.random.default_rng(2)
    q, v = random_state(robot, rng)
    st.update(q)
    eps = 1e-7
    ee_p = RobotState(robot).update(pin.integrate(robot.model, q, v * eps)).ee
    ee_m = RobotState(robot).update(pin.integrate(robot.model, q, -v * eps)).ee
    np.testing.assert_allclose((ee_p - ee_m) / (2 * eps), st.J_e[:3] @ v, atol=1e-6)


def test_weight_moments_and_arm_com():
    robot = ROBOTS["seven_dof_free_flyer"]()
    st = RobotState(robot)
    q, _ = random_state(robot, np.random.default_rng(3))
    st.update(q)
    m, mu = st.total_mass_kg, st.uav_mass_kg
    np.testing.assert_allclose(m * st.com, mu * st.uav_com + (m - mu) * st.arm_com, atol=1e-12)
    g = np.array([0.0, 0.0, -robot.gravity_mps2])
    np.testing.assert_allclose(st.arm_gravity_moment,
                               np.cross(st.arm_com - st.r_B, (m - mu) * g), atol=1e-12)
    np.testing.assert_allclose(st.com_gravity_moment, skew(st.com - st.r_B) @ (m * g),
                               atol=1e-12)
