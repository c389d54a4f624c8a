"""The validation simulators' default RK4 step (1 ms, one step per IK sample) against the
1e-4 s step the paper cases were first validated with: the same record to far below any
figure reported (issue 8's speed target, "without loosening its accuracy")."""

import numpy as np
import pytest

from uamqp.core.planner import plan_open_loop
from uamqp.ik.planner import plan_open_loop
from uamqp.methods import make_method
from uamqp.runner import prepare
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import resolve_scenario
from uamqp.simulation import SimulationSettings, ValidationSimulator
from uamqp.simulation.validation import ValidationSimulator
from uamqp.runner import core_task, hover_for, make_method_for, prepare


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper/s7_egj_load", "paper/s5_gj3_circle"])
def test_planar_one_millisecond_step_equals_the_fine_step(name):
    sc = load_scenario(resolve_scenario(name))
    uam, q0, traj, payload = prepare(sc)
    method = make_method(sc.method.name, uam, sc.ik.dt_s, sc.exact_options())
    plan = plan_open_loop(method, uam, traj, q0, options=sc.plan_options(),
                          hover=sc.hover_params(), payload=payload)
    K = plan.steps_completed
    out = {}
    for dt in (1e-3, 1e-4):
        sim = ValidationSimulator(uam.params, SimulationSettings(mode="pid", dt_s=dt),
                                  hover=sc.hover_params(), payload=sc.payload_params())
        out[dt] = sim.run(plan.t[:K], plan.q_arm[:K],
                          payload_z_grasp_m=None if payload is None else payload.z_grasp_m)
    a, b = out[1e-3], out[1e-4]
    np.testing.assert_allclose(a.t, b.t, atol=1e-12)
    np.testing.assert_allclose(a.base, b.base, atol=1e-9, rtol=0)
    np.testing.assert_allclose(a.ee, b.ee, atol=1e-9, rtol=0)
    np.testing.assert_allclose(a.tau_reaction, b.tau_reaction, atol=1e-8, rtol=0)


def test_spatial_one_millisecond_step_equals_the_fine_step():
    sc = load_scenario(resolve_scenario("spatial/arm7_gj_line"))
    sc = sc.model_copy(update={"trajectory": sc.trajectory.model_copy(
        update={"half_duration_s": 0.5, "accel_time_s": 0.2})})
    robot, th0, traj, payload = prepare(sc)
    task = core_task(sc)
    method, _ = make_method_for(sc, "gj", robot, task)
    hover = hover_for(sc, robot, th0)
    plan = plan_open_loop(method, robot, traj, th0, task=task, options=sc.plan_options(),
                               hover=hover)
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
