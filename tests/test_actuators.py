"""Actuator limits (uamqp.qp.actuators, uamqp.simulation.actuators; docs/actuators.md): the
joint-torque row is RNEA on the next state, the rotors' torque margin is the hand-computed one
of a quadrotor (X) and a hexarotor, the torque-rate and effort rows hold on every step of a
QP run that adds them (a test harness: the step QP as a weighted least squares + box + G, h
on quadprog, the hard-row reference of docs/actuators.md's measurements; the step QP's own
soft rows are tested in tests/test_qp_limit_rows.py), bad input is named."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from uamqp.core.planner import plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.core.rows import RowBuilder, full_velocity
from uamqp.errors import ModelError, ParameterError
from uamqp.methods import known_method_names
from uamqp.qp.actuators import (
    JointTorqueLimit,
    TorqueRateLimit,
    reaction_torque_bound,
    resolve_tau_max,
)
from uamqp.qp.backends import DaqpBackend
from uamqp.qp.formulation import QpAnswer
from uamqp.qp.method import QpMethod
from uamqp.qp.options import QpOptions
from uamqp.robot import RobotState
from uamqp.robot.urdf import load_urdf
from uamqp.runner import hover_for, prepare
from uamqp.scenarios import load_scenario
from uamqp.simulation.actuators import Rotor, RotorSet, ServoSettings

ROOT = Path(__file__).resolve().parents[1]
ARM7 = ROOT / "scenarios" / "spatial" / "arm7_egj_line.yaml"
LIMITS3 = ROOT / "scenarios" / "qp" / "qp_egj_limits_3dof.yaml"
FIXTURE = ROOT / "tests" / "data" / "urdf" / "uam_fixture.urdf"


@cache
def _scenario(path: Path, **traj):
    data = yaml.safe_load(path.read_text())
    data["trajectory"].update(traj)
    sc = load_scenario(yaml.safe_dump(data), methods=known_method_names())
    robot, th0, trajectory, payload = prepare(sc)
    return sc, robot, th0, trajectory, payload


# -- the joint-torque row ------------------------------------------------------------------
@pytest.mark.parametrize("path", [ARM7, LIMITS3], ids=["arm7_free_flyer", "paper_planar"])
def test_joint_torque_row_is_rnea_on_the_next_state(path):
    """tau(dq) = S dq / dt + tau_0 equals Pinocchio's RNEA at (q, v_k) with the acceleration
    (v_next - v_k) / dt of the momentum model's base rate (Eqs. 23-24), on seeded random
    states, momenta and rates; the base rows of that RNEA call are dq-independent (the base
    recoils with its generalised momentum conserved)."""
    sc, robot, th0, _, _ = _scenario(path)
    rng = np.random.default_rng(7)
    state = RobotState(robot)
    builder = RowBuilder(state, sc.task_spec())
    lim = JointTorqueLimit(robot)
    dt, nb, n = 1e-3, robot.nb, robot.n
    data = robot.model.createData()
    for _ in range(5):
        theta = th0 + rng.uniform(-0.3, 0.3, n)
        state.update(robot.configuration(theta))
        rows = builder.build(state, rng.normal(0.0, 0.05, 6))
        dq_prev, dq = rng.normal(0.0, 0.5, n), rng.normal(0.0, 0.5, n)
        lim.commit(dq_prev)
        Sd, tau0 = lim.torque_affine(state, rows, dt)
        v_k = full_velocity(state, rows.base_rate(dq_prev), dq_prev)
        v_next = full_velocity(state, rows.base_rate(dq), dq)
        tau = pin.rnea(robot.model, data, state.q, v_k, (v_next - v_k) / dt)
        np.testing.assert_allclose(Sd @ dq + tau0, tau[nb:], rtol=1e-9, atol=1e-9)
        nle = pin.nonLinearEffects(robot.model, data, state.q, v_k)
        np.testing.assert_allclose(tau[:nb], nle[:nb], rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("path", [ARM7, LIMITS3], ids=["arm7_free_flyer", "paper_planar"])
def test_joint_torque_row_with_a_load_is_rnea_with_the_external_force(path):
    """After the grasp the load's force F (Eqs. 35-36) acts on the EE: tau(dq) equals the arm
    rows of RNEA with F as an external force at the EE point (-J_m^T F), on seeded random
    states, rates and forces; without the force the row is the unloaded one again."""
    sc, robot, th0, _, _ = _scenario(path)
    rng = np.random.default_rng(11)
    state = RobotState(robot)
    builder = RowBuilder(state, sc.task_spec())
    lim = JointTorqueLimit(robot)
    dt, nb, n = 1e-3, robot.nb, robot.n
    model, data = robot.model, robot.model.createData()
    frame = model.frames[robot.ee_frame]
    parent = frame.parentJoint
    for _ in range(5):
        theta = th0 + rng.uniform(-0.3, 0.3, n)
        state.update(robot.configuration(theta))
        rows = builder.build(state, rng.normal(0.0, 0.05, 6))
        dq_prev, dq = rng.normal(0.0, 0.5, n), rng.normal(0.0, 0.5, n)
        F = rng.normal(0.0, 3.0, 3)
        if robot.nb == 3:  # planar base: the force in the arm's plane (x, z)
            F[1] = 0.0
        lim.commit(dq_prev)
        lim.set_ee_force(F)
        Sd, tau0 = lim.torque_affine(state, rows, dt)
        v_k = full_velocity(state, rows.base_rate(dq_prev), dq_prev)
        v_next = full_velocity(state, rows.base_rate(dq), dq)
        pin.forwardKinematics(model, data, state.q)
        p_ee = (data.oMi[parent] * frame.placement).translation
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        fext[parent] = data.oMi[parent].actInv(pin.Force(F, np.cross(p_ee, F)))  # at 0, world
        tau = pin.rnea(model, data, state.q, v_k, (v_next - v_k) / dt, fext)
        np.testing.assert_allclose(Sd @ dq + tau0, tau[nb:], rtol=1e-9, atol=1e-9)
        lim.set_ee_force(None)
        _, tau00 = lim.torque_affine(state, rows, dt)
        np.testing.assert_allclose(tau00 - tau0, state.J_em[:3].T @ F, atol=1e-12)
        assert np.abs(state.J_em[:3].T @ F).max() > 1e-2  # the load's moment is not negligible


@pytest.mark.parametrize("path", [ARM7, LIMITS3], ids=["arm7_free_flyer", "paper_planar"])
def test_static_torque_row_is_the_weight_torque_at_the_next_configuration(path):
    """The static row's A dq - c is g(q_{k+1}) (RNEA at rest at the configuration the step
    reaches) to first order in dt: within 1e-5 N m at dt = 1 ms, the error shrinking ~dt^2
    (< 1/50 at dt / 10); a load force F adds its moment -J_m^T F at q_k (held over the
    step)."""
    from uamqp.qp.actuators import StaticTorqueLimit

    sc, robot, th0, _, _ = _scenario(path)
    rng = np.random.default_rng(13)
    state = RobotState(robot)
    builder = RowBuilder(state, sc.task_spec())
    lim = JointTorqueLimit(robot, np.full(robot.n, 1.0))
    static = StaticTorqueLimit(lim)
    model, data, nb = robot.model, robot.model.createData(), robot.nb
    np.testing.assert_allclose(static.band_half_width_Nm(1e-3), 0.9)
    for _ in range(4):
        state.update(robot.configuration(th0 + rng.uniform(-0.3, 0.3, robot.n)))
        rows = builder.build(state, rng.normal(0.0, 0.05, 6))
        dq, F = rng.normal(0.0, 0.5, robot.n), rng.normal(0.0, 3.0, 3)
        if nb == 3:
            F[1] = 0.0
        err = []
        for dt in (1e-3, 1e-4):
            lim.set_ee_force(None)
            A, c = static.compute_qp_band(state, rows, dt)
            q1 = pin.integrate(model, state.q, full_velocity(state, rows.base_rate(dq), dq) * dt)
            g1 = pin.computeGeneralizedGravity(model, data, q1)[nb:]
            err.append(np.abs(A @ dq - c - g1).max())
            lim.set_ee_force(F)
            A_F, c_F = static.compute_qp_band(state, rows, dt)
            np.testing.assert_allclose((A_F @ dq - c_F) - (A @ dq - c),
                                       -state.J_em[:3].T @ F, atol=1e-12)
        assert err[0] < 1e-5 and err[1] < err[0] / 50


def test_joint_torque_rows_bound_the_rnea_torque():
    """G dq <= h holds exactly when |tau_j| <= effort_j (two rows per finite effort)."""
    sc, robot, th0, _, _ = _scenario(ARM7)
    state = RobotState(robot).update(robot.configuration(th0))
    rows = RowBuilder(state, sc.task_spec()).build(state, np.zeros(6))
    rng = np.random.default_rng(3)
    effort = np.full(robot.n, math.inf)
    effort[[1, 3]] = 2.0
    lim = JointTorqueLimit(robot, effort)
    G, h = lim.compute_qp_inequalities(state, rows, 1e-3)
    assert G.shape == (4, robot.n)
    Sd, tau0 = lim.torque_affine(state, rows, 1e-3)
    for _ in range(200):
        dq = rng.normal(0.0, 0.05, robot.n)
        tau = Sd @ dq + tau0
        inside = bool(np.all(np.abs(tau[[1, 3]]) <= 2.0))
        assert inside == bool(np.all(G @ dq <= h + 1e-12))


def test_effort_from_the_urdf_and_the_scenario_override():
    robot = load_urdf(FIXTURE, _fixture_ee())
    assert robot.effort_Nm.tolist() == [5.0, 2.0, 10.0]
    r2 = robot.with_limits({robot.arm_names[0]: {"effort_Nm": 1.5}})
    assert r2.effort_Nm.tolist() == [1.5, 2.0, 10.0]


def _fixture_ee() -> str:
    import xml.etree.ElementTree as ET

    links = [el.get("name") for el in ET.parse(FIXTURE).getroot().findall("link")]
    return links[-1]


# -- the rotors ------------------------------------------------------------------------------
M_KG, G = 1.5, 9.81


def test_torque_margin_of_a_quadrotor_in_x():
    """X quadrotor, arm l: rotors at (+-d, +-d), d = l / sqrt 2. A roll torque t needs
    T_i = T_h + sgn(y_i) t / (4 d) (unique: A is square), so t_max = 4 d min(T_max - T_h,
    T_h); yaw: T_i = T_h - s_i t / (4 c), t_max = 4 c min(T_max - T_h, T_h)."""
    l, tmax, c = 0.2, 6.0, 0.016
    rs = RotorSet.star(4, l, tmax, c, first_angle_rad=math.pi / 4)
    th = M_KG * G / 4
    d = l / math.sqrt(2)
    m = reaction_torque_bound(rs, M_KG, G)
    assert m["roll"] == pytest.approx(4 * d * min(tmax - th, th), rel=1e-9)
    assert m["pitch"] == pytest.approx(4 * d * min(tmax - th, th), rel=1e-9)
    assert m["yaw"] == pytest.approx(4 * c * min(tmax - th, th), rel=1e-9)
    # near hover-limited T_max: the upper bound binds instead
    rs2 = RotorSet.star(4, l, 1.2 * th, c, first_angle_rad=math.pi / 4)
    assert rs2.torque_margin(4 * th)["roll"] == pytest.approx(4 * d * 0.2 * th, rel=1e-9)


def test_torque_margin_of_a_hexarotor():
    """Hexarotor, rotors at 60 i deg, radius l, spins alternating, T_max = 0.4 m g. Roll:
    greedy on y_i (a fractional knapsack that the other rows allow): T_1 = T_2 = T_max, the
    y = 0 rotors share the rest, t = sqrt(3) l T_max. Yaw: the three rotors of one spin carry
    m g / 3 each (<= T_max), t = c m g (the bound c sum T)."""
    l, c = 0.25, 0.02
    W = M_KG * G
    rs = RotorSet.star(6, l, 0.4 * W, c)
    m = rs.torque_margin(W)
    assert m["roll"] == pytest.approx(math.sqrt(3) * l * 0.4 * W, rel=1e-9)
    assert m["yaw"] == pytest.approx(c * W, rel=1e-9)
    assert 0 < m["pitch"] < l * 0.4 * W * 2  # no closed form here; bounded by l sum |dT|


def test_allocation_exact_inside_and_saturated_outside():
    rs = RotorSet.star(6, 0.25, 6.0, 0.02)
    W = M_KG * G
    T, sat = rs.allocate(W, [0.2, -0.1, 0.02])
    assert not sat
    F, tau = rs.wrench(T)
    np.testing.assert_allclose([F[2], *tau], [W, 0.2, -0.1, 0.02], atol=1e-12)
    T, sat = rs.allocate(W, [50.0, 0.0, 0.0])
    assert sat and T.min() >= 0.0 and T.max() <= 6.0


def test_tau_max_auto_is_resolved_from_the_rotors():
    rs = RotorSet.star(4, 0.2, 6.0, 0.016, first_angle_rad=math.pi / 4)
    opts = QpOptions.from_mapping({"torque_mode": "bounded", "tau_max_Nm": "auto"}, 3)
    with pytest.raises(ParameterError, match="tau_max_Nm.roll"):
        opts.axis("tau_max_Nm", "roll")
    m = reaction_torque_bound(rs, M_KG, G)
    out = resolve_tau_max(opts, m)
    assert [out.axis("tau_max_Nm", a) for a in ("roll", "pitch", "yaw")] == [
        m["roll"], m["pitch"], m["yaw"]]
    plain = QpOptions.from_mapping({"tau_max_Nm": 0.02}, 3)
    assert resolve_tau_max(plain, m) is plain


# -- the harness: the step QP with extra rows --------------------------------------------------
class _HarnessQp:
    """StepQp's ``solve`` signature, answered by quadprog on min 1/2 dq^T W dq + c^T dq +
    1/2 sum_i w_i (a_i dq - r_i)^2 (tracking 1e8, hard torque rows 1e6, soft ones their
    weight) s.t. the viable box and the limits' G dq <= h."""

    backends = [DaqpBackend]  # only its name is read (qp_fallback info)

    def __init__(self, method: HarnessMethod) -> None:
        self.m = method
        w = [1e8] * method.task.n_ee
        for a in method.axes:
            mode = method.options.axis("torque_mode", a)
            w.append(1e6 if mode != "soft" else 2 * method.options.axis("torque_weight", a))
        self.row_w = np.array(w)

    def reset(self) -> None:
        pass

    def commit(self) -> None:  # no warm set
        pass

    def solve(self, A, r, lower, upper, c=None, G=None, h=None, g_keys=None):  # none passed
        import quadprog

        m, n = self.m, A.shape[1]
        P = np.diag(m.w) + (A.T * self.row_w) @ A
        q = -(A.T * self.row_w) @ r + (0.0 if c is None else c)
        Cs, bs = [np.eye(n), -np.eye(n)], [lower, -upper]
        rhs = m.rows_rhs
        for lim in m.actuator_limits:
            out = lim.compute_qp_inequalities(m.state, m.rows, m.dt_s, torque_rhs=rhs)
            if out is not None:
                Cs.append(-out[0])
                bs.append(-out[1])
        C, b = np.vstack(Cs), np.concatenate(bs)
        keep = np.isfinite(b)
        try:
            dq = quadprog.solve_qp(P, -q, C[keep].T, b[keep], 0)[0]
        except ValueError as e:
            return QpAnswer(None, np.full(len(r), np.nan), StepStatus.FAILED,
                            f"harness: {e}", "", 0.0)
        return QpAnswer(dq, A @ dq - r, StepStatus.OPTIMAL, "", "quadprog", 0.0)


class HarnessMethod(QpMethod):
    """QpMethod whose step QP is :class:`_HarnessQp` with ``limits`` added."""

    def __init__(self, robot, task, dt_s, options, limits):
        super().__init__(robot, task, dt_s, QpOptions.from_mapping(options, robot.n),
                         DaqpBackend, "qp-harness", fallback=False)
        from uamqp.qp.formulation import torque_axes_on

        self.axes = torque_axes_on(self.options, task.zero_torque_axes)
        self.actuator_limits = limits
        self.qp = _HarnessQp(self)
        self.taus: list[np.ndarray] = []
        self.joint_tau: list[np.ndarray] = []

    def reset(self):
        super().reset()
        for lim in self.actuator_limits:
            lim.reset()
        self.taus.clear()
        self.joint_tau.clear()

    def solve(self, state, h, v_task, k_arm_target):
        self.state = state
        rows = self._rows(state, np.asarray(h, dtype=float))
        self.rows_rhs = rows.torque_rhs(np.asarray(k_arm_target, dtype=float))
        return super().solve(state, h, v_task, k_arm_target)

    def commit(self, dq):
        rows = self.rows
        self.taus.append((rows.F @ dq - self.rows_rhs) / self.dt_s)  # Eq. 34, N m
        for lim in self.actuator_limits:
            if isinstance(lim, JointTorqueLimit):
                Sd, tau0 = lim.torque_affine(self.state, rows, self.dt_s)
                self.joint_tau.append(Sd @ dq + tau0)
        super().commit(dq)
        for lim in self.actuator_limits:
            lim.commit(dq)


def _harness_run(limits, path=LIMITS3, options=None, **traj):
    sc, robot, th0, trajectory, payload = _scenario(path, **traj)
    opts = dict(sc.method.options) if options is None else options
    m = HarnessMethod(robot, sc.task_spec(), sc.ik.dt_s, opts, limits)
    plan = plan_open_loop(m, robot, trajectory, th0, options=sc.plan_options(),
                          hover=hover_for(sc, robot, th0), payload=payload)
    return plan, m, robot


@cache
def _limits3_free():
    return _harness_run([])


def test_torque_rate_rows_ramp_the_limit_activation():
    """On qp_egj_limits_3dof (joint 3 brakes at ddq_max, 20 rad/s^2) the harness without the
    rate rows steps the IK's reaction torque by > 0.1 N m in one 1 ms step; with
    |tau(k) - tau(k-1)| <= 20 N m/s dt every step keeps it (to 1e-9 N m), and the run
    completes with every joint limit kept."""
    plan0, m0, _ = _limits3_free()
    assert plan0.final_status == "completed"
    d0 = np.abs(np.diff(np.array(m0.taus), axis=0)).max()
    assert d0 > 0.1
    rate = 20.0
    plan, m, _ = _harness_run([TorqueRateLimit(rate)])
    assert plan.final_status == "completed", plan.reason
    taus = np.array(m.taus)
    steps = np.abs(np.diff(np.vstack((np.zeros((1, taus.shape[1])), taus)), axis=0))
    assert steps.max() <= rate * 1e-3 + 1e-9
    assert np.nanmax(plan.status == "failed") == 0


def test_joint_torque_rows_keep_the_effort_on_a_run():
    """Joint 1 (the shoulder, whose torque is dynamic: ~0 at rest, 0.57 N m at the braking
    transient in the free run) limited to 60% of its free-run peak: with the rows every
    committed step keeps |tau_1| <= effort (to 1e-9 N m) and the run completes."""
    plan0, m0, robot = _harness_run([JointTorqueLimit(_robot3())])
    peak = np.abs(np.array(m0.joint_tau)).max(axis=0)
    effort = np.array([0.6 * peak[0], math.inf, math.inf])
    plan, m, _ = _harness_run([JointTorqueLimit(robot, effort)])
    assert plan.final_status == "completed", plan.reason
    tau = np.abs(np.array(m.joint_tau))
    assert tau[:, 0].max() <= effort[0] + 1e-9
    assert np.isclose(tau[:, 0].max(), effort[0], atol=1e-6)  # the row was active


def _robot3():
    return _scenario(LIMITS3)[1]


# -- bad input ---------------------------------------------------------------------------------
def test_bad_actuator_input_is_named():
    robot = _robot3()
    with pytest.raises(ParameterError, match="effort_Nm"):
        JointTorqueLimit(robot, [1.0, -2.0, 1.0])
    with pytest.raises(ParameterError, match="one effort per arm joint"):
        JointTorqueLimit(robot, [1.0, 2.0])
    with pytest.raises(ParameterError, match="joint_limits.nope"):
        robot.with_limits({"nope": {"effort_Nm": 1.0}})
    with pytest.raises(ParameterError, match="effort_Nm"):
        robot.with_limits({robot.arm_names[0]: {"effort_Nm": -1.0}})
    with pytest.raises(ParameterError, match="tau_rate_max_Nm_s"):
        TorqueRateLimit(-1.0)
    with pytest.raises(ParameterError, match="bandwidth_hz"):
        ServoSettings(bandwidth_hz=-5.0)
    with pytest.raises(ParameterError, match="rotors"):
        RotorSet([Rotor((0.1, 0.0, 0.0))] * 3, 5.0, 0.01)
    with pytest.raises(ParameterError, match="rank 4"):  # all on one line: no pitch torque
        RotorSet([Rotor((x, 0.0, 0.0), spin=s) for x, s in
                  ((0.1, 1), (-0.1, -1), (0.2, 1), (-0.2, -1))], 5.0, 0.01)
    with pytest.raises(ParameterError, match="thrust_max_N"):  # cannot hover
        RotorSet.star(4, 0.2, 1.0, 0.01).torque_margin(M_KG * G)


def test_negative_urdf_effort_is_a_model_error(tmp_path):
    text = FIXTURE.read_text().replace('effort="5"', 'effort="-5"')
    p = tmp_path / "bad.urdf"
    p.write_text(text)
    with pytest.raises(ModelError, match="effort"):
        load_urdf(p, _fixture_ee())


# -- actuators in the validation simulator ---------------------------------------------------
S6 = ROOT / "scenarios" / "paper" / "s6_egj_line.yaml"


@cache
def _s6_plan():
    """The Sec. 6 EGJ line, shortened to 1 s (0.5 s each way), planned once."""
    from uamqp.methods import make_method

    sc, robot, th0, trajectory, payload = _scenario(S6, half_duration_s=0.5, accel_time_s=0.2)
    m = make_method(sc.method.name, robot, sc.task_spec(), sc.ik.dt_s,
                    dict(sc.method.options))
    hover = hover_for(sc, robot, th0)
    plan = plan_open_loop(m, robot, trajectory, th0, options=sc.plan_options(), hover=hover,
                          payload=payload)
    assert plan.final_status == "completed"
    return sc, robot, trajectory, hover, plan


def _simulate(actuators, robot=None):
    from uamqp.simulation import SimulationSettings, ValidationSimulator

    sc, robot0, trajectory, hover, plan = _s6_plan()
    robot = robot or robot0
    sim = ValidationSimulator(robot, SimulationSettings(mode="pid", dt_s=1e-3,
                                                        actuators=actuators),
                              hover=hover, controller_mass_kg=robot0.total_mass_kg)
    return sim.run(plan.t, plan.theta, desired=lambda ts: trajectory.sample_many(ts)[0])


@cache
def _ideal():
    return _simulate(None)


def _quad_x(thrust_max_N: float) -> RotorSet:
    return RotorSet.star(4, 0.25, thrust_max_N, 0.016, first_angle_rad=math.pi / 4)


def test_ideal_actuators_are_todays_simulator():
    """No actuator section, an empty one, and rotors that never saturate give the same run:
    the first two bit for bit, the rotors (A^+ w, then the wrench of those thrusts) to
    1e-12; the joint torques recorded are RNEA's arm rows, the saturation time 0."""
    from uamqp.simulation.actuators import ActuatorSettings

    ref = _ideal()
    same = _simulate(ActuatorSettings())
    for f in ("r_B", "quat", "tau", "ee", "U", "joint_torque"):
        np.testing.assert_array_equal(getattr(same, f), getattr(ref, f))
    _, robot, *_ = _s6_plan()
    big = _simulate(ActuatorSettings(rotors=_quad_x(100 * robot.total_mass_kg * G)))
    for f in ("r_B", "quat", "tau", "ee", "U"):
        np.testing.assert_allclose(getattr(big, f), getattr(ref, f), rtol=0, atol=1e-12)
    m = ref.metrics()
    assert m["actuator_saturation_s"] == 0.0 and big.metrics()["actuator_saturation_s"] == 0.0
    assert m["max_joint_torque_ratio"] == 0.0  # Table 1 joints have no effort limit
    assert m["max_reaction_torque_rate_Nm_s"] == pytest.approx(
        np.abs(np.diff(ref.tau, axis=0)).max() / 1e-3)


def test_rotors_saturate_and_the_thrusts_stay_in_bounds():
    """T_max just above the hover share (m g / 4 per rotor): the hover PID's torques (and the
    thrust it asks while the arm moves) cannot all be met, the saturated instants are
    recorded and the produced thrust stays within 4 T_max."""
    from uamqp.simulation.actuators import ActuatorSettings

    _, robot, *_ = _s6_plan()
    tight = _quad_x(0.25 * robot.total_mass_kg * G * 1.0005)
    res = _simulate(ActuatorSettings(rotors=tight))
    sat = res.metrics()["actuator_saturation_s"]
    assert sat > 0.0
    assert np.all(res.U[:, 0] <= 4 * tight.thrust_max_N + 1e-9)


def test_a_fast_servo_approaches_the_imposed_joints():
    """PD + gravity compensation servos: the joint error falls ~ 1 / bandwidth^2 (5 -> 20 Hz:
    by > 8x) and at 20 Hz stays below 3e-3 rad on this 1 s line; the recorded joint
    torques (RNEA's arm rows at the ABA accelerations: the servo torques) stay near the
    imposed run's."""
    from uamqp.simulation.actuators import ActuatorSettings

    ref = _ideal()
    err = {}
    for bw in (5.0, 20.0):
        res = _simulate(ActuatorSettings(servo=ServoSettings(bandwidth_hz=bw)))
        err[bw] = np.abs(res.theta - ref.theta).max()
    assert err[20.0] < err[5.0] / 8
    assert err[20.0] < 3e-3
    # the servo torques are the imposed run's to 1.5% of the largest (the gravity load,
    # 1.8 N m): the servo's lag shifts the dynamic part only
    scale = np.abs(ref.joint_torque).max()
    np.testing.assert_allclose(res.joint_torque, ref.joint_torque, rtol=0, atol=0.015 * scale)


def test_servo_effort_saturates_and_is_kept():
    """Efforts below the ideal run's peak joint torque: the servos saturate (time recorded),
    the recorded torques never exceed the efforts, the torque ratio is 1."""
    from uamqp.simulation.actuators import ActuatorSettings

    ref = _ideal()
    peak = np.abs(ref.joint_torque).max(axis=0)
    effort = tuple(float(x) for x in np.maximum(0.9 * peak, 1e-3))
    res = _simulate(ActuatorSettings(servo=ServoSettings(bandwidth_hz=20.0,
                                                         effort_Nm=effort)))
    m = res.metrics()
    assert m["actuator_saturation_s"] > 0.0
    assert np.all(np.abs(res.joint_torque) <= np.array(effort) + 1e-9)
    assert m["max_joint_torque_ratio"] == pytest.approx(1.0, abs=1e-9)


def test_bad_simulator_actuators_are_named():
    from uamqp.simulation import SimulationSettings
    from uamqp.simulation.actuators import ActuatorSettings

    with pytest.raises(ParameterError, match="bandwidth_hz"):
        SimulationSettings(actuators=ActuatorSettings(servo=ServoSettings(bandwidth_hz=900.0)))
    with pytest.raises(ParameterError, match="validation.actuators.rotors"):
        SimulationSettings(mode="free", actuators=ActuatorSettings(rotors=_quad_x(10.0)))
    with pytest.raises(ParameterError, match="validation.actuators.servo"):
        SimulationSettings(mode="ideal", actuators=ActuatorSettings(
            servo=ServoSettings(bandwidth_hz=5.0)))
    with pytest.raises(ParameterError, match="effort_Nm"):
        _simulate(ActuatorSettings(servo=ServoSettings(bandwidth_hz=5.0, effort_Nm=(1.0,))))
    with pytest.raises(ParameterError, match="bandwidth_hz"):  # the coupled poles: <= 30 Hz here
        _simulate(ActuatorSettings(servo=ServoSettings(bandwidth_hz=60.0)))


def test_torque_rate_rows_are_the_rate_bound():
    """G dq <= h exactly when |tau_R(dq) - tau_R,prev| <= r dt per axis, tau_R = (F dq - b)
    / dt of the step's rows, tau_R,prev that of the committed previous step."""
    sc, robot, th0, _, _ = _scenario(ARM7)
    state = RobotState(robot).update(robot.configuration(th0))
    builder = RowBuilder(state, sc.task_spec())
    rng = np.random.default_rng(5)
    lim, dt, r = TorqueRateLimit([5.0, 10.0, 20.0]), 1e-3, np.array([5.0, 10.0, 20.0])
    rows = builder.build(state, rng.normal(0.0, 0.01, 6))
    b0 = rng.normal(0.0, 1e-4, 3)
    lim.compute_qp_inequalities(state, rows, dt, torque_rhs=b0)
    dq0 = rng.normal(0.0, 0.1, robot.n)
    lim.commit(dq0)
    prev = (rows.F @ dq0 - b0) / dt
    b1 = b0 + rng.normal(0.0, 1e-6, 3)
    G, h = lim.compute_qp_inequalities(state, rows, dt, torque_rhs=b1)
    hits = 0
    for _ in range(300):
        dq = dq0 + rng.normal(0.0, 2e-3, robot.n)
        ok = bool(np.all(np.abs((rows.F @ dq - b1) / dt - prev) <= r * dt))
        hits += ok
        assert ok == bool(np.all(G @ dq <= h + 1e-15))
    assert 0 < hits < 300  # both sides of the bound were sampled
    with pytest.raises(ParameterError, match="torque_rhs"):
        lim.compute_qp_inequalities(state, rows, dt)


def test_a_scenario_with_actuators_runs_and_reports():
    """``validation.actuators`` (servo + rotor layout) parsed strictly, run end to end; the
    summary carries the actuator figures, and an unknown key is named with its path."""
    from uamqp.errors import ScenarioError
    from uamqp.runner import run_scenario

    data = yaml.safe_load(S6.read_text())
    # 10x faster on a 10x shorter path: the shipped case's joint rates (within the limits)
    data["trajectory"].update(half_duration_s=0.25, accel_time_s=0.1,
                              displacement_m=[0.01, 0.006])
    data["validation"]["actuators"] = {
        "servo": {"bandwidth_hz": 20.0, "effort_Nm": [5.0, 5.0, 5.0]},
        "rotors": {"thrust_max_N": 30.0, "drag_coefficient_m": 0.016,
                   "layout": {"count": 4, "arm_length_m": 0.25,
                              "first_angle_rad": math.pi / 4}}}
    sc = load_scenario(yaml.safe_dump(data), methods=known_method_names())
    m = run_scenario(sc).metrics()
    assert m["status"] == "completed"
    assert 0.0 < m["max_joint_torque_ratio"] < 1.0
    assert m["actuator_saturation_s"] == 0.0
    assert math.isfinite(m["max_reaction_torque_rate_Nm_s"])
    data["validation"]["actuators"]["rotors"]["spin"] = 1
    with pytest.raises(ScenarioError, match="validation.actuators.rotors.spin"):
        load_scenario(yaml.safe_dump(data), methods=known_method_names())


def test_servos_in_the_closed_loop():
    """ik.loop closed with 20 Hz servos: no impulse, the controller reads the simulated
    joints, which follow the integrated commands within 1e-2 rad of the ideal-servo run."""
    from uamqp.runner import run_scenario

    data = yaml.safe_load(S6.read_text())
    data["trajectory"].update(half_duration_s=0.25, accel_time_s=0.1,
                              displacement_m=[0.01, 0.006])  # the shipped case's rates
    data["ik"]["loop"] = "closed"
    runs = []
    for act in (None, {"servo": {"bandwidth_hz": 20.0}}):
        if act is not None:
            data["validation"]["actuators"] = act
        runs.append(run_scenario(load_scenario(yaml.safe_dump(data),
                                               methods=known_method_names())))
    assert [r.status for r in runs] == ["completed", "completed"]
    d = np.abs(runs[0].sim.theta - runs[1].sim.theta).max()
    assert 1e-5 < d < 1e-2
