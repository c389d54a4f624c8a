"""The shipped actuator scenarios (issue 18 item 6; docs/actuators.md): each run states what
its description claims, with the figures measured there; trajectory.csv carries the
validated joint torques and summary.json's max_joint_torque_ratio is theirs; inactive
actuator rows change no answer."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
import yaml

from uamqp.cli.main import main
from uamqp.core.planner import plan_open_loop
from uamqp.methods import known_method_names
from uamqp.runner import hover_for, make_method_for, prepare, run_scenario
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir


def _load(name: str, edit=None):
    data = yaml.safe_load((shipped_dir() / f"{name}.yaml").read_text())
    if edit is not None:
        edit(data)
    return load_scenario(yaml.safe_dump(data), methods=known_method_names())


def _plan(sc, method: str, fast_path: bool = True):
    robot, th0, traj, payload = prepare(sc)
    m, _ = make_method_for(sc, method, robot, sc.task_spec())
    return plan_open_loop(m, robot, traj, th0, options=sc.plan_options(),
                          hover=hover_for(sc, robot, th0), payload=payload,
                          fast_path=fast_path), m


@pytest.mark.parametrize("method,tol", [
    ("qp-daqp", 1e-11), pytest.param("qp-proxqp", 1e-11, marks=pytest.mark.slow)])
def test_inactive_actuator_rows_change_no_answer(method, tol):
    """qp_egj_limits_3dof cut to 1.2 s each way (the joint-3 limit and the torque row's
    relaxation included): with efforts of 1e4 N m and a rate bound of 1e6 N m/s (rows that
    never bind) every step's rates equal the run without them to 1e-11 rad/s: most steps are
    answered on the warm set, whose KKT system sums the inactive rows' zero terms in another
    order (measured 2.8e-12; DAQP's own answers agreed to 1e-12), and ProxQP's hierarchy gains
    a level and its polished answer moves by rounding."""
    def cut(d):
        d["trajectory"]["half_duration_s"] = 1.2
        d["method"]["name"] = method

    def loose(d):
        cut(d)
        d["model"]["joint_limits"] = {f"joint_{i}": {"effort_Nm": 1e4} for i in (1, 2, 3)}
        d["method"]["options"].update(joint_effort_limits=True, tau_rate_max_Nm_s=1e6)

    # both step by step: a QP with actuator rows has no compiled whole step, and the two
    # routes round the base rate differently (tests/test_fast_path.py)
    plain, _ = _plan(_load("qp/qp_egj_limits_3dof", cut), method, fast_path=False)
    rows, m = _plan(_load("qp/qp_egj_limits_3dof", loose), method, fast_path=False)
    assert len(m.band_limits) == 3 and m.qp.m == 2 + 1 + 3 + 3 + 1  # the rows are there
    assert plain.final_status == rows.final_status == "completed"
    assert (plain.status == "torque_relaxed").any()  # not vacuous: the QP is really solved
    np.testing.assert_allclose(rows.dtheta, plain.dtheta, rtol=0, atol=tol)


def test_trajectory_csv_has_the_validated_joint_torques(tmp_path):
    """`uamqp run` on the paper's EGJ line (shortened) with joint efforts: trajectory.csv
    keeps its columns and adds tau_joint_1_Nm.. after them; their max |tau| / effort is
    summary.json's max_joint_torque_ratio; at rest at t = 0 they are the static torques,
    RNEA's arm rows at zero velocity and acceleration (gravity on the arm), to the hover
    loop's start transient."""
    data = yaml.safe_load((shipped_dir() / "paper" / "s6_egj_line.yaml").read_text())
    data["trajectory"].update(half_duration_s=0.25, accel_time_s=0.1,
                              displacement_m=[0.01, 0.006])
    data["model"]["joint_limits"] = {"joint_1": {"effort_Nm": 0.5},
                                     "joint_2": {"effort_Nm": 2.0}}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    out = tmp_path / "res"
    assert main(["run", str(f), "--out", str(out), "--quiet"]) == 0
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    head, d = rows[0], np.array(rows[1:], dtype=float)
    tau_cols = ["tau_joint_1_Nm", "tau_joint_2_Nm", "tau_joint_3_Nm"]
    assert head[-3:] == tau_cols
    assert head[:7] == ["t", "q1", "q2", "q3", "dq1", "dq2", "dq3"]
    assert head.index("contact_force") < head.index("tau_joint_1_Nm")
    tau = d[:, [head.index(c) for c in tau_cols]]
    summ = json.loads((out / "summary.json").read_text())
    ratio = max(np.abs(tau[:, 0]).max() / 0.5, np.abs(tau[:, 1]).max() / 2.0)
    assert summ["max_joint_torque_ratio"] == pytest.approx(ratio, rel=1e-9)
    import pinocchio as pin

    robot, th0, _, _ = prepare(load_scenario(f))
    q = robot.configuration(th0)
    g = pin.rnea(robot.model, robot.model.createData(), q, np.zeros(robot.nv),
                 np.zeros(robot.nv))[robot.nb:]
    # to 2e-3 N m: the hover loop's start transient (the base is not exactly at rest)
    np.testing.assert_allclose(tau[0], g, rtol=0, atol=2e-3)
    assert np.abs(g).max() > 1.0  # the arm's weight: not a vacuous comparison


@pytest.mark.slow
def test_the_rate_scenario_bounds_the_validated_reaction_torque_rate():
    """qp_egj_limits_3dof_rate: the validated reaction-torque rate stays below 60 N m/s
    (its description: 58.5; the shipped qp_egj_limits_3dof: 656), every step usable, the EE
    within 7 mm of the line."""
    sc = _load("spatial/qp_egj_limits_3dof_rate")
    assert sc.method.options["tau_rate_max_Nm_s"] == 20.0
    run = run_scenario(sc)
    m = run.metrics()
    assert m["status"] in ("completed", "degraded"), run.reason
    assert "failed" not in run.step_status_counts
    assert m["max_reaction_torque_rate_Nm_s"] < 60.0
    assert m["max_ee_error_m"] < 7e-3


@pytest.mark.slow
def test_servos_and_rotors_beside_the_ideal_twin():
    """arm7_qp_limits_circle_servos: the same plan as arm7_qp_limits_circle; the ideal
    validation asks the joints more than the servos' 0.7 N m (ratio > 1), the realistic one
    saturates them (actuator_saturation_s > 0, |tau| <= effort) and the servos' lag smooths
    the reaction-torque rate."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from compare_actuators import figures

    sc = _load("spatial/arm7_qp_limits_circle_servos")
    effort = np.array(sc.validation.actuators.servo.effort_Nm)
    ideal = figures(_load("spatial/arm7_qp_limits_circle"), effort)
    real = figures(sc)
    assert ideal["max_joint_torque_ratio"] > 1.0
    assert real["max_joint_torque_ratio"] <= 1.0 + 1e-9
    assert real["actuator_saturation_s"] > 0.0
    assert real["max_reaction_torque_rate_Nm_s"] < ideal["max_reaction_torque_rate_Nm_s"]
    assert math.isfinite(real["max_ee_error_m"])


HEAVY = "spatial/paper_load_picking_heavy"


@pytest.mark.slow
@pytest.mark.parametrize("method,ratio", [("gj", 1.11), ("egj", 1.16)])
def test_the_exact_methods_exceed_the_servo_effort_with_the_heavy_load(method, ratio):
    """paper_load_picking_heavy run by gj / egj: the validated joint torques exceed the
    efforts (max_joint_torque_ratio as its description says), the EE on the path."""
    def by(d):
        d["method"] = {"name": method}

    m = run_scenario(_load(HEAVY, by)).metrics()
    assert m["status"] == "completed"
    assert m["max_joint_torque_ratio"] == pytest.approx(ratio, abs=0.01)
    assert m["max_ee_error_m"] < 2e-4


@pytest.mark.slow
def test_the_qp_keeps_the_servo_effort_with_the_heavy_load():
    """paper_load_picking_heavy as shipped (the QP with joint_effort_limits): the validated
    max_joint_torque_ratio <= 1 (+1e-2: the rows hold the IK's torque model exactly; the
    validation's base dynamics differ), tracking kept to 0.5 mm, no step failed, the zero
    torque given where the efforts need it (torque_relaxed steps)."""
    run = run_scenario(_load(HEAVY))
    m = run.metrics()
    assert m["status"] == "completed"
    assert m["max_joint_torque_ratio"] <= 1.0 + 1e-2
    assert m["max_ee_error_m"] < 5e-4
    assert run.step_status_counts.get("torque_relaxed", 0) > 0
    assert "failed" not in run.step_status_counts
