"""The core QP (uamqp.core.qp): hard mode is the exact 3-D EGJ where no inequality is active,
the planar QP on the paper robot, limits (position, velocity, acceleration) hold after every
step with tightened limits, bounded torque holds per axis, options are named."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from uamqp.core.planner import plan_open_loop
from uamqp.core.qp import QpMethod
from uamqp.errors import ParameterError
from uamqp.methods import METHODS, known_method_names, make_method
from uamqp.runner import hover_for, prepare
from uamqp.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]
ARM7 = ROOT / "scenarios" / "spatial" / "arm7_egj_line.yaml"
S6 = ROOT / "scenarios" / "paper" / "s6_egj_line.yaml"
NATIVE = ["qp-daqp", "qp-quadprog", "qp-proxqp", "qp-osqp"]


def _backend(name: str) -> str:
    if not METHODS[name].installed:
        pytest.skip(f"{name} not installed")
    return name


@cache
def _arm7(half_duration_s: float = 1.0, limits: tuple = ()):
    data = yaml.safe_load(ARM7.read_text())
    data["trajectory"]["half_duration_s"] = half_duration_s
    sc = load_scenario(yaml.safe_dump(data), methods=known_method_names())
    robot, th0, traj, payload = prepare(sc)
    if limits:
        robot = robot.with_limits({k: dict(v) for k, v in limits})
    return sc, robot, th0, traj, payload


def _run7(name: str, options: dict | None = None, limits: tuple = (), half: float = 1.0):
    sc, robot, th0, traj, payload = _arm7(half, limits)
    m = make_method(name, robot, sc.task_spec(), sc.ik.dt_s, options or {})
    plan = plan_open_loop(m, robot, traj, th0, options=sc.plan_options(),
                               hover=hover_for(sc, robot, th0), payload=payload)
    return plan, m, robot, sc


@cache
def _egj7():
    return _run7("egj")[0]


@pytest.mark.parametrize("name", NATIVE)
def test_hard_mode_equals_the_exact_egj_on_the_7dof_line(name):
    """6 rows (EE position + 3 torque axes), 7 DOF, no limit active: the exact-penalty QP's
    slacks are zero and its minimiser is the min-norm EGJ step, at every step, to 1e-8 rad/s,
    both from the backend itself (``kkt_shortcut: false``) and from the KKT shortcut.
    (qp-osqp does not converge on this QP within its cap; its steps come from the checked
    DAQP fallback, recorded as such, so they must match too.)"""
    _backend(name)
    ref = _egj7()
    for fast in (False, True):
        plan, m, _, _ = _run7(name, {"torque_mode": "hard", "kkt_shortcut": fast})
        assert plan.final_status == ref.final_status == "completed"
        assert set(plan.status[:plan.steps_completed]) == {"optimal"}
        assert np.abs(plan.dtheta - ref.dtheta).max() < 1e-8
        assert np.nanmax(plan.torque_residual) < 1e-9


def _tight_limits(robot):
    """Joint 4 (the elbow) limited to [-1.45, -0.9] rad and 0.6 rad/s (frozen for caching)."""
    return _freeze(((robot.arm_names[3], {"q_min": -1.45, "q_max": -0.9, "dq_max": 0.6}),))


def _commanded_excess(plan, robot, dt, ddq):
    K = plan.steps_completed
    th, dq = plan.theta[:K], plan.dtheta[:K - 1]
    pos = max(0.0, float(np.max(th - robot.q_max)), float(np.max(robot.q_min - th)))
    vel = max(0.0, float(np.max(np.abs(dq) - robot.dq_max)))
    acc = np.abs(np.diff(np.vstack([np.zeros(robot.n), dq]), axis=0)) / dt
    return pos, vel, max(0.0, float(np.max(acc)) - ddq)


@pytest.mark.parametrize("mode", ["hard", "bounded"])
def test_limits_hold_after_every_step_on_the_7dof_arm(mode):
    """Joint 4 limited to [-1.45, -0.9] rad and 0.6 rad/s, ddq_max 5 rad/s^2: the exact EGJ
    leaves the range; the QP keeps position, rate and rate change of every commanded step
    (forward convention), and in bounded mode every torque axis stays within tau_max dt in
    the IK's rows on every step the QP calls optimal."""
    sc, robot0, *_ = _arm7(1.0)
    limits = _tight_limits(robot0)
    plan_e, _, robot, _ = _run7("egj", {}, limits=limits)
    pos_e = _commanded_excess(plan_e, robot, sc.ik.dt_s, np.inf)[0]
    assert pos_e > 1e-3 or plan_e.final_status != "completed"
    opts = {"torque_mode": mode, "ddq_max_rad_s2": 5.0, "tau_max_Nm": 0.05}
    _, robot, th0, traj, payload = _arm7(1.0, limits)
    m = make_method(_backend("qp-daqp"), robot, sc.task_spec(), sc.ik.dt_s, opts)
    per_axis: list[tuple[str, list[float]]] = []
    solve = m.solve

    def record(*args):
        res = solve(*args)
        per_axis.append((res.status.value, [res.info[f"torque_{a}"]
                                            for a in ("roll", "pitch", "yaw")]))
        return res

    m.solve = record
    plan = plan_open_loop(m, robot, traj, th0, options=sc.plan_options(),
                               hover=hover_for(sc, robot, th0), payload=payload)
    assert plan.final_status == "completed"
    pos, vel, acc = _commanded_excess(plan, robot, sc.ik.dt_s, 5.0)
    assert pos <= 1e-9 and vel <= 1e-9 and acc <= 1e-9
    statuses = {s for s, _ in per_axis}
    assert statuses <= {"optimal", "torque_relaxed"}  # tracking always kept
    if mode == "bounded":
        bound = 0.05 * sc.ik.dt_s  # kg m^2/s per step
        worst = max(max(abs(t) for t in tau) for s, tau in per_axis if s == "optimal")
        assert worst <= bound + 1e-9


def _freeze(limits):
    return tuple((k, tuple(sorted(v.items()))) for k, v in limits)


def test_per_axis_options_and_named_errors():
    sc, robot, *_ = _arm7(1.0)
    task = sc.task_spec()
    m = make_method(_backend("qp-daqp"), robot, task, sc.ik.dt_s,
                         {"torque_mode": {"roll": "bounded", "pitch": "soft", "yaw": "off"},
                          "tau_max_Nm": {"roll": 0.2}, "torque_weight": {"pitch": 10.0}})
    assert isinstance(m, QpMethod)
    assert [r.mode for r in m.qp.rows] == ["hard"] * 3 + ["bounded", "soft"]
    assert m.qp.rows[3].beta == pytest.approx(0.2 * sc.ik.dt_s)
    assert m.qp.rows[4].quad == 10.0
    for opts, field in (({"tracking_weight": 1.0}, "method.options.tracking_weight"),
                        ({"torque_mode": {"twist": "hard"}}, "method.options.torque_mode.twist"),
                        ({"tau_max_Nm": {"roll": -1.0}}, "method.options.tau_max_Nm.roll"),
                        ({"torque_mode": "medium"}, "method.options.torque_mode")):
        with pytest.raises(ParameterError) as e:
            make_method("qp-daqp", robot, task, sc.ik.dt_s, opts)
        assert e.value.field == field


def test_a_start_outside_the_limits_is_a_named_failure():
    sc, robot0, *_ = _arm7(1.0)
    name = robot0.arm_names[0]
    plan, _, _, _ = _run7(_backend("qp-daqp"), {},
                          limits=_freeze(((name, {"q_min": 0.5, "q_max": 1.0}),)))
    assert plan.final_status == "failed"
    assert "limits not viable" in plan.reason and name in plan.reason


def test_hextilt_three_torque_rows_where_the_exact_egj_has_no_answer():
    """hextilt_flying_arm_5 (URDF, 5 DOF), EE position + all three torque rows = 6 rows: the
    exact EGJ stops with insufficient_dof; the QP (torque bounded at 5 mN m, 3 rad/s,
    50 rad/s^2) completes the line with every commanded limit kept."""
    from uamqp.robot.library import INSTALL_HINT, robots_available

    if not robots_available():
        pytest.skip(f"example-robot-data not installed: {INSTALL_HINT}")
    data = yaml.safe_load((ROOT / "scenarios/spatial/hextilt_egj_rp_line.yaml").read_text())
    data["task"]["zero_torque_axes"] = ["roll", "pitch", "yaw"]
    data["trajectory"]["half_duration_s"] = 1.0
    sc = load_scenario(yaml.safe_dump(data), methods=known_method_names())
    robot, th0, traj, payload = prepare(sc)
    task = sc.task_spec()
    plan_e = plan_open_loop(make_method("egj", robot, task, sc.ik.dt_s), robot,
                                 traj, th0, hover=hover_for(sc, robot, th0))
    assert plan_e.final_status == "insufficient_dof"
    opts = {"torque_mode": "bounded", "tau_max_Nm": 0.005, "ddq_max_rad_s2": 50.0}
    m = make_method(_backend("qp-daqp"), robot, task, sc.ik.dt_s, opts)
    plan = plan_open_loop(m, robot, traj, th0, options=sc.plan_options(),
                               hover=hover_for(sc, robot, th0))
    assert plan.final_status == "completed"
    pos, vel, acc = _commanded_excess(plan, robot, sc.ik.dt_s, 50.0)
    assert pos <= 1e-9 and vel <= 1e-9 and acc <= 1e-9
    K = plan.steps_completed
    ok = plan.status[:K] == "optimal"
    assert np.all(plan.torque_residual[:K][ok] <= np.sqrt(3) * 0.005 * sc.ik.dt_s + 1e-9)
