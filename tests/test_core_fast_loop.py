"""The fast core step (issue 15) against its references: the preallocated RobotState, the
in-place rows, the float-written momentum model, the additive configuration step and the
per-step loop time of a plan. Every comparison is against an independent numpy/Pinocchio
computation of the same quantity, not against the code under test."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uamqp.core.momentum_model import K_ARM, K_RATE, RATE_SIZE, MomentumModel
from uamqp.core.planner import ConfigurationIntegrator, plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.core.rows import RowBuilder
from uamqp.core.tasks import PLANAR_TASK, TaskSpec
from uamqp.hover_pid import HoverPidParams
from uamqp.methods import make_method
from uamqp.payload import Payload, PayloadParams
from uamqp.robot.parametric import paper_robot
from uamqp.robot.state import RobotState

ROBOTS = {"planar": lambda: paper_robot(base="planar"),
          "free_flyer": lambda: paper_robot(base="free_flyer")}


def _random(robot, rng):
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    if robot.base == "free_flyer":
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
    return q, rng.normal(size=robot.nv)


@pytest.mark.parametrize("base", ROBOTS)
def test_state_update_equals_a_fresh_pinocchio_pass(base):
    """After a sequence of updates every attribute equals Pinocchio's own algorithms on a
    fresh Data (crba for the base rows, computeCentroidalMap + the CoG shift for A_B,
    updateFramePlacements for the frames): the in-place buffers and data views hold the
    current state, not a stale one."""
    robot = ROBOTS[base]()
    st = RobotState(robot)
    rng = np.random.default_rng(4)
    for _ in range(4):
        q, _ = _random(robot, rng)
        st.update(q)
        m, d = robot.model, robot.model.createData()
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(st.M_bb, M[: robot.nb, : robot.nb], atol=1e-12)
        np.testing.assert_allclose(st.M_bm, M[: robot.nb, robot.nb:], atol=1e-12)
        Ag = pin.computeCentroidalMap(m, d, q).copy()
        pin.updateFramePlacements(m, d)
        r_B = d.oMf[robot.uav_frame].translation
        A = Ag.copy()
        A[3:] += np.cross(d.com[0] - r_B, Ag[:3].T).T
        np.testing.assert_allclose(st.A_B, A, atol=1e-12)
        np.testing.assert_allclose(st.ee, d.oMf[robot.ee_frame].translation, atol=1e-14)
        np.testing.assert_allclose(st.R_B, d.oMf[robot.uav_frame].rotation, atol=1e-14)
        J = pin.computeFrameJacobian(m, d, q, robot.ee_frame, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(st.J_e, J, atol=1e-14)


def test_state_arrays_after_the_update():
    """The small vectors are new arrays per update (a kept ``ee`` keeps its value); the
    matrices are refreshed in place (a kept ``J_e`` follows the state)."""
    robot = ROBOTS["free_flyer"]()
    st = RobotState(robot)
    rng = np.random.default_rng(5)
    st.update(_random(robot, rng)[0])
    kept, ref, J = st.ee, st.ee.copy(), st.J_e
    st.update(_random(robot, rng)[0])
    np.testing.assert_array_equal(kept, ref)
    assert not np.allclose(kept, st.ee)
    assert J is st.J_e
    assert np.allclose(st.ee, RobotState(robot).update(st.q).ee, atol=1e-14)


def test_row_builder_rejects_another_state():
    robot = ROBOTS["planar"]()
    builder = RowBuilder(RobotState(robot), PLANAR_TASK)
    with pytest.raises(ValueError, match="builder's own"):
        builder.build(RobotState(robot), np.zeros(6))


def _cross(a, b):
    return np.cross(np.asarray(a), np.asarray(b))


@pytest.mark.parametrize("payload", [False, True], ids=["free", "load"])
def test_rates_equal_the_model_equations(payload):
    """rates_into (floats, one buffer) equals Eqs. 27-28, 31 written with numpy on a random
    state, with and without a load force (Eqs. 35-36)."""
    robot = ROBOTS["free_flyer"]()
    st = RobotState(robot)
    rng = np.random.default_rng(6)
    q, v = _random(robot, rng)
    st.update(q)
    load = Payload(PayloadParams(grasp_time_s=0.1), g=9.81, z_grasp_m=float(st.ee[2]) + 0.01)
    model = MomentumModel(robot, HoverPidParams(), load if payload else None, z_ref_m=0.1,
                          R_ref=pin.exp3(np.array([0.05, -0.1, 0.2])))
    h, integ, a_des = rng.normal(size=6), rng.normal(size=4) * 0.1, rng.normal(size=3)
    buf = np.full(RATE_SIZE, np.nan)
    model.rates_into(st, v, h, integ, 0.3, a_des, buf)
    r = model.rates(st, v, h, integ, 0.3, a_des)
    np.testing.assert_array_equal(buf[K_RATE], r.k_arm_rate)
    hv = model.hover
    tw = st.J_B @ v
    R = st.R_B
    U1 = hv.thrust(float(st.r_B[2]), float(tw[2]), float(integ[0]))
    tau = hv.torque(pin.log3(hv.R_ref.T @ R), R.T @ tw[3:], integ[1:])
    g = np.array([0.0, 0.0, -model.m_T * model.g])
    F = load.ee_force_3d(0.3, a_des, float(st.ee[2])) if payload else np.zeros(3)
    assert np.abs(F).max() > 0.1 or not payload
    np.testing.assert_allclose(r.F_load, F, atol=1e-14)
    np.testing.assert_allclose(r.dh[:3], U1 * R[:, 2] + g + F, atol=1e-12)  # Eq. 27
    m_F = _cross(st.ee - st.r_B, F)
    dK = R @ tau + _cross(st.com - st.r_B, g) + m_F - _cross(tw[:3], h[:3])  # Eq. 28
    np.testing.assert_allclose(r.dh[3:], dK, atol=1e-12)
    arm = st.H_arm @ v
    np.testing.assert_allclose(buf[K_ARM], arm[3:], atol=1e-14)
    w_a = np.array([0.0, 0.0, -st.arm_mass_kg * model.g])
    k_rate = _cross(st.arm_com - st.r_B, w_a) + m_F - _cross(tw[:3], arm[:3])  # Eq. 31
    np.testing.assert_allclose(r.k_arm_rate, k_rate, atol=1e-12)
    np.testing.assert_allclose(r.dinteg, np.r_[st.r_B[2] - 0.1, pin.log3(hv.R_ref.T @ R)],
                               atol=1e-14)


@pytest.mark.parametrize("base", ROBOTS)
def test_configuration_step_equals_pinocchio(base):
    """The additive arm step (q + v dt) equals pin.integrate's Lie-group step; the free
    flyer's root on R^3 x SO(3) equals p + R v dt, R exp3(w dt); the state's root rotation
    gives the same step as the quaternion's."""
    robot = ROBOTS[base]()
    step = ConfigurationIntegrator(robot)
    assert step.additive
    rng = np.random.default_rng(7)
    st = RobotState(robot)
    for _ in range(5):
        q, v = _random(robot, rng)
        dt = 1e-3
        out = step(q, v, dt)
        if robot.base != "free_flyer":
            np.testing.assert_array_equal(out, pin.integrate(robot.model, q, v * dt))
            continue
        va = v * dt
        va[:6] = 0.0
        ref = pin.integrate(robot.model, q, va)
        np.testing.assert_array_equal(out[7:], ref[7:])
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        np.testing.assert_allclose(out[:3], q[:3] + R @ v[:3] * dt, atol=1e-15)
        R1 = pin.Quaternion(out[6], out[3], out[4], out[5]).toRotationMatrix()
        np.testing.assert_allclose(R1, R @ pin.exp3(v[3:6] * dt), atol=1e-14)
        st.update(q)
        np.testing.assert_allclose(step(q, v, dt, st.R_root), out, atol=1e-15)


def _line(p0, d, T):
    class Sample:
        def __init__(self, p, v, a):
            self.p, self.v, self.a = p, v, a

    class Line:
        duration_s = T

        def sample(self, t):
            u = min(max(t / T, 0.0), 1.0)
            s = 10 * u**3 - 15 * u**4 + 6 * u**5
            ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / T
            dds = (60 * u - 180 * u**2 + 120 * u**3) / T**2
            return Sample(p0 + s * d, ds * d, dds * d)
    return Line()


def test_plan_records_the_loop_time_per_step():
    """loop_time_s: one entry per sample (like build_time_s), each at least the step's own
    build + solve time, summing to the IK wall time; NaN after a run that stops."""
    robot = ROBOTS["planar"]()
    theta0 = np.array([0.6, -1.7333, 1.0273])
    st = RobotState(robot).update(robot.configuration(theta0))
    method = make_method("egj", robot, PLANAR_TASK, 1e-3)
    plan = plan_open_loop(method, robot, _line(st.ee.copy(), np.array([0.1, 0, 0.05]), 0.2),
                          theta0)
    K = plan.steps_completed
    assert plan.final_status == "completed" and K == len(plan.t)
    assert plan.loop_time_s.shape == plan.build_time_s.shape
    assert np.isfinite(plan.loop_time_s).all()
    assert (plan.loop_time_s >= plan.build_time_s + plan.solve_time_s).all()
    assert abs(plan.loop_time_s.sum() - plan.ik_time_s) < 0.05 * plan.ik_time_s
    # a run that stops at its first step (6 rows on a 3-DOF arm): its loop time, then NaN
    flyer = ROBOTS["free_flyer"]()
    bad = make_method("egj", flyer, TaskSpec(), 1e-3)
    stop = plan_open_loop(bad, flyer, _line(st.ee.copy(), np.zeros(3), 0.01), theta0)
    assert stop.final_status == StepStatus.INSUFFICIENT_DOF.value
    assert np.isfinite(stop.loop_time_s[0]) and np.isnan(stop.loop_time_s[1:]).all()
