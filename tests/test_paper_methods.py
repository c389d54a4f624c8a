"""The paper's three IK methods (trolley, gj, egj) on the one core, end to end in the
validation simulator (Secs. 4-7), on the paper's planar robot.

Bounds are the ones we can honestly meet with our own start poses (docs/reproduction.md
explains every difference); the paper's figure is quoted beside each.
"""


import numpy as np
import pytest

from uamqp.core.planner import PlanOptions, plan_open_loop
from uamqp.core.result import StepStatus
from uamqp.core.rows import RowBuilder
from uamqp.core.tasks import PLANAR_TASK
from uamqp.errors import ScenarioError, SolverNotFoundError
from uamqp.hover_pid import HoverPidParams, PidGains
from uamqp.methods import known_method_names, make_method
from uamqp.robot import RobotState, paper_robot
from uamqp.robot.table1 import UamParams
from uamqp.runner import hover_for, prepare, run_scenario
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir
from uamqp.simulation import SimulationSettings, ValidationSimulator
from uamqp.trajectories.line import LineTrajectory
from uamqp.trajectories.spatial import SpatialTrajectory

PAPER = shipped_dir() / "paper"
_cache: dict[str, dict] = {}


def metrics(name: str) -> dict:
    if name not in _cache:
        sc = load_scenario(PAPER / f"{name}.yaml", methods=known_method_names())
        run = run_scenario(sc)
        assert run.status == "completed", (run.status, run.reason)
        assert run.robot.base == "planar"
        m = run.metrics()
        # a planar run stays in its plane: no y motion, no roll/yaw torque
        assert m["max_base_dy_m"] < 1e-12
        assert m["max_reaction_torque_x_Nm"] < 1e-9 and m["max_reaction_torque_z_Nm"] < 1e-9
        _cache[name] = m
    return _cache[name]


@pytest.mark.slow
def test_trolley_ideal_tracks():
    m = metrics("s4_trolley_ideal")
    assert m["max_ee_error_m"] < 8e-5  # paper: < 8e-5 m
    assert 0.01 < m["max_base_dx_m"] < 0.06  # paper: ~3 cm
    assert 0.5 < m["max_reaction_torque_Nm"] < 3.0  # paper: up to ~2 N m
    assert m["max_base_phi_rad"] == 0.0 and m["max_base_dz_m"] == 0.0  # ideal control


@pytest.mark.slow
def test_trolley_with_pid_fails_to_track():
    m = metrics("s4_trolley_pid")
    assert m["max_ee_error_m"] > 0.1  # paper: 1.3 m, tracking fails
    assert m["max_base_dx_m"] > 0.1


@pytest.mark.slow
def test_gj_line_2dof():
    m = metrics("s5_gj2_line")
    assert m["max_ee_error_m"] < 1.2e-4  # paper: < 4e-5 m (Euler drift, see reproduction.md)
    assert m["max_base_dx_m"] > 0.10  # paper: > 10 cm


@pytest.mark.slow
def test_gj_line_3dof_and_circle():
    line = metrics("s5_gj3_line")
    assert line["max_ee_error_m"] < 1.5e-4  # paper: < 4e-5 m
    circ = metrics("s5_gj3_circle")
    assert circ["max_ee_error_m"] < 2e-4  # paper: < 12e-5 m
    assert 0.045 < circ["max_base_dx_m"] < 0.18  # paper: ~9 cm


@pytest.mark.slow
def test_egj_line_torque_four_orders_below_gj():
    gj, egj = metrics("s5_gj3_line"), metrics("s6_egj_line")
    assert egj["max_ee_error_m"] < 1e-4  # paper: < 8e-5 m
    assert egj["max_base_phi_rad"] < 1e-5  # paper: < 5e-6 rad
    assert egj["max_reaction_torque_Nm"] * 1000 <= gj["max_reaction_torque_Nm"]  # paper: 1e4 x


@pytest.mark.slow
def test_egj_circle_keeps_base_x_below_a_millimetre():
    m = metrics("s6_egj_circle")
    assert m["max_ee_error_m"] < 1.2e-4  # paper: < 12e-5 m
    assert m["max_base_dx_m"] < 1e-3  # paper: < 1 mm


@pytest.mark.slow
def test_load_picking_gj_and_egj():
    gj, egj = metrics("s7_gj_load"), metrics("s7_egj_load")
    assert gj["max_ee_error_m"] < 1.2e-4  # paper: < 12e-5 m
    assert 0.1 < gj["max_reaction_torque_Nm"] < 1.2  # paper: ~0.6 N m
    assert egj["max_ee_error_m"] < 6e-4  # paper: < 6e-4 m
    assert egj["max_reaction_torque_Nm"] < 1.5e-3  # paper: < 1.5e-3 N m
    assert egj["max_base_phi_rad"] < 5e-5  # paper: < 5e-5 rad
    assert gj["max_reaction_torque_Nm"] > 100 * egj["max_reaction_torque_Nm"]  # paper: 100x


@pytest.mark.slow
def test_drift_free_options_reach_ten_microns():
    sc = load_scenario(PAPER / "s6_egj_line.yaml")
    heun = sc.model_copy(update={"ik": sc.ik.model_copy(update={"integrator": "heun"})})
    m = run_scenario(heun).metrics()
    assert m["max_ee_error_m"] <= 1e-5
    closed = sc.model_copy(update={"ik": sc.ik.model_copy(
        update={"loop": "closed", "ee_feedback_gain_per_s": 20.0})})
    assert run_scenario(closed).metrics()["max_ee_error_m"] <= 1e-5


def test_egj_and_gj_agree_on_tracking_rows_and_torque_row_holds():
    """The EGJ plan holds both its row sets to round-off; through GJ's rows alone (a separate
    RowBuilder at the same states) the EGJ rates satisfy J_G dq = v - drift exactly, while
    the torque row, which GJ does not impose, is not trivial."""
    sc = load_scenario(PAPER / "s6_egj_line.yaml")
    robot, q0, traj, _ = prepare(sc)
    task = sc.task_spec()
    assert task == PLANAR_TASK
    egj = make_method("egj", robot, task, sc.ik.dt_s)
    plan = plan_open_loop(egj, robot, traj, q0, task=task, options=PlanOptions(),
                          hover=hover_for(sc, robot, q0))
    K = plan.steps_completed
    assert plan.final_status == "completed" and K == plan.t.size
    assert np.nanmax(plan.torque_residual[:K]) < 1e-12
    assert np.nanmax(plan.tracking_residual[:K]) < 1e-12
    assert set(plan.status[:K]) == {StepStatus.SOLVED.value}
    st = RobotState(robot)
    gj_rows = RowBuilder(st, task)
    for k in range(0, K - 1, 250):
        st.update(plan.q[k])
        rows = gj_rows.build(st, plan.h[k])
        v = traj.sample(plan.t[k]).v[[0, 2]]
        np.testing.assert_allclose(rows.J @ plan.dtheta[k], v - rows.drift, atol=1e-12)
        assert np.linalg.norm(rows.F) > 0


def _free_floating_gj_error(dt: float) -> float:
    """g = 0, U1 = U2 = 0: momentum is conserved, so GJ's model is exact but for Euler."""
    params = UamParams(links=UamParams.table1(3).links, gravity_mps2=0.0)
    robot = paper_robot(params, "planar")
    q0 = np.array([0.6, -1.7333, 1.0273])
    ee = RobotState(robot).update(robot.configuration(q0)).ee.copy()
    traj = SpatialTrajectory(LineTrajectory(start=ee[[0, 2]], T_half=1.0, t_a=0.3), ee)
    off = HoverPidParams(z=PidGains(0, 0, 0), phi=PidGains(0, 0, 0), gravity_feedforward=False)
    gj = make_method("gj", robot, PLANAR_TASK, dt)
    plan = plan_open_loop(gj, robot, traj, q0, options=PlanOptions(dt_s=dt), hover=off)
    assert plan.final_status == "completed"
    res = ValidationSimulator(robot, SimulationSettings(mode="free", dt_s=dt / 10)).run(
        plan.t, plan.theta, desired=lambda ts: traj.sample_many(ts)[0])
    assert res.metrics()["max_base_dx_m"] > 1e-3  # the base really moves
    return res.metrics()["max_ee_error_m"]


@pytest.mark.slow
def test_gj_error_falls_linearly_with_dt_when_momentum_is_conserved():
    e1, e2, e3 = (_free_floating_gj_error(dt) for dt in (4e-3, 2e-3, 1e-3))
    assert e1 > 1e-6  # not vacuous
    for a, b in ((e1, e2), (e2, e3)):
        assert 1.6 < a / b < 2.5  # first order: halving dt halves the error


def test_unknown_method_lists_what_is_available():
    robot = paper_robot(UamParams.table1(3), "planar")
    with pytest.raises(SolverNotFoundError) as err:
        make_method("jacobian-magic", robot)
    assert "gj" in str(err.value) and "egj" in str(err.value) and "trolley" in str(err.value)


def test_egj_on_two_joints_is_insufficient_dof():
    """Two EE rows plus the zero-torque row exceed a 2-joint arm: every step is named
    ``insufficient_dof`` (dq = 0, not usable) with the row count and a way out, and a plan
    stops at its first step."""
    robot = paper_robot(UamParams.table1(2), "planar")
    egj = make_method("egj", robot, PLANAR_TASK)
    st = RobotState(robot).update(robot.configuration(np.array([0.3, -1.3899])))
    res = egj.solve(st, np.zeros(6), np.array([0.01, 0.0]), np.zeros(3))
    assert res.status is StepStatus.INSUFFICIENT_DOF and not res.status.usable
    np.testing.assert_array_equal(res.dq, 0.0)
    assert "3 equality rows" in res.reason and "2 DOF" in res.reason and "QP" in res.reason
    ee = st.ee.copy()
    traj = SpatialTrajectory(LineTrajectory(start=ee[[0, 2]], T_half=1.0, t_a=0.3), ee)
    plan = plan_open_loop(egj, robot, traj, np.array([0.3, -1.3899]))
    assert plan.final_status == "insufficient_dof" and plan.steps_completed == 0
    assert plan.reason == res.reason


@pytest.mark.parametrize("edit, key", [
    (("method:\n  name: egj", "method:\n  name: egg"), "method.name"),
    (("dt_s: 1.0e-3", "dt_s: -1.0e-3"), "ik.dt_s"),
    (("q_rad: [0.6, -1.7333]", "q_rad: [0.6, -1.7333, 0.2, 0.1]"), "initial.q_rad"),
    (("ik:\n", "ik:\n  step: 1\n"), "ik.step"),
])
def test_bad_paper_scenario_edits_name_the_field(edit, key):
    text = (PAPER / "s6_egj_line.yaml").read_text()
    assert edit[0] in text
    with pytest.raises(ScenarioError) as err:
        load_scenario(text.replace(edit[0], edit[1]), methods=known_method_names())
    assert any(k == key for k, _ in err.value.problems), err.value.problems


@pytest.mark.slow
def test_closed_loop_egj_load_keeps_torque_small():
    """Regression: resetting the zero-torque target to the measured arm momentum let the
    hold intervals' drift through as a net torque that grew to ~27 N m by 11.8 s."""
    sc = load_scenario(PAPER / "s7_egj_load.yaml")
    closed = sc.model_copy(update={"ik": sc.ik.model_copy(
        update={"loop": "closed", "ee_feedback_gain_per_s": 50.0})})
    run = run_scenario(closed)
    m = run.metrics()
    assert run.status == "completed"
    assert m["max_ee_error_m"] <= 1e-5
    assert m["max_reaction_torque_Nm"] < 0.1  # open loop: 5e-4 N m; ZOH pulses add ~0.03
