"""The plain-float exact step equals a textbook np.linalg implementation to 1e-12."""


import numpy as np
import pytest

from uamqp.ik.generalized_jacobian import GeneralizedJacobian, zero_torque_row
from uamqp.ik.methods import (
    ExactOptions,
    ExtendedGeneralizedJacobianMethod,
    GeneralizedJacobianMethod,
    IkMethod,
    _min_norm_solve,
)
from uamqp.ik.planner import plan_open_loop
from uamqp.core.result import StepResult, StepStatus
from uamqp.methods import known_method_names, make_method
from uamqp.model import UamConfiguration, UamParams, build_uam_model
from uamqp.runner import prepare
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

PAPER = shipped_dir() / "paper"
STEPS = 500


def reference_solve(cfg, momentum, v_des, target, torque_row: bool, max_cond=1e8):
    """Eqs. 23-26 (and 29/34) written out with np.linalg.solve and np.linalg.pinv."""
    H = cfg.H
    Hb, Hm = H[:, :3], H[:, 3:]
    X = np.linalg.solve(Hb, Hm)
    free = np.linalg.solve(Hb, momentum)
    Jb, Jm = cfg.J_ee[:, :3], cfg.J_ee[:, 3:]
    J_G = Jm - Jb @ X
    rhs = v_des - Jb @ free
    A, b = J_G, rhs
    if torque_row:
        hb = cfg.H_arm[2, :3]
        f = cfg.H_arm[2, 3:] - hb @ X
        A = np.vstack([J_G, f])
        b = np.r_[rhs, target - hb @ free]
    s = np.linalg.svd(A, compute_uv=False)
    cond = s[0] / s[-1] if s[-1] > 0 else np.inf
    if cond > max_cond:
        return None, cond
    dq = np.linalg.solve(A, b) if A.shape[0] == A.shape[1] else np.linalg.pinv(A) @ b
    return dq, cond, free - X @ dq, J_G, X, free


class ReferenceMethod(IkMethod):
    def __init__(self, n, torque_row):
        super().__init__(n)
        self.torque_row = torque_row

    def solve(self, cfg, momentum, v_des, target):
        dq, cond, base, *_ = reference_solve(cfg, momentum, v_des, target, self.torque_row)
        return StepResult(dq=dq, base_rate=base, status=StepStatus.SOLVED, condition=cond)


CASES = [("s5_gj2_line", "gj"), ("s5_gj3_line", "gj"), ("s6_egj_line", "egj"),
         ("s7_egj_load", "egj"), ("s7_gj_load", "gj"), ("s6_egj_circle", "egj")]


@pytest.mark.parametrize("name, method", CASES)
def test_plan_matches_reference(name, method):
    sc = load_scenario(PAPER / f"{name}.yaml", methods=known_method_names())
    uam, q0, traj, payload = prepare(sc)
    # Same trajectory start, shortened: the first STEPS steps of the task.
    fast = make_method(method, uam, sc.ik.dt_s, sc.exact_options(), {})
    ref = ReferenceMethod(uam.n_joints, method == "egj")
    plans = []
    for m in (fast, ref):
        short = _Truncated(traj, STEPS * sc.ik.dt_s)
        plans.append(plan_open_loop(m, uam, short, q0, options=sc.plan_options(),
                                    hover=sc.hover_params(), payload=payload))
    a, b = plans
    assert a.final_status == b.final_status == "completed"
    np.testing.assert_allclose(a.dq, b.dq, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.condition, b.condition, rtol=1e-9)


class _Truncated:
    def __init__(self, traj, duration):
        self._t = traj
        self.duration_s = duration

    def sample(self, t):
        return self._t.sample(t)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_random_states_match_reference(n, rng):
    uam = build_uam_model(UamParams.table1(n))
    cfg = UamConfiguration(uam)
    gjm = GeneralizedJacobianMethod(n)
    egjm = ExtendedGeneralizedJacobianMethod(n) if n >= 3 else None
    for _ in range(200):
        q = np.r_[rng.normal(size=2) * 0.1, rng.normal() * 0.2, rng.uniform(-2.5, 2.5, n)]
        cfg.update(q)
        h = rng.normal(size=3) * 0.1
        v = rng.normal(size=2) * 0.05
        target = float(rng.normal() * 0.01)
        for m, row in ((gjm, False), (egjm, True)):
            if m is None:
                continue
            res = m.solve(cfg, h, v, target)
            dq, cond, base, J_G, X, free = reference_solve(cfg, h, v, target, row)
            assert res.status is StepStatus.SOLVED
            np.testing.assert_allclose(res.dq, dq, rtol=0, atol=1e-12 * max(1, np.abs(dq).max()))
            np.testing.assert_allclose(res.base_rate, base, rtol=0, atol=1e-12)
            np.testing.assert_allclose(res.condition, cond, rtol=1e-9)
            np.testing.assert_allclose(m.gj.J_G, J_G, rtol=0, atol=1e-12)
            np.testing.assert_allclose(m.gj.X, X, rtol=0, atol=1e-12)
            np.testing.assert_allclose(m.gj.base_free, free, rtol=0, atol=1e-12)
            f, b = zero_torque_row(cfg, m.gj, target)
            hb = cfg.H_arm[2, :3]
            np.testing.assert_allclose(f, cfg.H_arm[2, 3:] - hb @ X, rtol=0, atol=1e-12)
            np.testing.assert_allclose(b, target - hb @ free, rtol=0, atol=1e-12)


def test_singular_configuration_is_reported():
    # Stretched 3-DOF arm, straight down: the arm Jacobian loses rank.
    uam = build_uam_model(UamParams.table1(3))
    cfg = UamConfiguration(uam).update(np.zeros(6))
    opts = ExactOptions()
    for m in (GeneralizedJacobianMethod(3, opts), ExtendedGeneralizedJacobianMethod(3, opts)):
        res = m.solve(cfg, np.zeros(3), np.array([0.01, 0.0]), 0.0)
        ref = reference_solve(cfg, np.zeros(3), np.array([0.01, 0.0]), 0.0, m.name == "egj")
        assert (ref[0] is None) == (res.status is StepStatus.SINGULAR)


def test_min_norm_fallback_and_fast_agree(rng):
    from uamqp.ik.methods import _min_norm_solve_rows

    for shape in ((2, 2), (2, 3), (2, 5), (3, 3)):
        for _ in range(50):
            A = rng.normal(size=shape)
            b = rng.normal(size=shape[0])
            fast = _min_norm_solve_rows(A.tolist(), b.tolist(), 1e8)
            ref, cond = _min_norm_solve(A, b, 1e8)
            if fast is None:
                continue
            np.testing.assert_allclose(fast[0], ref, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(fast[1], cond, rtol=1e-9)
    # exactly singular: the fast path declines, the SVD classifies
    assert _min_norm_solve_rows([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0], 1e8) is None


def test_generalized_jacobian_arrays_track_updates():
    uam = build_uam_model(UamParams.table1(3))
    cfg = UamConfiguration(uam)
    gj = GeneralizedJacobian(3)
    J_G = gj.J_G
    for q3 in (0.3, 0.9):
        cfg.update(np.array([0.0, 0.0, 0.0, 0.5, -1.2, q3]))
        gj.update(cfg, np.array([0.1, 0.0, 0.01]))
        assert gj.J_G is J_G  # same array, filled in place
        X = np.linalg.solve(cfg.H_b, cfg.H_m)
        np.testing.assert_allclose(gj.J_G, cfg.J_ee[:, 3:] - cfg.J_ee[:, :3] @ X, atol=1e-12)
