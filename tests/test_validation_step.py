"""The validation simulator's default RK4 step (1 ms, one step per IK sample) against the
1e-4 s step the paper cases were first validated with: the same record to far below any
figure reported (issue 8's speed target, "without loosening its accuracy"), on the paper's
planar robot and on a 7-DOF free flyer."""

import numpy as np
import pytest

from uamqp.core.planner import plan_open_loop
from uamqp.runner import hover_for, make_method_for, prepare
from uamqp.scenarios import load_scenario
from uamqp.simulation import SimulationSettings, ValidationSimulator


def _plan(sc, name=None):
    robot, th0, traj, payload = prepare(sc)
    task = sc.task_spec()
    method, _ = make_method_for(sc, name or sc.method.name, robot, task)
    hover = hover_for(sc, robot, th0)
    plan = plan_open_loop(method, robot, traj, th0, task=task, options=sc.plan_options(),
                          hover=hover, payload=payload)
    assert plan.final_status == "completed"
    return robot, hover, payload, plan


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper/s7_egj_load", "paper/s5_gj3_circle"])
def test_planar_one_millisecond_step_equals_the_fine_step(name):
    sc = load_scenario(name)
    robot, hover, payload, plan = _plan(sc)
    assert robot.base == "planar"
    K = plan.steps_completed
    out = {}
    for dt in (1e-3, 1e-4):
        sim = ValidationSimulator(robot, SimulationSettings(mode="pid", dt_s=dt),
                                  hover=hover, payload=sc.payload_params())
        out[dt] = sim.run(plan.t[:K], plan.theta[:K],
                          payload_z_grasp_m=None if payload is None else payload.z_grasp_m)
    a, b = out[1e-3], out[1e-4]
    assert np.abs(b.tau[:, 1]).max() > 1e-4  # the arm really disturbs the UAV
    np.testing.assert_allclose(a.t, b.t, atol=1e-12)
    np.testing.assert_allclose(a.q_base, b.q_base, atol=1e-9, rtol=0)
    np.testing.assert_allclose(a.ee, b.ee, atol=1e-9, rtol=0)
    np.testing.assert_allclose(a.tau, b.tau, atol=1e-8, rtol=0)
    if payload is not None:
        assert b.contact_force.max() > 0.1  # the load-picking case really touches the spring
        np.testing.assert_allclose(a.contact_force, b.contact_force, atol=1e-7, rtol=0)


def test_spatial_one_millisecond_step_equals_the_fine_step():
    sc = load_scenario("spatial/arm7_gj_line")
    sc = sc.model_copy(update={"trajectory": sc.trajectory.model_copy(
        update={"half_duration_s": 0.5, "accel_time_s": 0.2})})
    robot, hover, _, plan = _plan(sc, "gj")
    K = plan.steps_completed
    out = {dt: ValidationSimulator(robot, SimulationSettings(mode="pid", dt_s=dt),
                                   hover=hover).run(plan.t[:K], plan.theta[:K])
           for dt in (1e-3, 1e-4)}
    a, b = out[1e-3], out[1e-4]
    assert np.abs(b.tau_norm).max() > 0.01  # a run that really disturbs the UAV
    np.testing.assert_allclose(a.r_B, b.r_B, atol=1e-10, rtol=0)
    np.testing.assert_allclose(a.quat, b.quat, atol=1e-10, rtol=0)
    np.testing.assert_allclose(a.ee, b.ee, atol=1e-10, rtol=0)
    np.testing.assert_allclose(a.tau, b.tau, atol=1e-8, rtol=0)
