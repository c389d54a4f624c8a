"""The core's exact step (gj, egj) on the paper's planar robot equals a textbook
np.linalg implementation of the planar equations (Eqs. 23-26, 29, 34) to 1e-12.

The reference reads only RobotState's matrices: the base rows [M_bb M_bm] of the joint-space
inertia (the paper's H, Eq. 23: [L_x, L_z, K_phi] = H v), the EE Jacobian's x and z rows and
the arm's angular-momentum row about the pitch axis of H_arm; it inverts with np.linalg.solve
and np.linalg.pinv. The core's rows (RowBuilder: LAPACK Cholesky, a 3-D rotation of the
torque row, dgesdd) are a different computation of the same numbers.
"""

import numpy as np
import pytest

from uamqp.core.methods import ExactOptions, IkMethod, min_norm_solve
from uamqp.core.planner import plan_open_loop
from uamqp.core.result import StepResult, StepStatus
from uamqp.core.tasks import PLANAR_TASK
from uamqp.methods import make_method
from uamqp.robot import RobotState, paper_robot
from uamqp.robot.table1 import UamParams
from uamqp.runner import hover_for, prepare
from uamqp.scenarios import load_scenario

STEPS = 500
XZ = [0, 2]
PITCH = 4  # row of K_y in [L; K]: the planar K_phi is -K_y


def textbook_rows(state: RobotState, h: np.ndarray, v_des: np.ndarray, target: np.ndarray):
    """The planar rows with np.linalg: (J_G, drift-corrected rhs, f, b, X, v_free).

    p_b = J_Bb^T h (Eq. 23), X = M_bb^-1 M_bm, v_free = M_bb^-1 p_b (Eq. 24), J_G = J_em -
    J_eb X and rhs = v - J_eb v_free on the x, z rows (Eqs. 25-26); the zero-torque row
    about the pitch axis f = K_m - K_b X, b = K_target - K_b v_free (Eq. 34 corrected)."""
    p_b = state.J_Bb.T @ h
    X = np.linalg.solve(state.M_bb, state.M_bm)
    free = np.linalg.solve(state.M_bb, p_b)
    Jb, Jm = state.J_e[XZ, :3], state.J_e[XZ, 3:]
    J_G = Jm - Jb @ X
    rhs = v_des - Jb @ free
    kb, km = state.H_arm[PITCH, :3], state.H_arm[PITCH, 3:]
    f = km - kb @ X
    b = target[1] - kb @ free
    return J_G, rhs, f, b, X, free


def reference_solve(state, h, v_des, target, torque_row: bool, max_cond=1e8):
    """Eqs. 23-26 (and 29/34) written out with np.linalg.solve and np.linalg.pinv:
    (dq, cond, base rate) or (None, cond) when singular."""
    J_G, rhs, f, b, X, free = textbook_rows(state, h, v_des, target)
    A, r = (np.vstack([J_G, f]), np.r_[rhs, b]) if torque_row else (J_G, rhs)
    s = np.linalg.svd(A, compute_uv=False)
    cond = s[0] / s[-1] if s[-1] > 0 else np.inf
    if cond > max_cond:
        return None, cond, None
    dq = np.linalg.solve(A, r) if A.shape[0] == A.shape[1] else np.linalg.pinv(A) @ r
    return dq, cond, free - X @ dq


class ReferenceMethod(IkMethod):
    """The textbook step as a core method (the planner drives it like any other)."""

    def __init__(self, robot, torque_row):
        super().__init__(robot, PLANAR_TASK, 1e-3)
        self.torque_row = torque_row

    def solve(self, state, h, v_task, k_arm_target):
        dq, cond, base = reference_solve(state, h, v_task, k_arm_target, self.torque_row)
        return StepResult(dq=dq, base_rate=base, status=StepStatus.SOLVED, condition=cond)


class _Truncated:
    def __init__(self, traj, duration):
        self._t = traj
        self.duration_s = duration

    def sample(self, t):
        return self._t.sample(t)


CASES = [("s5_gj2_line", "gj"), ("s5_gj3_line", "gj"), ("s6_egj_line", "egj"),
         ("s7_egj_load", "egj"), ("s7_gj_load", "gj"), ("s6_egj_circle", "egj")]


@pytest.mark.parametrize("name, method", CASES)
def test_plan_matches_reference(name, method):
    """The first STEPS steps of each paper task: the core method and the textbook reference
    driven by the same planner give the same rates, states and condition numbers."""
    sc = load_scenario(f"paper/{name}")
    robot, q0, traj, payload = prepare(sc)
    task = sc.task_spec()
    assert task == PLANAR_TASK
    core = make_method(method, robot, task, sc.ik.dt_s)
    ref = ReferenceMethod(robot, method == "egj")
    plans = [plan_open_loop(m, robot, _Truncated(traj, STEPS * sc.ik.dt_s), q0, task=task,
                            options=sc.plan_options(), hover=hover_for(sc, robot, q0),
                            payload=payload) for m in (core, ref)]
    a, b = plans
    assert a.final_status == b.final_status == "completed"
    assert a.steps_completed == STEPS + 1
    assert np.abs(a.dtheta).max() > 1e-3  # the arm really moves
    np.testing.assert_allclose(a.dtheta, b.dtheta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.h, b.h, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.condition, b.condition, rtol=1e-9)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_random_states_match_reference(n, rng, unlimited):
    robot = paper_robot(UamParams.table1(n), "planar")
    st = RobotState(robot)
    gjm = unlimited(make_method("gj", robot, PLANAR_TASK))
    egjm = unlimited(make_method("egj", robot, PLANAR_TASK)) if n >= 3 else None
    for _ in range(200):
        q = np.r_[rng.normal(size=2) * 0.1, rng.normal() * 0.2, rng.uniform(-2.5, 2.5, n)]
        st.update(q)
        h = np.zeros(6)
        h[[0, 2, 4]] = rng.normal(size=3) * 0.1  # the planar base's momentum (L_x, L_z, K_y)
        v = rng.normal(size=2) * 0.05
        target = np.array([0.0, float(rng.normal() * 0.01), 0.0])
        for m, row in ((gjm, False), (egjm, True)):
            if m is None:
                continue
            res = m.solve(st, h, v, target)
            dq, cond, base = reference_solve(st, h, v, target, row)
            J_G, rhs, f, b, X, free = textbook_rows(st, h, v, target)
            assert res.status is StepStatus.SOLVED
            np.testing.assert_allclose(res.dq, dq, rtol=0, atol=1e-12 * max(1, np.abs(dq).max()))
            np.testing.assert_allclose(res.base_rate, base, rtol=0, atol=1e-12)
            np.testing.assert_allclose(res.condition, cond, rtol=1e-9)
            rows = m.rows
            np.testing.assert_allclose(rows.J, J_G, rtol=0, atol=1e-12)
            np.testing.assert_allclose(v - rows.drift, rhs, rtol=0, atol=1e-12)
            np.testing.assert_allclose(rows.X, X, rtol=0, atol=1e-12)
            np.testing.assert_allclose(rows.base_free, free, rtol=0, atol=1e-12)
            np.testing.assert_allclose(rows.F[0], f, rtol=0, atol=1e-12)
            np.testing.assert_allclose(rows.torque_rhs(target), [b], rtol=0, atol=1e-12)
            # residuals as reported
            if row:
                assert res.torque_residual < 1e-12
            else:
                assert res.torque_residual == pytest.approx(abs(f @ dq - b), abs=1e-12)
            assert res.tracking_residual < 1e-12


def test_singular_configuration_is_reported():
    # Stretched 3-DOF arm, straight down: the arm Jacobian loses rank.
    robot = paper_robot(UamParams.table1(3), "planar")
    st = RobotState(robot).update(np.zeros(6))
    opts = {"singular_condition": ExactOptions().singular_condition}
    v, target = np.array([0.01, 0.0]), np.zeros(3)
    for name in ("gj", "egj"):
        m = make_method(name, robot, PLANAR_TASK, options=opts)
        res = m.solve(st, np.zeros(6), v, target)
        ref = reference_solve(st, np.zeros(6), v, target, name == "egj")
        assert ref[0] is None  # the reference finds it singular too
        assert res.status is StepStatus.SINGULAR and not res.status.usable
        np.testing.assert_array_equal(res.dq, 0.0)
        assert "singular" in res.reason
    # ...and a regular posture nearby is solved by both
    st.update(np.r_[0.0, 0.0, 0.0, 0.5, -1.0, 0.8])
    for name in ("gj", "egj"):
        res = make_method(name, robot, PLANAR_TASK).solve(st, np.zeros(6), v, target)
        assert res.status is StepStatus.SOLVED
        assert reference_solve(st, np.zeros(6), v, target, name == "egj")[0] is not None


def test_min_norm_solve_agrees_with_numpy(rng):
    """min_norm_solve (LAPACK dgesdd) is np.linalg.pinv's answer with cond_2 = np.linalg.cond;
    an exactly rank-deficient matrix gets a condition number no method accepts."""
    for shape in ((2, 2), (2, 3), (2, 5), (3, 3)):
        for _ in range(50):
            A = rng.normal(size=shape)
            b = rng.normal(size=shape[0])
            x, cond = min_norm_solve(A, b)
            np.testing.assert_allclose(x, np.linalg.pinv(A) @ b, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(cond, np.linalg.cond(A), rtol=1e-9)
    # exactly rank-deficient: the condition number is far above any singular_condition, so
    # every exact method classifies the step as singular (its dq is never used)
    for A in ([[1.0, 2.0], [2.0, 4.0]], [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]]):
        _, cond = min_norm_solve(np.array(A), np.ones(2))
        assert cond > 1e15 > ExactOptions().singular_condition


def test_method_rows_track_state_updates():
    """The rows a method keeps are those of the state it was last given (no stale rows when
    one RobotState is updated in place, as the planner does)."""
    robot = paper_robot(UamParams.table1(3), "planar")
    st = RobotState(robot)
    gj = make_method("gj", robot, PLANAR_TASK)
    h = np.array([0.1, 0.0, 0.0, 0.0, 0.01, 0.0])
    seen = []
    for q3 in (0.3, 0.9):
        st.update(np.array([0.0, 0.0, 0.0, 0.5, -1.2, q3]))
        gj.solve(st, h, np.zeros(2), np.zeros(3))
        X = np.linalg.solve(st.M_bb, st.M_bm)
        np.testing.assert_allclose(gj.rows.J, st.J_e[XZ, 3:] - st.J_e[XZ, :3] @ X, atol=1e-12)
        seen.append(gj.rows.J.copy())
    assert np.abs(seen[0] - seen[1]).max() > 1e-3
