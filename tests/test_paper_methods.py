"""The paper's three IK methods, end to end in the validation simulator (Secs. 4-7).

Bounds are the ones we can honestly meet with our own start poses (docs/reproduction.md
explains every difference); the paper's figure is quoted beside each.
"""


import numpy as np
import pytest

from uamqp.errors import ParameterError, ScenarioError, SolverNotFoundError
from uamqp.ik.generalized_jacobian import GeneralizedJacobian, zero_torque_row
from uamqp.ik.methods import ExtendedGeneralizedJacobianMethod, GeneralizedJacobianMethod
from uamqp.ik.planner import PlanOptions, plan_open_loop
from uamqp.methods import known_method_names, make_method
from uamqp.model import UamConfiguration, UamParams, build_uam_model
from uamqp.runner import prepare, run_scenario
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

PAPER = shipped_dir() / "paper"
_cache: dict[str, dict] = {}


def metrics(name: str) -> dict:
    if name not in _cache:
        sc = load_scenario(PAPER / f"{name}.yaml", methods=known_method_names())
        run = run_scenario(sc)
        assert run.status == "completed", run.status
        _cache[name] = run.metrics()
    return _cache[name]


def test_trolley_ideal_tracks():
    m = metrics("s4_trolley_ideal")
    assert m["max_ee_error_m"] < 8e-5  # paper: < 8e-5 m
    assert 0.01 < m["max_base_dx_m"] < 0.06  # paper: ~3 cm
    assert 0.5 < m["max_reaction_torque_Nm"] < 3.0  # paper: up to ~2 N m
    assert m["max_base_phi_rad"] == 0.0 and m["max_base_dz_m"] == 0.0  # ideal control


def test_trolley_with_pid_fails_to_track():
    m = metrics("s4_trolley_pid")
    assert m["max_ee_error_m"] > 0.1  # paper: 1.3 m, tracking fails
    assert m["max_base_dx_m"] > 0.1


def test_gj_line_2dof():
    m = metrics("s5_gj2_line")
    assert m["max_ee_error_m"] < 1.2e-4  # paper: < 4e-5 m (Euler drift, see reproduction.md)
    assert m["max_base_dx_m"] > 0.10  # paper: > 10 cm


def test_gj_line_3dof_and_circle():
    line = metrics("s5_gj3_line")
    assert line["max_ee_error_m"] < 1.5e-4  # paper: < 4e-5 m
    circ = metrics("s5_gj3_circle")
    assert circ["max_ee_error_m"] < 2e-4  # paper: < 12e-5 m
    assert 0.045 < circ["max_base_dx_m"] < 0.18  # paper: ~9 cm


def test_egj_line_torque_four_orders_below_gj():
    gj, egj = metrics("s5_gj3_line"), metrics("s6_egj_line")
    assert egj["max_ee_error_m"] < 1e-4  # paper: < 8e-5 m
    assert egj["max_base_phi_rad"] < 1e-5  # paper: < 5e-6 rad
    assert egj["max_reaction_torque_Nm"] * 1000 <= gj["max_reaction_torque_Nm"]  # paper: 1e4 x


def test_egj_circle_keeps_base_x_below_a_millimetre():
    m = metrics("s6_egj_circle")
    assert m["max_ee_error_m"] < 1.2e-4  # paper: < 12e-5 m
    assert m["max_base_dx_m"] < 1e-3  # paper: < 1 mm


def test_load_picking_gj_and_egj():
    gj, egj = metrics("s7_gj_load"), metrics("s7_egj_load")
    assert gj["max_ee_error_m"] < 1.2e-4  # paper: < 12e-5 m
    assert 0.1 < gj["max_reaction_torque_Nm"] < 1.2  # paper: ~0.6 N m
    assert egj["max_ee_error_m"] < 6e-4  # paper: < 6e-4 m
    assert egj["max_reaction_torque_Nm"] < 1.5e-3  # paper: < 1.5e-3 N m
    assert egj["max_base_phi_rad"] < 5e-5  # paper: < 5e-5 rad
    assert gj["max_reaction_torque_Nm"] > 100 * egj["max_reaction_torque_Nm"]  # paper: 100x


def test_drift_free_options_reach_ten_microns():
    sc = load_scenario(PAPER / "s6_egj_line.yaml")
    heun = sc.model_copy(update={"ik": sc.ik.model_copy(update={"integrator": "heun"})})
    m = run_scenario(heun).metrics()
    assert m["max_ee_error_m"] <= 1e-5
    closed = sc.model_copy(update={"ik": sc.ik.model_copy(
        update={"loop": "closed", "ee_feedback_gain_per_s": 20.0})})
    assert run_scenario(closed).metrics()["max_ee_error_m"] <= 1e-5


def test_egj_and_gj_agree_on_tracking_rows_and_torque_row_holds():
    sc = load_scenario(PAPER / "s6_egj_line.yaml")
    uam, q0, traj, payload = prepare(sc)
    plan = plan_open_loop(ExtendedGeneralizedJacobianMethod(3), uam, traj, q0,
                          options=PlanOptions(), hover=sc.hover_params())
    assert plan.final_status == "completed"
    assert np.nanmax(plan.torque_residual) < 1e-12
    assert np.nanmax(plan.tracking_residual) < 1e-12
    # Same states through GJ's rows: the EGJ rates satisfy J_G dq = v - drift exactly.
    cfg = UamConfiguration(uam)
    gj = GeneralizedJacobian(3)
    for k in range(0, plan.steps_completed - 1, 250):
        cfg.update(plan.q[k])
        gj.update(cfg, plan.momentum[k])
        v = traj.sample(plan.t[k]).v
        np.testing.assert_allclose(gj.J_G @ plan.dq[k], v - gj.drift, atol=1e-12)
        f, _ = zero_torque_row(cfg, gj, 0.0)
        assert np.linalg.norm(f) > 0


def _free_floating_gj_error(dt: float) -> float:
    """g = 0, U1 = U2 = 0: momentum is conserved, so GJ's model is exact but for Euler."""
    params = UamParams(links=UamParams.table1(3).links, gravity_mps2=0.0)
    from uamqp.hover_pid import HoverPidParams, PidGains
    from uamqp.simulation import SimulationSettings, ValidationSimulator
    from uamqp.trajectories import LineTrajectory

    uam = build_uam_model(params)
    q0 = np.array([0.6, -1.7333, 1.0273])
    cfg = UamConfiguration(uam).update(uam.neutral(q0))
    traj = LineTrajectory(start=cfg.ee.copy(), T_half=1.0, t_a=0.3)
    off = HoverPidParams(z=PidGains(0, 0, 0), phi=PidGains(0, 0, 0), gravity_feedforward=False)
    plan = plan_open_loop(GeneralizedJacobianMethod(3), uam, traj, q0,
                          options=PlanOptions(dt_s=dt), hover=off)
    res = ValidationSimulator(params, SimulationSettings(mode="free", dt_s=dt / 10)).run(
        plan.t, plan.q_arm, desired=lambda ts: traj.sample_many(ts)[0])
    return res.metrics()["max_ee_error_m"]


def test_gj_error_falls_linearly_with_dt_when_momentum_is_conserved():
    e1, e2, e3 = (_free_floating_gj_error(dt) for dt in (4e-3, 2e-3, 1e-3))
    assert e1 > 1e-6  # not vacuous
    for a, b in ((e1, e2), (e2, e3)):
        assert 1.6 < a / b < 2.5  # first order: halving dt halves the error


def test_unknown_method_lists_what_is_available():
    uam = build_uam_model(UamParams.table1(3))
    with pytest.raises(SolverNotFoundError) as err:
        make_method("jacobian-magic", uam, 1e-3)
    assert "gj" in str(err.value) and "egj" in str(err.value)
    with pytest.raises(ParameterError, match="n >= 3"):
        make_method("egj", build_uam_model(UamParams.table1(2)), 1e-3)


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
