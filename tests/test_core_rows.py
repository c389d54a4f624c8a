"""The spatial core's rows and exact methods: contracts and physics on seeded random states.

A 7-DOF free flyer with mixed joint axes, offsets and full inertias (built in code) and the
paper's Table 1 robot on both bases.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from uamqp.core.methods import min_norm_solve
from uamqp.core.planner import integrate_configuration
from uamqp.core.result import StepResult, StepStatus
from uamqp.core.rows import RowBuilder, base_momentum, full_velocity
from uamqp.core.tasks import PLANAR_TASK, TaskSpec
from uamqp.errors import ParameterError, SolverNotFoundError
from uamqp.methods import make_method
from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
from uamqp.robot.state import RobotState
from uamqp.robot.table1 import UamParams

AXES = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 1, 0), (1, 0, 0)]


def _full_inertia(rng: np.random.Generator, scale: float) -> np.ndarray:
    """A physical full 3x3 inertia: random rotation of a positive diagonal."""
    R = pin.exp3(rng.normal(size=3))
    d = scale * (1.0 + rng.uniform(0.0, 0.5, 3))
    return R @ np.diag(d) @ R.T


def seven_dof_spec(gravity: float = 9.81, n: int = 7, seed: int = 7) -> ParametricUam:
    """A hexarotor-class UAV with an n-DOF arm: mixed axes, offsets, full inertias."""
    rng = np.random.default_rng(seed)
    links = []
    for i in range(n):
        links.append(LinkSpec3D(
            axis=AXES[i % len(AXES)], offset_xyz_m=(0.0, 0.0, 0.0) if i == 0 else
            tuple(rng.uniform(-0.03, 0.03, 2).tolist()) + (-0.12,),
            offset_rpy_rad=tuple(rng.uniform(-0.3, 0.3, 3).tolist()),
            mass_kg=0.25 - 0.02 * i, com_xyz_m=(0.01, -0.005, -0.06),
            inertia_kgm2=tuple(map(tuple, _full_inertia(rng, 4e-4)))))
    return ParametricUam(links=tuple(links), ee_xyz_m=(0.0, 0.0, -0.08), uav_mass_kg=3.0,
                         uav_inertia_kgm2=((0.05, 0.001, 0.0), (0.001, 0.06, 0.002),
                                           (0.0, 0.002, 0.09)), gravity_mps2=gravity,
                         name=f"test_uam_{n}dof")


def with_uav_cog_offset(robot, lever=(0.02, -0.01, -0.03)):
    """The same robot with the UAV CoG B (and the ``uav_cog`` frame) off the root frame's
    origin, as a URDF's root inertial origin usually is."""
    m = robot.model.copy()
    Y = m.inertias[robot.uav_joint]
    m.inertias[robot.uav_joint] = pin.Inertia(Y.mass, np.array(lever), Y.inertia)
    f = m.frames[robot.uav_frame]
    f.placement = pin.SE3(np.eye(3), np.array(lever))
    m.frames[robot.uav_frame] = f
    return replace(robot, model=m)


@pytest.fixture(scope="module", params=["cog_at_root", "cog_offset"])
def robot7(request):
    robot = build_parametric(seven_dof_spec(), "free_flyer")
    return robot if request.param == "cog_at_root" else with_uav_cog_offset(robot)


def random_state(robot, rng, base_scale: float = 0.5):
    """A random q (random base pose and attitude) and v."""
    theta = rng.uniform(-1.5, 1.5, robot.n)
    quat = rng.normal(size=4)
    pose = np.concatenate((rng.normal(size=3), quat / np.linalg.norm(quat)))
    q = robot.configuration(theta, pose)
    v = rng.normal(size=robot.nv) * base_scale
    return q, v


# -- tasks and registry -------------------------------------------------------------------
def test_task_spec_validates_and_normalises():
    t = TaskSpec(position_axes="zx", zero_torque_axes=["yaw", "roll"])
    assert t.position_axes == "xz" and t.zero_torque_axes == ("roll", "yaw")
    assert t.ee_rows.tolist() == [0, 2] and t.torque_rows.tolist() == [0, 2]
    assert TaskSpec(orientation=True).ee_rows.tolist() == [0, 1, 2, 3, 4, 5]
    for kwargs, field in [({"position_axes": "xq"}, "task.position_axes"),
                          ({"position_axes": "xx"}, "task.position_axes"),
                          ({"position_axes": ""}, "task.position_axes"),
                          ({"orientation": 1}, "task.orientation"),
                          ({"zero_torque_axes": ("pitch", "tilt")}, "task.zero_torque_axes")]:
        with pytest.raises(ParameterError) as e:
            TaskSpec(**kwargs)
        assert e.value.field == field


def test_registry_errors(robot7):
    with pytest.raises(SolverNotFoundError) as e:
        make_method("egjx", robot7, TaskSpec())
    assert "egj" in str(e.value)
    with pytest.raises(ParameterError) as e:
        make_method("gj", robot7, TaskSpec(), 1e-3, {"weight": 2.0})
    assert e.value.field == "method.options.weight" and "singular_condition" in str(e.value)
    with pytest.raises(ParameterError) as e:
        make_method("gj", paper_robot(), TaskSpec(position_axes="xyz"))
    assert e.value.field == "task.position_axes"
    with pytest.raises(ParameterError) as e:
        make_method("egj", robot7, TaskSpec(zero_torque_axes=()))
    assert e.value.field == "task.zero_torque_axes"
    with pytest.raises(ParameterError) as e:
        make_method("gj", robot7, TaskSpec(), -1.0)
    assert e.value.field == "ik.dt_s"
    with pytest.raises(ParameterError) as e:
        make_method("egj", robot7, TaskSpec(), 1e-3, {"singular_condition": 0.5})
    assert e.value.field == "method.options.singular_condition"
    m = make_method("egj", robot7, TaskSpec(), 1e-3, {"singular_condition": 1e6})
    assert m.options.singular_condition == 1e6


# -- rows -----------------------------------------------------------------------------------
def test_base_momentum_identity(robot7, rng):
    """p_b = M[:nb] v = J_Bb^T h with h = A_B v (Eq. 23), and the base rate of the rows
    reproduces v_b from (h, dq) (Eqs. 23-24)."""
    state = RobotState(robot7)
    builder = RowBuilder(state, TaskSpec())
    for _ in range(5):
        q, v = random_state(robot7, rng)
        state.update(q, v)
        h = state.A_B @ v
        M = pin.crba(robot7.model, robot7.model.createData(), q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(base_momentum(state, h), M[:6] @ v, atol=1e-10)
        rows = builder.build(state, h)
        np.testing.assert_allclose(rows.base_rate(v[state.iv_arm]), v[:6], atol=1e-10)


def test_rows_on_random_states(robot7, rng):
    """J* dq + drift is the EE twist and F dq + k_free the arm's body-frame angular momentum
    of the motion (v_b, dq) that has momentum h, for any dq (Eqs. 25, 32, 34)."""
    task = TaskSpec(position_axes="xz", orientation=True, zero_torque_axes=("roll", "yaw"))
    state = RobotState(robot7)
    builder = RowBuilder(state, task)
    for _ in range(5):
        q, v0 = random_state(robot7, rng)
        state.update(q)
        h = state.A_B @ v0
        rows = builder.build(state, h)
        dq = rng.normal(size=robot7.n)
        v = full_velocity(state, rows.base_rate(dq), dq)
        np.testing.assert_allclose(state.A_B @ v, h, atol=1e-10)  # momentum as given
        np.testing.assert_allclose(rows.J @ dq + rows.drift, (state.J_e @ v)[task.ee_rows],
                                   atol=1e-10)
        k_body = state.R_B.T @ (state.H_arm[3:] @ v)
        np.testing.assert_allclose(rows.F @ dq + rows.k_free, k_body[[0, 2]], atol=1e-10)
        target = rng.normal(size=3)
        np.testing.assert_allclose(rows.torque_rhs(target),
                                   (state.R_B.T @ target)[[0, 2]] - rows.k_free, atol=1e-12)


def _ee_after_momentum_conserving_motion(robot, q, h, dq, dt, substeps=20):
    """EE position after moving the arm at dq for dt with the base following v_b(h held):
    g = 0 and no external force, so h (about the moving B) is conserved with L = 0;
    integrated with RK2 on sub-steps."""
    state = RobotState(robot)
    builder = RowBuilder(state, TaskSpec(zero_torque_axes=()))

    def vel(qq):
        state.update(qq)
        return full_velocity(state, builder.build(state, h).base_rate(dq), dq)

    s = dt / substeps
    for _ in range(substeps):
        qm = integrate_configuration(robot, q, vel(q), 0.5 * s)
        q = integrate_configuration(robot, q, vel(qm), s)
    state.update(q)
    return state.ee.copy()


@pytest.mark.parametrize("offset", [False, True], ids=["cog_at_root", "cog_offset"])
def test_generalized_jacobian_against_finite_differences(rng, offset):
    """(ee(q_dt) - ee(q)) / dt -> J* dq + drift, error O(dt), along the momentum-conserving
    motion (g = 0, L = 0 so that K about B is conserved, arbitrary K)."""
    robot = build_parametric(seven_dof_spec(gravity=0.0), "free_flyer")
    if offset:
        robot = with_uav_cog_offset(robot)
    state = RobotState(robot)
    builder = RowBuilder(state, TaskSpec(zero_torque_axes=()))
    for _ in range(3):
        q, _ = random_state(robot, rng)
        h = np.concatenate((np.zeros(3), rng.normal(size=3) * 0.05))
        dq = rng.normal(size=robot.n) * 0.5
        state.update(q)
        rows = builder.build(state, h)
        pred = rows.J @ dq + rows.drift
        errs = []
        for dt in (1e-3, 1e-4):
            ee1 = _ee_after_momentum_conserving_motion(robot, q, h, dq, dt)
            errs.append(np.linalg.norm((ee1 - state.ee) / dt - pred))
        assert errs[1] < 0.2 * errs[0] + 1e-9  # first order in dt
        assert errs[1] < 1e-3 * (np.linalg.norm(pred) + 1e-3)


def test_planar_base_rows_equal_the_free_flyer_rows_in_the_plane(rng):
    """On the paper's robot the planar base and the free flyer (posed in the x-z plane, the
    planar attitude phi about -y) give the same J*, drift, pitch row and its right-hand side
    (Eq. 34): the planar base is the free flyer restricted to x, z and pitch. The planar
    rows themselves are pinned to the deleted planar wing by tests/test_one_core.py."""
    params = UamParams.table1(3)
    planar, flyer = paper_robot(params, "planar"), paper_robot(params, "free_flyer")
    s_p, s_f = RobotState(planar), RobotState(flyer)
    b_p, b_f = RowBuilder(s_p, PLANAR_TASK), RowBuilder(s_f, PLANAR_TASK)
    for _ in range(4):
        x, z, phi = rng.normal(size=3)
        theta = rng.uniform(-1.5, 1.5, 3)
        L_x, L_z, K_phi = rng.normal(size=3)
        k_t = float(rng.normal())
        s_p.update(planar.configuration(theta, (x, z, phi)))
        quat = pin.Quaternion(pin.exp3(np.array([0.0, -phi, 0.0]))).coeffs()
        s_f.update(flyer.configuration(theta, np.concatenate(((x, 0.0, z), quat))))
        h6 = np.array([L_x, 0.0, L_z, 0.0, -K_phi, 0.0])  # K_phi = -K_y
        rp, rf = b_p.build(s_p, h6), b_f.build(s_f, h6)
        np.testing.assert_allclose(rp.J, rf.J, atol=1e-12)
        np.testing.assert_allclose(rp.drift, rf.drift, atol=1e-12)
        np.testing.assert_allclose(rp.F, rf.F, atol=1e-12)
        target = np.array([0.0, -k_t, 0.0])
        np.testing.assert_allclose(rp.torque_rhs(target), rf.torque_rhs(target), atol=1e-12)


# -- methods --------------------------------------------------------------------------------
def test_min_norm_solve_is_the_pseudo_inverse(rng):
    A = rng.normal(size=(4, 7))
    b = rng.normal(size=4)
    x, cond = min_norm_solve(A, b)
    np.testing.assert_allclose(x, np.linalg.pinv(A) @ b, atol=1e-12)
    assert cond == pytest.approx(np.linalg.cond(A), rel=1e-10)


def test_egj_holds_arm_momentum_at_target(robot7, rng, unlimited):
    """7 DOF, 3 position + 3 torque rows: the EE moves as commanded, the arm's angular
    momentum about B reaches its target on all three axes (row residual < 1e-10), and the
    system momentum is the one given."""
    task = TaskSpec()
    method = unlimited(make_method("egj", robot7, task, 1e-3))
    state = RobotState(robot7)
    for _ in range(5):
        q, v0 = random_state(robot7, rng, base_scale=0.2)
        state.update(q)
        h = state.A_B @ v0
        v_task = rng.normal(size=3) * 0.1
        target = rng.normal(size=3) * 0.05
        res = method.solve(state, h, v_task, target)
        assert isinstance(res, StepResult) and res.status is StepStatus.SOLVED
        assert res.dq.shape == (7,) and res.base_rate.shape == (6,)
        v = full_velocity(state, res.base_rate, res.dq)
        np.testing.assert_allclose(state.H_arm[3:] @ v, target, atol=1e-10)
        np.testing.assert_allclose((state.J_e @ v)[:3], v_task, atol=1e-10)
        np.testing.assert_allclose(state.A_B @ v, h, atol=1e-10)
        assert res.torque_residual < 1e-10 and res.tracking_residual < 1e-10
        assert set(res.info) == {"track_x", "track_y", "track_z", "torque_roll",
                                 "torque_pitch", "torque_yaw"}


def test_gj_is_min_norm_and_reports_the_torque_row(robot7, rng):
    """gj: J* dq = v_task - drift with dq in the row space of J* (min norm, Eq. 8); its
    torque residual is the arm-momentum mismatch the UAV must absorb."""
    method = make_method("gj", robot7, TaskSpec(), 1e-3)
    state = RobotState(robot7)
    q, v0 = random_state(robot7, rng)
    state.update(q)
    h = state.A_B @ v0
    res = method.solve(state, h, np.array([0.05, -0.02, 0.01]), np.zeros(3))
    rows = method.rows
    np.testing.assert_allclose(res.dq, np.linalg.pinv(rows.J) @ (
        np.array([0.05, -0.02, 0.01]) - rows.drift), atol=1e-12)
    v = full_velocity(state, res.base_rate, res.dq)
    assert res.torque_residual == pytest.approx(
        np.linalg.norm(state.R_B.T @ (state.H_arm[3:] @ v)), rel=1e-9)


def test_egj_on_five_dof_is_insufficient_dof(rng, unlimited):
    robot5 = build_parametric(seven_dof_spec(n=5), "free_flyer")
    method = make_method("egj", robot5, TaskSpec(), 1e-3)
    state = RobotState(robot5)
    q, v = random_state(robot5, rng)
    state.update(q)
    h = state.A_B @ v
    for _ in range(2):  # every step
        res = method.solve(state, h, np.zeros(3), np.zeros(3))
        assert res.status is StepStatus.INSUFFICIENT_DOF and not res.status.usable
        assert np.array_equal(res.dq, np.zeros(5)) and np.isfinite(res.base_rate).all()
        assert "6 equality rows" in res.reason and "5 DOF" in res.reason
        assert "QP" in res.reason and "soft" in res.reason
    # 3 + 2 rows fit the 5 DOF
    ok = unlimited(make_method("egj", robot5, TaskSpec(zero_torque_axes=("roll", "pitch"))))
    assert ok.solve(state, h, np.zeros(3), np.zeros(3)).status is StepStatus.SOLVED


def test_non_finite_input_fails_by_name(robot7):
    method = make_method("gj", robot7, TaskSpec())
    state = RobotState(robot7).update(robot7.configuration(np.full(7, 0.3)))
    res = method.solve(state, np.full(6, np.nan), np.zeros(3), np.zeros(3))
    assert res.status is StepStatus.FAILED and "non-finite" in res.reason
    assert np.array_equal(res.dq, np.zeros(7))


@pytest.mark.parametrize("base", ["planar", "free_flyer"])
def test_folded_arm_is_singular(base):
    """Links 1 and 2 folded onto one line, link 3 along it: every joint moves the EE
    across the line only, so the x-z rows lose rank."""
    robot = paper_robot(UamParams.table1(3), base)
    method = make_method("egj", robot, PLANAR_TASK, 1e-3)
    state = RobotState(robot).update(robot.configuration(np.array([0.0, math.pi, 0.0])))
    res = method.solve(state, np.zeros(6), np.array([0.01, 0.01]), np.zeros(3))
    assert res.status is StepStatus.SINGULAR and not res.status.usable
    assert res.condition > 1e8
    assert np.array_equal(res.dq, np.zeros(3)) and np.isfinite(res.base_rate).all()
    assert "singular_condition" in res.reason
