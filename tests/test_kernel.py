"""The compiled step kernel (uamqp.step_kernel) against the numpy reference, at 1e-10 on every
shipped robot: the state's derived quantities, the rows, the exact solve, the momentum
model's rates, the configuration step, and whole plans. The reference objects are built with
``uamqp.kernel.COMPILED`` set to None (what ``UAMQP_KERNEL=numpy`` does at import).

The kernel must be built: unless ``UAMQP_KERNEL=numpy`` is set, a missing build FAILS here
(``pip install -e .`` builds it), it is never skipped."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uamqp import kernel
from uamqp.core.momentum_model import RATE_SIZE, MomentumModel
from uamqp.core.planner import ConfigurationIntegrator, plan_open_loop
from uamqp.core.rows import RowBuilder
from uamqp.core.tasks import PLANAR_TASK, TaskSpec
from uamqp.hover_pid import HoverPidParams, PidGains
from uamqp.methods import make_method
from uamqp.robot.library import example_robot, robots_available
from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
from uamqp.robot.state import RobotState
from uamqp.robot.urdf import load_urdf

FORCED_NUMPY = os.environ.get("UAMQP_KERNEL", "").strip().lower() == "numpy"
needs_kernel = pytest.mark.skipif(FORCED_NUMPY, reason="UAMQP_KERNEL=numpy forces the reference")
TOL = dict(rtol=1e-10, atol=1e-10)
# A QP plan past its first active bound: most steps are answered on the warm set, one LU
# solve of a KKT system whose right-hand side holds the relaxed rows' 1e6 weights; LAPACK's
# and Eigen's LUs differ there by ~1e-12 rad/s per step, and the open-loop plan carries the
# difference on (it grows smoothly, through shortcut-only stretches too: 3.8e-10 rad/s
# after 4000 steps on spatial/arm7_qp_limits_circle). Per call the two decide alike
# (tests/test_qp_warm_set.py).
QP_PLAN_TOL = dict(rtol=1e-9, atol=1e-9)


def test_the_compiled_kernel_is_built_unless_numpy_is_forced():
    if FORCED_NUMPY:
        assert kernel.COMPILED is None and kernel.kernel_name() == "numpy"
    else:
        assert kernel.COMPILED is not None, (
            "uamqp.step_kernel did not build or import: `pip install -e .` builds it "
            "(set UAMQP_KERNEL=numpy to run the numpy reference only)")
        assert kernel.kernel_name() == "compiled"


def seven_dof() -> ParametricUam:
    rng = np.random.default_rng(3)
    axes = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 1, 0), (1, 0, 0)]
    links = tuple(LinkSpec3D(axis=a, offset_xyz_m=(0.0, 0.01, -0.12),
                             offset_rpy_rad=tuple(rng.uniform(-0.3, 0.3, 3).tolist()),
                             mass_kg=0.2, com_xyz_m=(0.01, 0.0, -0.05),
                             inertia_kgm2=(5e-4, 4e-4, 3e-4)) for a in axes)
    return ParametricUam(links=links, ee_xyz_m=(0.0, 0.0, -0.06), uav_mass_kg=3.0,
                         uav_inertia_kgm2=(0.05, 0.06, 0.09), name="k7")


URDF = Path(__file__).resolve().parents[1] / "uamqp" / "robot" / "data" / "quad_arm4.urdf"
ROBOTS = {
    "paper_planar": lambda: paper_robot(base="planar"),
    "paper_free_flyer": lambda: paper_robot(base="free_flyer"),
    "arm7_free_flyer": lambda: build_parametric(seven_dof(), "free_flyer"),
    "arm7_planar_base": lambda: build_parametric(seven_dof(), "planar"),
    "urdf_quad_arm4": lambda: load_urdf(URDF, "gripper"),
    "hextilt": lambda: example_robot("hextilt_flying_arm_5"),
    "borinot": lambda: example_robot("borinot_flying_arm_2"),
    "hector_so101": lambda: example_robot("hector_so101"),
}
EXAMPLE = {"hextilt", "borinot", "hector_so101"}


def _robot(name):
    if name in EXAMPLE and not robots_available():
        pytest.skip("example-robot-data (the optional 'robots' extra) is not installed")
    return ROBOTS[name]()


def _task(robot):
    if robot.base == "planar":
        return PLANAR_TASK
    if robot.n >= 6:
        return TaskSpec()
    return TaskSpec(position_axes="xz", zero_torque_axes=("pitch",))


def _random(robot, rng):
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    if robot.base == "free_flyer":
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
    return q, rng.normal(size=robot.nv) * 0.3


STATE_ATTRS = ("A_B", "M_bb", "M_bm", "H_arm", "J_e", "J_B", "com", "ee", "R_B", "arm_com",
               "arm_gravity_moment", "com_gravity_moment")


@needs_kernel
@pytest.mark.parametrize("name", ROBOTS)
def test_state_rows_solve_rates_equal_the_reference(name, reference):
    robot = _robot(name)
    task = _task(robot)
    ref, fast = reference(RobotState, robot), RobotState(robot)
    assert ref.kernel_state is None and fast.kernel_state is not None
    rb_ref, rb_fast = reference(RowBuilder, ref, task), RowBuilder(fast, task)
    methods = [m for m in ("gj", "egj") if m == "gj" or task.n_ee + task.n_torque <= robot.n]
    hover = HoverPidParams(roll=PidGains(30.0, 2.0, 20.0), torque_trim_Nm=(0.01, -0.02, 0.0))
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, v = _random(robot, rng)
        ref.update(q)
        fast.update(q)
        for a in STATE_ATTRS:
            np.testing.assert_allclose(getattr(fast, a), getattr(ref, a), **TOL, err_msg=a)
        h = ref.A_B @ v
        r0, r1 = rb_ref.build(ref, h), rb_fast.build(fast, h)
        for a in ("p_b", "X", "base_free", "A", "c", "R_sel"):
            np.testing.assert_allclose(getattr(r1, a), getattr(r0, a), **TOL, err_msg=a)
        v_task, target = rng.normal(size=task.n_ee) * 0.1, rng.normal(size=3) * 0.01
        for m in methods:
            s0 = reference(make_method, m, robot, task, 1e-3).solve(ref, h, v_task, target)
            s1 = make_method(m, robot, task, 1e-3).solve(fast, h, v_task, target)
            assert s1.status == s0.status
            np.testing.assert_allclose(s1.dq, s0.dq, **TOL)
            np.testing.assert_allclose(s1.base_rate, s0.base_rate, **TOL)
            for k in ("tracking_residual", "condition", "rate_ratio"):
                np.testing.assert_allclose(getattr(s1, k), getattr(s0, k), rtol=1e-8,
                                           atol=1e-10, err_msg=k)
            assert s1.info.keys() == s0.info.keys()
        R_ref = pin.exp3(rng.normal(size=3) * 0.3)
        mm_ref = reference(MomentumModel, robot, hover, None, 0.1, R_ref)
        mm = MomentumModel(robot, hover, None, 0.1, R_ref)
        out0, out1 = np.zeros(RATE_SIZE), np.zeros(RATE_SIZE)
        integ = rng.normal(size=4) * 0.01
        mm_ref.rates_into(ref, v, h, integ, 0.0, np.zeros(3), out0)
        mm.rates_into(fast, v, h, integ, 0.0, np.zeros(3), out1)
        np.testing.assert_allclose(out1, out0, **TOL)
        integ_ref, integ_fast = (reference(ConfigurationIntegrator, robot),
                                 ConfigurationIntegrator(robot))
        for R in (None, ref.R_root):
            np.testing.assert_allclose(integ_fast(q, v, 1e-3, R), integ_ref(q, v, 1e-3, R),
                                       **TOL)


@needs_kernel
def test_singular_and_non_finite_steps_keep_the_reference_status(reference):
    """The kernel hands singular and non-finite steps to the reference: same status, reason."""
    robot = paper_robot(base="free_flyer")
    st = RobotState(robot)
    st.update(robot.configuration(np.zeros(3)))  # a straight arm
    h = np.zeros(6)
    for v_task in (np.array([np.nan, 0.0]), np.array([0.1, 0.0])):
        s1 = make_method("gj", robot, PLANAR_TASK, 1e-3).solve(st, h, v_task, np.zeros(3))
        ref = reference(RobotState, robot)
        ref.update(st.q)
        s0 = reference(make_method, "gj", robot, PLANAR_TASK, 1e-3).solve(ref, h, v_task,
                                                                           np.zeros(3))
        assert (s1.status, s1.reason) == (s0.status, s0.reason)
        np.testing.assert_allclose(s1.dq, s0.dq, **TOL)


SCENARIOS = ["paper/s6_egj_line"] + [  # one in the fast subset, the others full runs
    pytest.param(s, marks=pytest.mark.slow) for s in (
        "paper/s7_egj_load", "spatial/arm7_egj_line", "spatial/paper_egj_line_free_flyer",
        "spatial/arm7_qp_limits_circle", "spatial/hextilt_gj_line", "spatial/borinot_gj_plane")]
NEEDS_ROBOTS = {"spatial/hextilt_gj_line", "spatial/borinot_gj_plane"}


def _plan(name):
    from uamqp.runner import hover_for, make_method_for, prepare
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario

    sc = load_scenario(resolve_scenario(name))
    robot, th0, trajectory, payload = prepare(sc)
    task, hover = sc.task_spec(), hover_for(sc, robot, th0)
    method = make_method_for(sc, sc.method.name, robot, task)[0]
    return plan_open_loop(method, robot, trajectory, th0, task=task,
                          options=sc.plan_options(), hover=hover, payload=payload)


@needs_kernel
@pytest.mark.parametrize("name", SCENARIOS)
def test_whole_plans_equal_the_reference(name, reference):
    """A whole open-loop plan (every step: state, rows, solve, rates, integration) by the
    kernel equals the numpy reference's at 1e-10 (q, momentum, rates, residuals, status;
    a QP plan 1e-9: QP_PLAN_TOL) with the same QP source on every step."""
    if name in NEEDS_ROBOTS and not robots_available():
        pytest.skip("example-robot-data (the optional 'robots' extra) is not installed")
    p0, p1 = reference(_plan, name), _plan(name)
    assert p1.final_status == p0.final_status and p1.steps_completed == p0.steps_completed
    assert list(p1.status) == list(p0.status)
    k = p0.steps_completed
    tol = QP_PLAN_TOL if "qp" in name else TOL
    for a in ("q", "h", "dtheta", "ee_model"):
        np.testing.assert_allclose(getattr(p1, a)[:k], getattr(p0, a)[:k], **tol, err_msg=a)
    np.testing.assert_array_equal(p1.qp_source[:k], p0.qp_source[:k])  # the same answerer
    np.testing.assert_allclose(p1.tracking_residual[:k], p0.tracking_residual[:k], rtol=1e-6,
                               atol=1e-10)
