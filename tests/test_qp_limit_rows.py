"""The limit objects wired into the step QP (issue 18): the collision dampers and the actuator
rows enter ``QpMethod`` as hard rows G dq <= h; where they bind, tracking relaxes and the
status says which (``tracking_relaxed: collision link_7 / rotor_1``); ``tau_max_Nm: auto`` is
the rotors' margin; options a method does not take are errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from test_collision import HUB_R_M, ROTOR_Z_M, arm7, arm7_collision

from uamqp.core.result import StepStatus
from uamqp.core.rows import full_velocity
from uamqp.core.tasks import TaskSpec
from uamqp.errors import ParameterError
from uamqp.methods import known_method_names, make_method
from uamqp.qp.collision import CollisionLimit
from uamqp.qp.formulation import STATUS_TOL
from uamqp.robot.state import RobotState
from uamqp.runner import make_method_for, prepare, run_scenario
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

D_S = 0.01


def qp_to_rotor(method_name: str, collision: bool, steps: int = 2500, dt: float = 1e-3):
    """The step QP (exact penalty, viable box) driving the 7-DOF arm's EE to rotor 1's hub
    (tests/test_collision.py's case), with or without the dampers; per step (distance of
    the closest pair within 0.05 m after the step, status, reason)."""
    robot, q = arm7()
    cm = arm7_collision()
    limits = (CollisionLimit(cm, influence_m=0.05, safety_m=D_S, approach_speed_m_s=0.5),)
    task = TaskSpec(position_axes="xyz", zero_torque_axes=())
    method = make_method(method_name, robot, task, dt, {"torque_mode": "off"},
                         row_limits=limits if collision else ())
    method.reset()
    st = RobotState(robot).update(q)
    check = robot.model.createData()
    out = []
    import pinocchio as pin

    for _ in range(steps):
        target = st.data.oMi[robot.uav_joint].act(np.array([HUB_R_M, 0.0, ROTOR_Z_M]))
        err = target - st.ee
        v_task = 2.0 * err * min(1.0, 0.4 / max(2.0 * np.linalg.norm(err), 1e-12))
        res = method.solve(st, np.zeros(6), v_task, np.zeros(3))
        assert res.status.usable, res.reason
        method.commit(res.dq)
        q = robot.integrate(q, full_velocity(st, res.base_rate, res.dq), dt)
        st.update(q)
        pin.forwardKinematics(robot.model, check, q)
        near = min(cm.distances(check, 0.05), key=lambda pd: pd.distance_m, default=None)
        out.append((0.05 if near is None else near.distance_m, res.status, res.reason))
        if not collision and out[-1][0] < 0:
            break
    return out


def test_the_qp_with_dampers_keeps_the_margin_and_names_the_pair():
    free = qp_to_rotor("qp-daqp", collision=False)
    assert min(d for d, _, _ in free) < 0  # without the rows the arm strikes the rotor
    run = qp_to_rotor("qp-daqp", collision=True)
    assert min(d for d, _, _ in run) >= D_S - 1e-6
    relaxed = [why for _, s, why in run if s is StepStatus.TRACKING_RELAXED]
    assert relaxed and all(w.startswith("tracking_relaxed: collision ") for w in relaxed)
    assert any("rotor_1" in w for w in relaxed)


def test_exact_methods_take_no_inequality_rows():
    robot, _ = arm7()
    lim = CollisionLimit(arm7_collision(), influence_m=0.05, safety_m=D_S)
    with pytest.raises(ParameterError, match="collision"):
        make_method("egj", robot, TaskSpec(), 1e-3, row_limits=(lim,))


@pytest.mark.parametrize("key,value", [("tau_rate_max_Nm_s", 0.0), ("tau_rate_max_Nm_s", "x"),
                                       ("joint_effort_limits", 1)])
def test_bad_limit_options_are_named(key, value):
    robot, _ = arm7()
    with pytest.raises(ParameterError, match=f"method.options.{key}"):
        make_method("qp-daqp", robot, TaskSpec(), 1e-3, {key: value})


def _scenario(name: str, **method_options) -> dict:
    data = yaml.safe_load((shipped_dir() / f"{name}.yaml").read_text())
    data.setdefault("method", {}).setdefault("options", {}).update(method_options)
    return data


def test_tau_max_auto_is_the_rotor_margin_and_needs_the_rotors():
    data = _scenario("qp/qp_egj_limits_3dof", torque_mode="bounded", tau_max_Nm="auto")
    sc = load_scenario(yaml.safe_dump(data), methods=known_method_names())
    robot, _, _, _ = prepare(sc)
    with pytest.raises(ParameterError, match="validation.actuators.rotors"):
        make_method_for(sc, sc.method.name, robot, sc.task_spec())
    data["validation"]["actuators"] = {"rotors": {
        "thrust_max_N": 30.0, "drag_coefficient_m": 0.016,
        "layout": {"count": 4, "arm_length_m": 0.25, "first_angle_rad": math.pi / 4}}}
    sc = load_scenario(yaml.safe_dump(data), methods=known_method_names())
    method, _ = make_method_for(sc, sc.method.name, robot, sc.task_spec())
    from uamqp.qp.actuators import reaction_torque_bound

    margin = reaction_torque_bound(sc.validation.actuators.rotors.rotor_set(),
                                   robot.total_mass_kg, robot.gravity_mps2)
    assert method.options.axis("tau_max_Nm", "pitch") == pytest.approx(
        min(margin["pitch"], 1e3))


@pytest.mark.slow
def test_a_torque_rate_bound_ramps_the_validated_reaction_torque():
    """qp_egj_limits_3dof: where a joint limit activates the validated reaction torque
    steps by ~0.66 N m in 1 ms; with tau_rate_max_Nm_s = 20 the QP ramps it."""
    plain = run_scenario(load_scenario(yaml.safe_dump(_scenario("qp/qp_egj_limits_3dof")),
                                       methods=known_method_names())).metrics()
    ramped = run_scenario(load_scenario(
        yaml.safe_dump(_scenario("qp/qp_egj_limits_3dof", tau_rate_max_Nm_s=20.0)),
        methods=known_method_names())).metrics()
    assert ramped["status"] in ("completed", "degraded")
    assert ramped["max_reaction_torque_rate_Nm_s"] < 0.25 * plain["max_reaction_torque_rate_Nm_s"]


# -- the actuator rows: bounded rows with an exact-penalty slack (docs/actuators.md) ----------
def _act_step(backend: str, n: int = 4, beta: float | None = None, fallback: bool = True):
    from uamqp.qp.backends import NATIVE_BACKENDS
    from uamqp.qp.formulation import Row, StepQp, backend_chain

    rows = [Row("track", "hard", 1e6)] * 2 + [Row("torque", "hard", 1e4)]
    if beta is not None:
        rows.append(Row("actuator", "bounded", 1e8, beta=beta))
    return StepQp(n, rows, np.ones(n), backend_chain(NATIVE_BACKENDS[backend], fallback))


def _act_case():
    rng = np.random.default_rng(1)
    n = 4
    A, r = rng.normal(size=(3, n)), 0.1 * rng.normal(size=3)
    return n, A, r, 5.0 * rng.normal(size=(1, n)), np.full(n, -10.0), np.full(n, 10.0)


@pytest.mark.parametrize("backend", ["daqp", "quadprog", "proxqp", "osqp"])
def test_a_binding_actuator_row_is_the_hard_row_exactly(backend):
    """An actuator row |a dq| <= beta that cuts the free answer (beta = half its value) is
    held exactly (the exact penalty): the answer equals the hard G dq <= h one to 1e-9 and
    the row sits on its bound; the hard version is solved by DAQP."""
    if not _installed(backend):
        pytest.skip(f"qp-{backend} not installed")
    n, A, r, a, lo, hi = _act_case()
    free = _act_step("daqp").solve(A, r, lo, hi, None)
    beta = 0.5 * abs(float((a @ free.dq)[0]))
    hard = _act_step("daqp").solve(A, r, lo, hi, None, np.vstack((a, -a)), np.array([beta] * 2))
    ans = _act_step(backend, beta=beta).solve(np.vstack((A, a)), np.r_[r, 0.0], lo, hi, None)
    assert ans.status is StepStatus.OPTIMAL, ans.reason
    np.testing.assert_allclose(ans.dq, hard.dq, atol=1e-9)
    assert abs(float((a @ ans.dq)[0])) == pytest.approx(beta, abs=1e-9)


@pytest.mark.parametrize("backend", ["daqp", "quadprog", "proxqp", "osqp"])
def test_an_actuator_row_against_the_box_relaxes_and_is_named(backend):
    """The box forces dq_0 >= 1 and the row asks |2 dq_0| <= 1: as a hard G row the step is
    infeasible (DAQP fails); as an actuator row the step is torque_relaxed by exactly 1 N m,
    every backend gives the same answer (1e-9), never failed."""
    if not _installed(backend):
        pytest.skip(f"qp-{backend} not installed")
    n, A, r, _, lo, hi = _act_case()
    lo[0] = 1.0
    a = np.zeros((1, n))
    a[0, 0] = 2.0
    hard = _act_step("daqp", fallback=False).solve(A, r, lo, hi, None, np.vstack((a, -a)),
                                                   np.ones(2))
    assert hard.status is StepStatus.FAILED
    ref = _act_step("daqp", beta=1.0).solve(np.vstack((A, a)), np.r_[r, 0.0], lo, hi, None)
    ans = _act_step(backend, beta=1.0).solve(np.vstack((A, a)), np.r_[r, 0.0], lo, hi, None)
    assert ans.status is StepStatus.TORQUE_RELAXED
    assert "actuator rows relaxed (excess 1 N m)" in ans.reason
    assert ans.dq[0] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(ans.dq, ref.dq, atol=1e-9)
    np.testing.assert_allclose(ans.residual[:3], 0.0, atol=1e-9)  # the other rows hold


def _installed(backend: str) -> bool:
    import importlib.util

    return importlib.util.find_spec({"proxqp": "proxsuite"}.get(backend, backend)) is not None


def test_backends_agree_where_the_actuator_rows_bind():
    """qp_egj_limits_3dof_rate and paper_load_picking_heavy cut short, every installed backend
    on DAQP's steps (tests/test_qp_backends_agree.py): no step fails, same statuses, rates
    within 1e-6 rad/s, and the actuator rows really bind (the relaxed steps name them)."""
    from test_qp_backends_agree import _agreement
    from test_qp_backends_agree import _scenario as shipped

    tee = _agreement(shipped("spatial/qp_egj_limits_3dof_rate", half_duration_s=1.2))
    assert any("torque rate" in w for w in tee.reason["qp-daqp"])


@pytest.mark.slow
def test_backends_agree_where_the_effort_rows_bind():
    """paper_load_picking_heavy to 7.8 s (past the lift-off, where joint 2 holds the load at
    its static-torque row): every backend agrees with DAQP as above; the rows bind."""
    from test_qp_backends_agree import _agreement
    from test_qp_backends_agree import _scenario as shipped

    tee = _agreement(shipped("spatial/paper_load_picking_heavy", end_s=7.8))
    assert any("static joint torque joint_2" in w for w in tee.reason["qp-daqp"])


def test_an_effort_below_the_braking_torque_is_kept_and_named():
    """qp_egj_limits_3dof (joint 3 brakes at its limit; joint 1's torque peaks at 0.76 N m
    in the plain run) with joint 1's effort at 0.4 N m: every step is usable, the IK's
    joint-1 torque (RNEA on the next state, JointTorqueLimit.torque_affine) stays within
    0.4 N m + STATUS_TOL (1e-8 N m: an actuator row held, by the status's definition) and
    reaches it to 1e-9, and the relaxed steps name the joint's rows. (DAQP alone held it to
    4e-14; the warm set's certified answers, as the polish's, are KKT points to the
    certificate's tolerances: 3.2e-9 N m over on the steps after the row relaxed, 6.7e-10
    rad/s from DAQP's.)"""
    from uamqp.core.planner import plan_open_loop
    from uamqp.qp.actuators import JointTorqueLimit
    from uamqp.runner import hover_for

    data = _scenario("qp/qp_egj_limits_3dof", joint_effort_limits=True)
    data["method"]["name"] = "qp-daqp"
    data["model"]["joint_limits"] = {"joint_1": {"effort_Nm": 0.4}}
    sc = load_scenario(yaml.safe_dump(data), methods=known_method_names())
    robot, th0, traj, payload = prepare(sc)
    method, _ = make_method_for(sc, "qp-daqp", robot, sc.task_spec())
    probe = JointTorqueLimit(robot)
    tau, reasons = [], []
    solve = method.solve

    def spy(state, h, v, k):
        res = solve(state, h, v, k)
        probe.dq_prev[:] = method.dq_prev
        Sd, tau0 = probe.torque_affine(state, method.rows, method.dt_s)
        tau.append(float((Sd @ res.dq + tau0)[0]))
        reasons.append(res.reason)
        return res

    method.solve = spy
    plan = plan_open_loop(method, robot, traj, th0, options=sc.plan_options(),
                          hover=hover_for(sc, robot, th0), payload=payload)
    assert plan.final_status == "completed", plan.reason
    assert 0.4 - 1e-9 <= max(abs(t) for t in tau) <= 0.4 + STATUS_TOL
    named = [w for w in reasons if w]
    assert named and all("joint_1" in w for w in named)
