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
