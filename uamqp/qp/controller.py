"""The planar QP step behind the IkMethod interface (docs/qp.md).

One strictly convex QP per step (:class:`~uamqp.qp.formulation.StepQp`): tracking
J_G dq = v_e - drift (Eqs. 25-26) and the zero-torque row f dq = b (Eq. 34) as exact-penalty
rows (``torque_mode`` hard / soft / bounded / off), joint limits as the viable box of
:mod:`uamqp.qp.viability`, the posture term dq_0 = -k (q - q_rest) (Eq. 7). The status is
read from the answer: ``optimal`` (every row holds), ``torque_relaxed``,
``tracking_relaxed``; ``failed`` when no backend gives a checked answer or the state is not
viable.

The rows are read from the GeneralizedJacobian's float rows (the planar fast path); the
QP itself is the one shared with :class:`uamqp.core.qp.CoreQpMethod`.
"""

from __future__ import annotations

import math
import time

import numpy as np

from uamqp.ik.generalized_jacobian import GeneralizedJacobian, zero_torque_row_list
from uamqp.ik.methods import IkMethod
from uamqp.ik.result import StepResult, StepStatus
from uamqp.model.params import LinkParams
from uamqp.qp.formulation import StepQp, backend_chain, step_rows, torque_axes_on
from uamqp.qp.options import QpOptions
from uamqp.qp.viability import ViabilityBounds


class QpMethod(IkMethod):
    """Joint velocities from one QP per step (docs/qp.md).

    Args:
        n_joints: arm DOF n.
        dt_s: control step, s.
        links: the arm's LinkParams (q_min, q_max, rad; dq_max, rad/s).
        options: validated :class:`QpOptions` (the planar torque axis is ``pitch``).
        backend: a factory ``(problem, max_iter) -> QpBackend``.
        name: the registry name (``qp-proxqp`` ...).
        fallback: try an exact dense backend when the first answer fails its check.
    """

    def __init__(self, n_joints: int, dt_s: float, links: tuple[LinkParams, ...],
                 options: QpOptions, backend, name: str, fallback: bool = True) -> None:
        super().__init__(n_joints)
        n = n_joints
        self.name, self.dt, self.opts = name, float(dt_s), options
        self.uses_torque_row = bool(torque_axes_on(options, ("pitch",)))
        dq_max = [lk.dq_max_rad_s if options.use_velocity_limits else math.inf for lk in links]
        self.limits = ViabilityBounds(
            [lk.q_min_rad for lk in links], [lk.q_max_rad for lk in links], dq_max, self.dt,
            margin=options.position_margin_rad, gain=options.position_gain,
            ddq_max=options.ddq_max_rad_s2,
            names=tuple(f"links[{i}]" for i in range(n)))
        self._smax = [lk.dq_max_rad_s for lk in links]
        self._qmin = [lk.q_min_rad for lk in links]
        self._qmax = [lk.q_max_rad for lk in links]
        self.W = np.diag(options.weight_vector(n))
        self.w = options.weight_vector(n)
        rows = step_rows(options, 2, ("pitch",) if self.uses_torque_row else (), self.dt)
        self.qp = StepQp(n, rows, self.w, backend_chain(backend, fallback), options.max_iter,
                         options.slack_regularization, options.kkt_shortcut)
        self.m = len(rows)
        self.A = np.zeros((self.m, n))
        self.r = np.zeros(self.m)
        self.lower, self.upper = np.zeros(n), np.zeros(n)
        self.c = np.zeros(n)
        self.gj = GeneralizedJacobian(n)
        self._dq_prev = [0.0] * n
        self.dq_prev = np.zeros(n)
        self._q_rest: list[float] | None = None
        self.last_reasons: list[str] = []

    @property
    def backends(self):
        return {0: self.qp.backends[0]}

    @property
    def options(self) -> dict:
        """The validated options plus the backend's settings and tolerances (for reports)."""
        import dataclasses

        be = self.qp.backends[0]
        return {**dataclasses.asdict(self.opts), "backend": type(be).__name__,
                "backend_settings": dict(be.settings), "max_iter": be.max_iter}

    def reset(self) -> None:
        self._dq_prev = [0.0] * self.n  # every run starts at rest
        self.dq_prev[:] = 0.0
        self._q_rest = None if self.opts.rest_q_rad is None else list(self.opts.rest_q_rad)
        self.qp.reset()

    def commit(self, dq: np.ndarray) -> None:
        self.dq_prev[:] = dq
        self._dq_prev = self.dq_prev.tolist()

    def _posture(self, q: list[float]) -> np.ndarray | None:
        """c = -W dq_0 with dq_0 = -k (q - q_rest) (Eq. 7), or None without a posture term."""
        k = self.opts.posture_gain_per_s
        if not k > 0:
            return None
        if self._q_rest is None:
            self._q_rest = q[:]
        np.subtract(q, self._q_rest, out=self.c)
        self.c *= k * self.w  # -W (-k (q - q_rest))
        return self.c

    def solve(self, cfg, momentum, v_des, arm_momentum_target):
        t0 = time.perf_counter()
        q = cfg.q.tolist()[3:]
        gj = self.gj.update(cfg, momentum)
        G0, G1 = gj.J_G_rows
        d0, d1 = gj.drift_list
        v0, v1 = v_des.tolist()
        f, b = zero_torque_row_list(cfg, gj, arm_momentum_target)
        A, r = self.A, self.r
        if self.m == 3:
            A[:] = (G0, G1, f)
            r[:] = (v0 - d0, v1 - d1, b)  # Eqs. 25-26; Eq. 34, corrected
        else:
            A[:] = (G0, G1)
            r[:] = (v0 - d0, v1 - d1)
        viable, why = self.limits.box(q, self._dq_prev, self.lower, self.upper)
        c = self._posture(q)
        build = time.perf_counter() - t0
        if not viable:
            return self._failed(why, build, 0.0)
        ans = self.qp.solve(A, r, self.lower, self.upper, c)
        self.last_reasons = [ans.reason] if ans.reason else []
        if ans.dq is None:
            return self._failed(ans.reason, build, ans.solve_time_s)
        dq = ans.dq
        xl = dq.tolist()
        res = ans.residual.tolist()
        # kg m^2/s, recorded even when the torque row is off
        tau = res[2] if self.m == 3 else sum(fj * xj for fj, xj in zip(f, xl)) - b
        viol, dt = 0.0, self.dt
        for qj, xj, lo, hi, sm in zip(q, xl, self._qmin, self._qmax, self._smax):
            qn = qj + xj * dt
            viol = max(viol, qn - hi, lo - qn, abs(xj) - sm)
        info = {"qp_fallback": float(ans.backend not in (self.qp.backends[0].name, "kkt")),
                "qp_shortcut": float(ans.shortcut), "torque_pitch": tau}
        return StepResult(dq=dq, base_rate=gj.base_rate_list(xl), status=ans.status,
                          tracking_residual=math.hypot(res[0], res[1]),
                          torque_residual=abs(tau), limit_violation=viol, build_time_s=build,
                          solve_time_s=ans.solve_time_s, info=info)

    def _failed(self, why: str, build: float, solve: float) -> StepResult:
        self.last_reasons = [why]
        return StepResult(dq=np.zeros(self.n), base_rate=np.full(3, np.nan),
                          status=StepStatus.FAILED, build_time_s=build, solve_time_s=solve,
                          reason=why)
