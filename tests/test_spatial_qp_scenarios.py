"""The QP scenarios of the spatial core (issue 9): every limit holds on the commanded rates
after every step, no chatter, bounded torque in the IK's rows; fixed-base and pink run
through ``uamqp compare``."""

import json

import numpy as np
import pytest
import yaml

from uamqp.cli import main
from uamqp.core.planner import plan_open_loop
from uamqp.robot.library import robots_available
from uamqp.run_metrics import commanded_acceleration, sign_flips
from uamqp.runner import hover_for, make_method_for, prepare
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

QP_SCENARIOS = ["arm7_qp_limits_circle", "arm7_qp_load_picking", "hextilt_qp_line"]
# sign flips above 0.05 N m of the IK's predicted torque, held (the planar ladder had 28)
MAX_FLIPS = {"arm7_qp_limits_circle": 1, "arm7_qp_load_picking": 1, "hextilt_qp_line": 0}


def _plan(name: str):
    sc = load_scenario(shipped_dir() / "spatial" / f"{name}.yaml")
    robot, th0, traj, payload = prepare(sc)
    task = sc.task_spec()
    method, opts = make_method_for(sc, sc.method.name, robot, task)
    plan = plan_open_loop(method, robot, traj, th0, task=task, options=sc.plan_options(),
                               hover=hover_for(sc, robot, th0), payload=payload)
    return sc, robot, opts, plan


@pytest.mark.slow
@pytest.mark.parametrize("name", QP_SCENARIOS)
def test_every_limit_holds_after_every_step_and_no_chatter(name):
    if name.startswith("hextilt") and not robots_available():
        pytest.skip('example-robot-data not installed: pip install "uamqp[robots]"')
    sc, robot, opts, plan = _plan(name)
    K = plan.steps_completed
    assert plan.final_status == "completed", plan.reason
    th, dth = plan.theta[:K], plan.dtheta[:K]
    dt = sc.ik.dt_s
    np.testing.assert_allclose(th[1:], th[:-1] + dth[:-1] * dt, atol=1e-12)  # forward rates
    tol = 1e-9
    assert np.all(th >= robot.q_min - tol) and np.all(th <= robot.q_max + tol)
    assert np.all(np.abs(dth) <= robot.dq_max + tol)
    acc = np.abs(commanded_acceleration(dth, dt))
    assert acc.max() <= opts["ddq_max_rad_s2"] * (1 + 1e-9)  # no bound dropped
    tau = plan.torque_residual[:K] / dt  # |f dq - b| / dt: the IK's reaction torque, N m
    assert sign_flips(tau) <= MAX_FLIPS[name]
    if opts.get("torque_mode") == "bounded":
        ok = plan.status[:K] == "optimal"
        assert ok.any()
        # every axis within tau_max on the optimal steps (the norm within sqrt(3) tau_max)
        assert np.all(tau[ok] <= np.sqrt(3) * opts["tau_max_Nm"] * (1 + 1e-6))


@pytest.mark.slow
def test_fixed_base_and_pink_run_through_compare(tmp_path):
    pytest.importorskip("pink", reason='pink not installed: pip install "uamqp[peers]"')
    src = yaml.safe_load((shipped_dir() / "spatial" / "arm7_egj_line.yaml").read_text())
    src["trajectory"].update(half_duration_s=1.0, accel_time_s=0.3)  # within the rate limits
    f = tmp_path / "short.yaml"
    f.write_text(yaml.safe_dump(src))
    out = tmp_path / "cmp"
    rc = main(["compare", str(f), "--methods", "fixed-base,pink,gj,egj,qp-daqp", "--out",
               str(out), "--summary-only"])
    assert rc == 0
    rows = json.loads((out / "comparison.json").read_text())["methods"]
    assert list(rows) == ["fixed-base", "pink", "gj", "egj", "qp-daqp"]
    assert all(r["status"] == "completed" for r in rows.values())
    # the baselines ignore the UAV's motion: they miss the path; egj and the QP do not
    assert rows["fixed-base"]["max_ee_error_m"] > 100 * rows["egj"]["max_ee_error_m"]
    assert rows["pink"]["max_ee_error_m"] > 100 * rows["egj"]["max_ee_error_m"]
    assert rows["qp-daqp"]["max_reaction_torque_Nm"] < 1e-2 * rows["gj"][
        "max_reaction_torque_Nm"]
    assert (out / "comparison.png").stat().st_size > 1000
