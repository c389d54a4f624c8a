"""The spatial scenario files end to end: the paper's robot on a free flyer equals the planar
run, every file loads and reloads from its resolved dump, the counterweight claim, the results
folder of a spatial run, and the exact methods' named statuses on the shipped robots."""

import csv
import json

import numpy as np
import pytest
import yaml

from uamqp.cli import main
from uamqp.core.planner import plan_open_loop
from uamqp.robot.library import INSTALL_HINT, robots_available
from uamqp.runner import (
    RunResult,
    hover_for,
    make_method_for,
    prepare,
    run_scenario,
)
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir, shipped_files

SPATIAL = shipped_files("spatial")
needs_robots = pytest.mark.skipif(not robots_available(),
                                  reason=f"example-robot-data not installed: {INSTALL_HINT}")


def _load(name: str):
    group, stem = name.split("/")
    return load_scenario(shipped_dir() / group / f"{stem}.yaml")


def test_every_spatial_scenario_loads_and_reloads_from_its_resolved_dump():
    assert len(SPATIAL) >= 10
    for path in SPATIAL:
        sc = load_scenario(path)
        assert sc.description.strip(), f"{path.name} states what it shows"
        again = load_scenario(yaml.safe_dump(sc.resolved()))
        assert again == sc


@pytest.mark.slow
@pytest.mark.parametrize("spatial, planar", [("spatial/paper_egj_line_free_flyer",
                                               "paper/s6_egj_line"),
                                              ("spatial/paper_gj_line_free_flyer",
                                               "paper/s5_gj3_line")])
def test_paper_robot_on_a_free_flyer_equals_the_planar_run(spatial, planar):
    """Joint angles to 1e-9 rad and the validated base to 1e-9 m / rad at every sample, with
    y, roll and yaw staying 0 (issue 8's planar-equivalence test, end to end)."""
    ff = run_scenario(_load(spatial))
    pl = run_scenario(_load(planar))
    assert isinstance(ff, RunResult)
    assert ff.status == pl.status == "completed"
    K = pl.plan.steps_completed
    assert pl.robot.base == "planar" and ff.robot.base == "free_flyer"
    np.testing.assert_allclose(ff.plan.theta[:K], pl.plan.theta[:K], atol=1e-9, rtol=0)
    np.testing.assert_allclose(ff.dtheta_cmd[:K], pl.dtheta_cmd[:K], atol=1e-9, rtol=0)
    s, p = ff.sim, pl.sim
    np.testing.assert_allclose(s.r_B, p.r_B, atol=1e-9, rtol=0)
    np.testing.assert_allclose(s.rpy, p.rpy, atol=1e-9, rtol=0)  # phi about -y: -pitch
    np.testing.assert_allclose(s.ee, p.ee, atol=1e-9, rtol=0)
    np.testing.assert_allclose(s.tau, p.tau, atol=1e-9, rtol=0)
    assert np.abs(s.r_B[:, 1]).max() < 1e-12
    assert np.abs(s.rpy[:, [0, 2]]).max() < 1e-12
    fm, pm = ff.metrics(), pl.metrics()
    for key in ("max_ee_error_m", "max_base_dx_m", "max_base_dz_m", "max_reaction_torque_Nm"):
        assert fm[key] == pytest.approx(pm[key], rel=1e-6, abs=1e-12)


def _plan(name: str):
    sc = _load(name)
    robot, th0, traj, payload = prepare(sc)
    task = sc.task_spec()
    method, _ = make_method_for(sc, sc.method.name, robot, task)
    return robot, plan_open_loop(method, robot, traj, th0, task=task,
                                      options=sc.plan_options(),
                                      hover=hover_for(sc, robot, th0), payload=payload)


def test_the_counterweight_makes_the_reach_that_plain_egj_cannot():
    """Sec. 8: the 0.2 m reach drives the plain 3-DOF EGJ toward singularity (rates over the
    4 rad/s limit, then past 10x it: ``rate_limit_exceeded``, then ``diverged``, named); with
    the 1 kg counterweight on its rail the same rows stay well conditioned and every commanded
    rate and coordinate keeps its limit."""
    robot0, plain = _plan("spatial/paper_no_counterweight_reach")
    robot1, cw = _plan("spatial/paper_counterweight_reach")
    assert plain.final_status == "diverged" and "more than 10x" in plain.reason
    assert cw.final_status == "completed"
    K0, K1 = plain.steps_completed, cw.steps_completed
    assert "rate_limit_exceeded" in set(plain.status[:K0])
    assert np.nanmax(plain.condition[:K0]) > 1e2
    assert np.nanmax(np.abs(plain.dtheta[:K0])) > robot0.dq_max.max()
    assert np.nanmax(cw.condition[:K1]) < 50
    assert np.all(np.abs(cw.dtheta[:K1]) <= robot1.dq_max)
    assert np.all((cw.theta[:K1] >= robot1.q_min) & (cw.theta[:K1] <= robot1.q_max))
    assert np.ptp(cw.theta[:K1, 3]) > 0.1  # the counterweight really moves (m)


@needs_robots
def test_hextilt_egj_with_roll_and_pitch_rows_is_singular_by_name():
    robot, plan = _plan("spatial/hextilt_egj_rp_line")
    assert plan.final_status == "singular"
    assert "condition" in plan.reason and "QP" in plan.reason


def test_a_spatial_run_writes_a_whole_results_folder(tmp_path):
    """uamqp run on a (shortened) spatial scenario: trajectory.csv with the 3-D columns and
    the commanded rates (forward convention), summary.json with the 3-D figures, figures."""
    src = yaml.safe_load((shipped_dir() / "spatial" / "arm7_egj_line.yaml").read_text())
    src["trajectory"].update(half_duration_s=0.6, accel_time_s=0.2)  # within the 4 rad/s
    f = tmp_path / "short.yaml"
    f.write_text(yaml.safe_dump(src))
    out = tmp_path / "res"
    assert main(["run", str(f), "--out", str(out), "--quiet"]) == 0
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    for col in ("x", "y", "z", "qx", "qy", "qz", "qw", "roll", "pitch", "yaw", "ee_y",
                "tau_x", "tau_y", "tau_z", "tau_reaction", "U4", "dq7", "dq7_replay"):
        assert col in head
    q = data[:, [head.index(f"q{i}") for i in range(1, 8)]]
    dq = data[:, [head.index(f"dq{i}") for i in range(1, 8)]]
    np.testing.assert_allclose(q[1:], q[:-1] + dq[:-1] * 1e-3, atol=1e-9)
    summ = json.loads((out / "summary.json").read_text())
    for key in ("max_base_dy_m", "max_base_tilt_rad", "max_base_yaw_rad",
                "max_reaction_torque_x_Nm", "reaction_torque_sign_flips"):
        assert key in summ
    assert summ["status"] == "completed" and summ["max_reaction_torque_Nm"] < 1e-3
    assert (out / "strobe.png").stat().st_size > 1000
    assert load_scenario(out / "scenario.yaml").model.source == "arm"
