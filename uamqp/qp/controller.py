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

Level 1 with n = 3 (two tracking equalities): the feasible set is the line
dq = dq_p + s z (z = J_G0 x J_G1 spans the null space of J_G); an interval test against the
box (widened by _LINE_MARGIN) decides infeasibility exactly, and an infeasible level 1 goes
to level 2 without a solver call (reason recorded, ``info["qp_line_precheck"] = 1``).

The step runs on plain floats (the GeneralizedJacobian's float rows); the preallocated
problem arrays are filled from them with a few slice assignments, constant parts (P when
only W enters it) are written once, and the acceptance checks are float loops.
"""

from __future__ import annotations

import math
import time

import numpy as np

from uamqp.ik.floatops import dot as _dot
from uamqp.ik.generalized_jacobian import GeneralizedJacobian, zero_torque_row_list
from uamqp.ik.methods import IkMethod
from uamqp.ik.result import StepResult, StepStatus
from uamqp.model.params import LinkParams
from uamqp.qp.backends import QpBackend
from uamqp.qp.limits import AccelerationLimit, PositionLimit, VelocityLimit
from uamqp.qp.options import QpOptions
from uamqp.qp.problem import QpProblem

INEQ_TOL = 1e-9  # rad/s (box) and kg m^2/s (bounded row): accepted violation
EQ_TOL = 1e-9  # relative equality residual at levels where the row is an equality
_EQ_FLOOR = 1e-3  # scale floor of the relative test (m/s, kg m^2/s)
_REFINE_MAX = 1e-6  # a residual below this (relative) is refined by a min-norm correction
_LINE_MARGIN = 1e-8  # rad/s: level 1 (n = 3) is called infeasible only past this margin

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
        wv = options.weight_vector(n)
        self.W = np.diag(wv)
        self.w_list = wv.tolist()
        self.position = PositionLimit([lk.q_min_rad for lk in links],
                                      [lk.q_max_rad for lk in links],
                                      options.position_margin_rad, options.position_gain)
        self.velocity = (VelocityLimit([lk.dq_max_rad_s for lk in links])
                         if options.use_velocity_limits else None)
        self.speed = VelocityLimit([lk.dq_max_rad_s for lk in links])  # for the record
        self.acceleration = (AccelerationLimit(options.ddq_max_rad_s2)
                             if options.ddq_max_rad_s2 is not None else None)
        # float copies of the limits (the box is built on floats every step)
        self._plo = self.position.lo.tolist()
        self._phi = self.position.hi.tolist()
        self._qmin = self.position.q_min.tolist()
        self._qmax = self.position.q_max.tolist()
        self._vmax = self.velocity.dq_max.tolist() if self.velocity is not None else None
        self._smax = self.speed.dq_max.tolist()
        self._kpos = self.position.gain / self.dt
        mode = options.torque_mode
        dims = {0: (2 + (mode == "hard"), int(mode == "bounded"))}
        if mode in ("hard", "bounded"):
            dims[1] = (2, 0)
        dims[2] = (0, 0)
        self.problems = {lv: QpProblem.zeros(n, me, mi) for lv, (me, mi) in dims.items()}
        self.backends: dict[int, QpBackend] = {lv: backend(p, options.max_iter)
                                               for lv, p in self.problems.items()}
        w_tau = {"hard": options.fallback_torque_weight,
                 "bounded": options.fallback_torque_weight,
                 "soft": options.torque_weight, "off": 0.0}[mode]
        # objective terms per level: (which rows, weight); "J" = tracking, "f" = torque
        self._terms = {0: [("f", options.torque_weight)] if mode == "soft" else [],
                       1: [("f", options.fallback_torque_weight)],
                       2: [("J", options.tracking_slack_weight), ("f", w_tau)]}
        self._terms = {lv: [(k, w) for k, w in t if w != 0.0] for lv, t in self._terms.items()}
        # constant objective (only W): written once, with its scale
        self._wscale = max(1.0, max(self.w_list))
        wdiag = [0.0] * (n * n)
        for i in range(n):
            wdiag[i * n + i] = self.w_list[i]
        self._wflat = wdiag
        for lv, p in self.problems.items():
            if not self._terms[lv]:
                p.set_objective([x / self._wscale for x in wdiag] if self._wscale > 1.0
                                else wdiag, [0.0] * n)
        self.gj = GeneralizedJacobian(n)
        self.lower = np.zeros(n)
        self.upper = np.zeros(n)
        self.dq_prev = np.zeros(n)
        self._dq_prev = [0.0] * n
        self.q_rest: np.ndarray | None = None
        self._q_rest: list[float] | None = None
        self.c0 = np.zeros(n)
        self.last_reasons: list[str] = []
        # level 0 has a single feasible point when its equalities are as many as unknowns
        self.square = self.problems[0].m_eq == n and self.problems[0].m_in == 0
        self.line_check = n == 3 and 1 in self.problems

    @property
    def options(self) -> dict:
        """The validated options plus the backend's settings and tolerances (for reports)."""
        import dataclasses

        be = self.backends[0]
        return {**dataclasses.asdict(self.opts), "backend": type(be).__name__,
                "backend_settings": dict(be.settings), "max_iter": be.max_iter}

    def reset(self) -> None:
        self.dq_prev[:] = 0.0  # every run starts at rest
        self._dq_prev = [0.0] * self.n
        self.q_rest = (None if self.opts.rest_q_rad is None
                       else np.array(self.opts.rest_q_rad, dtype=float))
        self._q_rest = None if self.q_rest is None else self.q_rest.tolist()
        for be in self.backends.values():
            be.reset()

    def commit(self, dq: np.ndarray) -> None:
        self.dq_prev[:] = dq
        self._dq_prev = self.dq_prev.tolist()

    # -- assembly --------------------------------------------------------------------------

    def _bounds(self, q: list[float]) -> tuple[list[float], list[float], int]:
        """:func:`uamqp.qp.limits.combine_bounds` on floats (same operations, same order)."""
        k = self._kpos
        lo = [(a - qj) * k for a, qj in zip(self._plo, q)]
        hi = [(a - qj) * k for a, qj in zip(self._phi, q)]
        vm = self._vmax
        n = self.n
        for j in range(n):
            lj, hj = lo[j], hi[j]
            if vm is not None:  # min/max of combine_bounds, as comparisons
                v = vm[j]
                if hj > v:
                    hj = v
                if lj < -v:
                    lj = -v
                if hj < -v:
                    hj = -v
                if lj > v:
                    lj = v
            if lj > hj:
                lj = hj
            lo[j] = lj
            hi[j] = hj
        dropped = 0
        acc = self.acceleration
        if acc is not None:
            a2 = 2.0 * acc.ddq_max
            d = acc.ddq_max * self.dt
            for j in range(n):
                qj = q[j]
                hj = min(hi[j], math.sqrt(a2 * max(self._phi[j] - qj, 0.0)))
                lj = max(lo[j], -math.sqrt(a2 * max(qj - self._plo[j], 0.0)))
                lj = min(lj, hj)
                pj = self._dq_prev[j]
                la, ha = max(lj, pj - d), min(hj, pj + d)
                if la <= ha:
                    lj, hj = la, ha
                else:
                    dropped += 1
                lo[j], hi[j] = lj, hj
        return lo, hi, dropped

    def _objective(self, level: int, rows: dict, c0: list[float]) -> None:
        """P = W + sum 2 w a^T a and c = c0 - sum 2 w a^T b over the level's penalty terms
        (add_least_squares on floats), scaled by max diag(P) when it exceeds 1."""
        terms = self._terms[level]
        p = self.problems[level]
        n = self.n
        if not terms:
            s = self._wscale
            p.set_objective(None, [x / s for x in c0] if s > 1.0 else c0)
            return
        P = self._wflat[:]
        c = c0[:]
        for key, w in terms:
            s2 = 2.0 * w
            for a, rhs in rows[key]:
                for i in range(n):
                    ai = s2 * a[i]
                    o = i * n
                    for j in range(n):
                        P[o + j] += ai * a[j]
                    c[i] -= ai * rhs
        scale = max(P[i * n + i] for i in range(n))
        if scale > 1.0:  # same minimiser, better-scaled numbers for the iterative solvers
            P = [x / scale for x in P]
            c = [x / scale for x in c]
        p.set_objective(P, c)

    # -- checks ----------------------------------------------------------------------------

    @staticmethod
    def _accept(x: list[float], eq: list[tuple[list[float], float]],
                ineq: list[tuple[list[float], float, float]], lower: list[float],
                upper: list[float]) -> tuple[list[float] | None, str]:
        """``x`` if it is finite and keeps the level's constraints (refined by one min-norm
        correction of the equalities when the residual is small), else None; plain floats."""
        if not math.isfinite(sum(x)) and any(not math.isfinite(v) for v in x):
            return None, "not finite"
        if eq:
            res = []
            scales = []
            rel = 0.0
            for a, rhs in eq:
                r = -rhs
                sc = abs(rhs)
                for ai, xi in zip(a, x):
                    t = ai * xi
                    r += t
                    sc += abs(t)  # |a_i| |x_i|
                if sc < _EQ_FLOOR:
                    sc = _EQ_FLOOR
                res.append(r)
                scales.append(sc)
                t = abs(r) / sc
                if t > rel:
                    rel = t
            if rel > EQ_TOL:
                if rel > _REFINE_MAX:
                    return None, f"equality residual {rel:.2e}"
                A = np.array([a for a, _ in eq])
                xa = np.array(x) - A.T @ np.linalg.solve(A @ A.T, np.array(res))
                x = xa.tolist()
                for (a, rhs), sc in zip(eq, scales):
                    if abs(_dot(a, x) - rhs) / sc > EQ_TOL:
                        return None, "equality residual after refinement"
        viol = 0.0
        for xj, lj, hj in zip(x, lower, upper):
            if xj - hj > viol:
                viol = xj - hj
            if lj - xj > viol:
                viol = lj - xj
        for a, lo, hi in ineq:
            r = _dot(a, x)
            viol = max(viol, r - hi, lo - r)
        if viol > INEQ_TOL:
            return None, f"inequality violated by {viol:.2e}"
        return x, "ok"

    @staticmethod
    def _solve3(A: list[list[float]], b: list[float]) -> list[float] | None:
        """A^-1 b for 3 x 3 by cofactors (None if singular)."""
        (a, bb, c), (d, e, f), (g, h, i) = A
        C00, C01, C02 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * C00 + bb * C01 + c * C02
        if not (det != 0.0 and math.isfinite(det)):
            return None
        r = 1.0 / det
        b0, b1, b2 = b
        return [(C00 * b0 + (c * h - bb * i) * b1 + (bb * f - c * e) * b2) * r,
                (C01 * b0 + (a * i - c * g) * b1 + (c * d - a * f) * b2) * r,
                (C02 * b0 + (bb * g - a * h) * b1 + (a * e - bb * d) * b2) * r]

    @staticmethod
    def _line_infeasible(G0, G1, r0, r1, lower, upper) -> str:
        """n = 3: '' if the line {J_G dq = r} may meet the box (or J_G is degenerate),
        else why not. z = G0 x G1 spans the null space; dq_p = (r0 (G1 x z) + r1 (z x G0))
        / |z|^2 is the min-norm point on the line."""
        a0, a1, a2 = G0
        c0, c1, c2 = G1
        z0, z1, z2 = a1 * c2 - a2 * c1, a2 * c0 - a0 * c2, a0 * c1 - a1 * c0
        zz = z0 * z0 + z1 * z1 + z2 * z2
        scale = (a0 * a0 + a1 * a1 + a2 * a2) * (c0 * c0 + c1 * c1 + c2 * c2)
        if not (zz > 1e-12 * scale and math.isfinite(zz)):
            return ""
        u0, u1, u2 = c1 * z2 - c2 * z1, c2 * z0 - c0 * z2, c0 * z1 - c1 * z0  # G1 x z
        v0, v1, v2 = z1 * a2 - z2 * a1, z2 * a0 - z0 * a2, z0 * a1 - z1 * a0  # z x G0
        p = [(r0 * u0 + r1 * v0) / zz, (r0 * u1 + r1 * v1) / zz, (r0 * u2 + r1 * v2) / zz]
        zn = math.sqrt(zz)
        z = [z0 / zn, z1 / zn, z2 / zn]
        s_lo, s_hi = -math.inf, math.inf
        for pj, zj, lj, hj in zip(p, z, lower, upper):
            lj -= _LINE_MARGIN
            hj += _LINE_MARGIN
            if abs(zj) < 1e-12:
                if pj < lj or pj > hj:
                    return f"joint rate fixed at {pj:.3e} outside [{lj:.3e}, {hj:.3e}]"
                continue
            t1, t2 = (lj - pj) / zj, (hj - pj) / zj
            if t1 > t2:
                t1, t2 = t2, t1
            s_lo = max(s_lo, t1)
            s_hi = min(s_hi, t2)
        if s_lo > s_hi:
            return f"the tracking line misses the box (interval gap {s_lo - s_hi:.2e} rad/s)"
        return ""

    # -- the step --------------------------------------------------------------------------

    def solve(self, cfg, momentum, v_des, arm_momentum_target):
        t0 = time.perf_counter()
        o = self.opts
        n = self.n
        q = cfg.q.tolist()[3:]
        gj = self.gj.update(cfg, momentum)
        G0, G1 = gj.J_G_rows
        d0, d1 = gj.drift_list
        v0, v1 = v_des.tolist()
        r0, r1 = v0 - d0, v1 - d1
        f, b = zero_torque_row_list(cfg, gj, arm_momentum_target)
        lower, upper, dropped = self._bounds(q)
        if o.posture_gain_per_s > 0:
            if self._q_rest is None:
                self._q_rest = q[:]
                self.q_rest = np.array(q)
            k = o.posture_gain_per_s
            # 1/2 (dq - dq0)^T W (dq - dq0), dq0 = -k (q - q_rest): c0 = W (-dq0)
            c0 = [w * -(-k * (qj - qr)) for w, qj, qr in zip(self.w_list, q, self._q_rest)]
        else:
            c0 = [0.0] * n
        rows = {"J": ((G0, r0), (G1, r1)), "f": ((f, b),)}
        mode = o.torque_mode
        build = time.perf_counter() - t0
        solve_t = 0.0
        reasons: list[str] = []
        xl = None
        x_arr = None
        level_used = -1
        precheck = 0.0  # 1: square level 0 skipped as infeasible, 2: accepted directly
        line = 0.0  # 1: level 1 skipped as infeasible (n = 3 line test)
        for level, p in self.problems.items():
            t1 = time.perf_counter()
            self._objective(level, rows, c0)
            ineq: list = []
            if level == 0:
                if mode == "hard":
                    eq = [(G0, r0), (G1, r1), (f, b)]
                    p.set_rows(G0 + G1 + f, upper + [r0, r1, b], lower + [r0, r1, b])
                elif mode == "bounded":
                    dd = o.tau_max_Nm * self.dt
                    eq = [(G0, r0), (G1, r1)]
                    ineq = [(f, b - dd, b + dd)]
                    p.set_rows(G0 + G1 + f, upper + [r0, r1, b + dd], lower + [r0, r1, b - dd])
                else:
                    eq = [(G0, r0), (G1, r1)]
                    p.set_rows(G0 + G1, upper + [r0, r1], lower + [r0, r1])
            elif level == 1:
                eq = [(G0, r0), (G1, r1)]
                p.set_rows(G0 + G1, upper + [r0, r1], lower + [r0, r1])
            else:
                eq = []
                p.set_rows([], upper, lower)
            t2 = time.perf_counter()
            build += t2 - t1
            if level == 0 and self.square:
                x0 = self._solve3([G0, G1, f], [r0, r1, b])
                why0 = "singular"
                if x0 is not None:
                    x0, why0 = self._accept(x0, eq, ineq, lower, upper)
                if x0 is None and why0.startswith("inequality"):
                    solve_t += time.perf_counter() - t2
                    reasons.append(f"level 0: infeasible (square pre-check: the only "
                                   f"feasible point {why0.split(' ', 1)[1]})")
                    precheck = 1.0
                    continue
                if x0 is not None and o.square_fast_path:
                    solve_t += time.perf_counter() - t2
                    xl, level_used, precheck = x0, 0, 2.0
                    break
                # feasible without the fast path, or singular/inexact: the solver decides
                # (the pre-check's time stays in solve_time_s)
            if level == 1 and self.line_check:
                why1 = self._line_infeasible(G0, G1, r0, r1, lower, upper)
                if why1:
                    solve_t += time.perf_counter() - t2
                    reasons.append(f"level 1: infeasible (line pre-check: {why1})")
                    line = 1.0
                    continue
            x, why = self.backends[level].solve()
            if x is None:
                solve_t += time.perf_counter() - t2
                reasons.append(f"level {level}: {why}")
                continue
            x_arr = np.asarray(x, dtype=float)
            if x_arr.shape != (n,):
                solve_t += time.perf_counter() - t2
                reasons.append(f"level {level}: not finite")
                x_arr = None
                continue
            x1 = x_arr.tolist()
            xl, why2 = self._accept(x1, eq, ineq, lower, upper)
            solve_t += time.perf_counter() - t2
            if xl is not None:
                if xl is not x1:
                    x_arr = None  # refined
                level_used = level
                break
            x_arr = None
            reasons.append(f"level {level}: {why2}")
        info: dict[str, float] = {"qp_level": float(level_used),
                                  "acceleration_limits_dropped": float(dropped),
                                  "qp_square_precheck": precheck,
                                  "qp_line_precheck": line}
        self.last_reasons = reasons
        if xl is None:
            return StepResult(dq=np.zeros(n), base_rate=np.full(3, np.nan),
                              status=StepStatus.FAILED, build_time_s=build,
                              solve_time_s=solve_t, info=info)
        dq = x_arr if x_arr is not None else np.array(xl)
        dt = self.dt
        viol = 0.0
        for qj, xj, lo, hi, sm in zip(q, xl, self._qmin, self._qmax, self._smax):
            qn = qj + xj * dt
            viol = max(viol, qn - hi, lo - qn, abs(xj) - sm)
        torque_res = abs(_dot(f, xl) - b)  # recorded even with torque_mode off
        return StepResult(dq=dq, base_rate=gj.base_rate_list(xl), status=LEVEL_STATUS[level_used],
                          tracking_residual=math.hypot(_dot(G0, xl) - r0, _dot(G1, xl) - r1),
                          torque_residual=torque_res, limit_violation=viol,
                          build_time_s=build, solve_time_s=solve_t, info=info)
