"""The QP step behind the IkMethod interface, with its deterministic fallback ladder.

Levels (docs/qp.md), tried in order until one gives a checked answer:

0. as posed (status ``optimal``): tracking J_G dq = v_e - drift (Eqs. 25-26) as an equality,
   the torque row (Eq. 34) ``hard`` (equality), ``soft`` (penalty ``torque_weight``),
   ``bounded`` (|f dq - b| <= tau_max dt) or ``off``; joint limits as a box.
1. ``torque_relaxed`` (hard and bounded modes only): the torque row becomes a penalty of
   weight ``fallback_torque_weight``; tracking stays an equality.
2. ``tracking_relaxed``: the tracking rows get a slack of weight ``tracking_slack_weight``
   (eliminated: the penalty ``w_s |J_G dq - r|^2``), the torque row stays a penalty.
   With a non-empty box this QP is always feasible.

An answer is accepted only if it is finite, keeps the box (and the bounded row) to 1e-9
rad/s, and keeps the level's equalities to 1e-9 relative; otherwise the next level is tried
and after level 2 the step is ``failed``.

Square level 0 (hard mode, n = 3: 2 tracking rows + the torque row = n unknowns): the
feasible set is the single point A^-1 b (the EGJ step). It is computed first; if it leaves
the box by more than INEQ_TOL, level 0 is infeasible and the solver is not called (reason
recorded); if it is inside, it is the optimum, accepted directly when ``square_fast_path``
is set, else the backend solves level 0 as usual.
"""

from __future__ import annotations

import time

import numpy as np

from uamqp.ik.generalized_jacobian import GeneralizedJacobian
from uamqp.ik.methods import IkMethod
from uamqp.ik.result import StepResult, StepStatus
from uamqp.model.params import LinkParams
from uamqp.qp.backends import QpBackend
from uamqp.qp.limits import AccelerationLimit, PositionLimit, VelocityLimit, combine_bounds
from uamqp.qp.options import QpOptions
from uamqp.qp.problem import QpProblem
from uamqp.qp.tasks import add_least_squares, posture_rate, reaction_torque_row, tracking_rows

INEQ_TOL = 1e-9  # rad/s (box) and kg m^2/s (bounded row): accepted violation
EQ_TOL = 1e-9  # relative equality residual at levels where the row is an equality
_EQ_FLOOR = 1e-3  # scale floor of the relative test (m/s, kg m^2/s)
_REFINE_MAX = 1e-6  # a residual below this (relative) is refined by a min-norm correction

LEVEL_STATUS = {0: StepStatus.OPTIMAL, 1: StepStatus.TORQUE_RELAXED,
                2: StepStatus.TRACKING_RELAXED}


class QpMethod(IkMethod):
    """Joint velocities from one QP per step (docs/qp.md).

    Args:
        n_joints: arm DOF n.
        dt_s: control step, s (the position limit and the bounded torque row use it).
        links: the arm's LinkParams (joint limits q_min, q_max, rad; dq_max, rad/s).
        options: validated :class:`QpOptions`.
        backend: a class taking ``(problem, max_iter)`` or a callable building a
            :class:`QpBackend` for one :class:`QpProblem`.
        name: the registry name (``qp-proxqp`` ...).
    """

    def __init__(self, n_joints: int, dt_s: float, links: tuple[LinkParams, ...],
                 options: QpOptions, backend, name: str) -> None:
        super().__init__(n_joints)
        n = n_joints
        self.name = name
        self.dt = float(dt_s)
        self.opts = options
        self.uses_torque_row = options.torque_mode != "off"
        self.W = np.diag(options.weight_vector(n))
        self.position = PositionLimit([lk.q_min_rad for lk in links],
                                      [lk.q_max_rad for lk in links],
                                      options.position_margin_rad, options.position_gain)
        self.velocity = (VelocityLimit([lk.dq_max_rad_s for lk in links])
                         if options.use_velocity_limits else None)
        self.speed = VelocityLimit([lk.dq_max_rad_s for lk in links])  # for the record
        self.acceleration = (AccelerationLimit(options.ddq_max_rad_s2)
                             if options.ddq_max_rad_s2 is not None else None)
        mode = options.torque_mode
        dims = {0: (2 + (mode == "hard"), int(mode == "bounded"))}
        if mode in ("hard", "bounded"):
            dims[1] = (2, 0)
        dims[2] = (0, 0)
        self.problems = {lv: QpProblem.zeros(n, me, mi) for lv, (me, mi) in dims.items()}
        self.backends: dict[int, QpBackend] = {lv: backend(p, options.max_iter)
                                               for lv, p in self.problems.items()}
        self.gj = GeneralizedJacobian(n)
        self.lower = np.zeros(n)
        self.upper = np.zeros(n)
        self.dq_prev = np.zeros(n)
        self.q_rest: np.ndarray | None = None
        self.c0 = np.zeros(n)
        # level 0 has a single feasible point when its equalities are as many as unknowns
        self.square = self.problems[0].m_eq == n and self.problems[0].m_in == 0

    def reset(self) -> None:
        self.dq_prev[:] = 0.0  # every run starts at rest
        self.q_rest = (None if self.opts.rest_q_rad is None
                       else np.array(self.opts.rest_q_rad, dtype=float))
        for be in self.backends.values():
            be.reset()

    def commit(self, dq: np.ndarray) -> None:
        self.dq_prev[:] = dq

    # -- assembly --------------------------------------------------------------------------

    def _fill(self, level: int, J: np.ndarray, r: np.ndarray, f: np.ndarray, b: float) -> None:
        """Fill level ``level``'s problem in place (objective, rows, box)."""
        o = self.opts
        p = self.problems[level]
        p.P[:] = self.W
        p.c[:] = self.c0
        p.lower[:] = self.lower
        p.upper[:] = self.upper
        mode = o.torque_mode
        if level == 0:
            p.A[:2] = J
            p.b[:2] = r
            if mode == "hard":
                p.A[2] = f
                p.b[2] = b
            elif mode == "soft":
                add_least_squares(p.P, p.c, f, b, o.torque_weight)
            elif mode == "bounded":
                d = o.tau_max_Nm * self.dt
                p.C[0] = f
                p.l[0] = b - d
                p.u[0] = b + d
        elif level == 1:
            p.A[:] = J
            p.b[:] = r
            add_least_squares(p.P, p.c, f, b, o.fallback_torque_weight)
        else:
            add_least_squares(p.P, p.c, J, r, o.tracking_slack_weight)
            w_tau = {"hard": o.fallback_torque_weight, "bounded": o.fallback_torque_weight,
                     "soft": o.torque_weight, "off": 0.0}[mode]
            add_least_squares(p.P, p.c, f, b, w_tau)
        scale = float(np.max(np.diag(p.P)))
        if scale > 1.0:  # same minimiser, better-scaled numbers for the iterative solvers
            p.P /= scale
            p.c /= scale

    # -- checks ----------------------------------------------------------------------------

    def _accept(self, p: QpProblem, x: np.ndarray | None) -> tuple[np.ndarray | None, str]:
        """The answer if it is finite and keeps the level's constraints (refined by one
        min-norm correction of the equalities when the residual is small), else None."""
        if x is None:
            return None, "no solution"
        if x.shape != (p.n,) or not np.isfinite(x).all():
            return None, "not finite"
        if p.m_eq:
            res = p.equality_residual(x)
            scale = np.maximum(np.abs(p.b) + np.abs(p.A) @ np.abs(x), _EQ_FLOOR)
            rel = float(np.max(np.abs(res) / scale))
            if rel > EQ_TOL:
                if rel > _REFINE_MAX:
                    return None, f"equality residual {rel:.2e}"
                x = x - p.A.T @ np.linalg.solve(p.A @ p.A.T, res)
                res = p.equality_residual(x)
                if float(np.max(np.abs(res) / scale)) > EQ_TOL:
                    return None, "equality residual after refinement"
        viol = p.inequality_violation(x)
        if viol > INEQ_TOL:
            return None, f"inequality violated by {viol:.2e}"
        return x, "ok"

    def _square_point(self) -> tuple[np.ndarray | None, str]:
        """Level 0's only feasible point A^-1 b (square case), checked like a solver answer;
        (None, reason) if A is singular, the point inexact or outside the box."""
        p = self.problems[0]
        try:
            x = np.linalg.solve(p.A, p.b)
        except np.linalg.LinAlgError:
            return None, "singular"
        return self._accept(p, x)

    # -- the step --------------------------------------------------------------------------

    def solve(self, cfg, momentum, v_des, arm_momentum_target):
        t0 = time.perf_counter()
        o = self.opts
        n = self.n
        q_arm = cfg.q[3:]
        gj = self.gj.update(cfg, momentum)
        J, r = tracking_rows(gj, v_des)
        f, b = reaction_torque_row(cfg, gj, arm_momentum_target)
        dropped = combine_bounds(q_arm, self.dt, self.position, self.velocity,
                                 self.acceleration, self.dq_prev, self.lower, self.upper)
        if o.posture_gain_per_s > 0:
            if self.q_rest is None:
                self.q_rest = q_arm.copy()
            dq0 = posture_rate(q_arm, self.q_rest, o.posture_gain_per_s)
            np.matmul(self.W, -dq0, out=self.c0)  # 1/2 (dq - dq0)^T W (dq - dq0)
        else:
            self.c0[:] = 0.0
        build = time.perf_counter() - t0
        solve_t = 0.0
        reasons: list[str] = []
        dq = None
        level_used = -1
        precheck = 0.0  # 1: square level 0 skipped as infeasible, 2: accepted directly
        for level in self.problems:
            t1 = time.perf_counter()
            self._fill(level, J, r, f, b)
            t2 = time.perf_counter()
            build += t2 - t1
            if level == 0 and self.square:
                x0, why0 = self._square_point()
                if x0 is None and why0.startswith("inequality"):
                    solve_t += time.perf_counter() - t2
                    reasons.append(f"level 0: infeasible (square pre-check: the only "
                                   f"feasible point {why0.split(' ', 1)[1]})")
                    precheck = 1.0
                    continue
                if x0 is not None and o.square_fast_path:
                    solve_t += time.perf_counter() - t2
                    dq, level_used, precheck = x0, 0, 2.0
                    break
                # feasible without the fast path, or singular/inexact: the solver decides
                # (the pre-check's time stays in solve_time_s)
            x, why = self.backends[level].solve()
            t3 = time.perf_counter()
            solve_t += t3 - t2
            dq, why2 = self._accept(self.problems[level], x)
            if dq is not None:
                level_used = level
                break
            reasons.append(f"level {level}: {why if x is None else why2}")
        info: dict[str, float] = {"qp_level": float(level_used),
                                  "acceleration_limits_dropped": float(dropped),
                                  "qp_square_precheck": precheck}
        if dq is None:
            res = StepResult(dq=np.zeros(n), base_rate=np.full(3, np.nan),
                             status=StepStatus.FAILED, build_time_s=build,
                             solve_time_s=solve_t, info=info)
            self.last_reasons = reasons
            return res
        self.last_reasons = reasons
        q_next = q_arm + dq * self.dt
        violation = max(self.position.violation(q_next), self.speed.violation(dq))
        torque_res = abs(float(f @ dq) - b)  # recorded even with torque_mode off
        return StepResult(dq=dq, base_rate=gj.base_rate(dq), status=LEVEL_STATUS[level_used],
                          tracking_residual=float(np.linalg.norm(J @ dq - r)),
                          torque_residual=torque_res, limit_violation=violation,
                          build_time_s=build, solve_time_s=solve_t, info=info)
