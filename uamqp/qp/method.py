"""The QP whole-body step of the spatial core, over any RobotModel and task (docs/qp.md).

Per step, from :class:`~uamqp.core.rows.CoreRows` at the state:

    tracking   J* dq = v_task - drift                     exact penalty w_track   (Eqs. 25-26)
    torque     f_a dq = b_a per UAV body axis a           hard / soft / bounded / off (Eq. 34)
    limits     the viable box of uamqp.qp.viability (position, velocity, acceleration)
    actuator   |a_i dq - c_i| <= beta_i, N m: joint effort and reaction-torque rate
               (uamqp.qp.actuators, from the options), bounded rows with an exact-penalty
               slack weighted above tracking (feasible by construction, docs/actuators.md)
    rows       G dq <= h of the caller's limit objects (hard, like the box): collision
               dampers (uamqp.qp.collision)
    objective  1/2 (dq - dq_0)^T W (dq - dq_0),  dq_0 = -k (q - q_rest)             (Eqs. 5, 7)

solved by :class:`~uamqp.qp.formulation.StepQp`.
The base rate follows from ``rows.base_rate(dq)`` (Eqs. 23-24). Every installed backend is
registered as ``qp-<backend>`` in :mod:`uamqp.methods`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import numpy as np

from uamqp import kernel
from uamqp.core.methods import IkMethod, row_residuals
from uamqp.core.result import RATE_TOLERANCE, StepResult, StepStatus
from uamqp.core.rows import CoreRows, RowBuilder
from uamqp.core.tasks import TaskSpec
from uamqp.qp.actuators import JointTorqueLimit, StaticTorqueLimit, TorqueRateLimit
from uamqp.qp.formulation import (
    FALLBACK,
    SHORTCUT,
    STATUS_TOL,
    StepQp,
    actuator_rows,
    backend_chain,
    step_rows,
    torque_axes_on,
)
from uamqp.qp.options import QpOptions
from uamqp.qp.viability import ViabilityBounds
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState

_STATUS_OF = {s.value: s for s in StepStatus}  # a status value -> the member (no Enum call)


class QpMethod(IkMethod):
    """Arm rates from one QP per step (module docstring).

    Args:
        robot, task, dt_s: as every core method; options: validated :class:`QpOptions`
            (per-axis torque modes over ``task.zero_torque_axes``); backend: a factory
            ``(problem, max_iter) -> QpBackend``; name: the registry name.
        row_limits: more limit objects (e.g. :class:`~uamqp.qp.collision.CollisionLimit`),
            each with ``compute_qp_inequalities(state, rows, dt, torque_rhs=None)``
            returning ``(G, h)`` or None, ``reset()`` and ``commit(dq)`` (hard rows); the
            options add the actuator limits (soft rows, :attr:`band_limits`).
    """

    uses_torque_rows = True
    option_keys = frozenset(f.name for f in fields(QpOptions))

    def __init__(self, robot: RobotModel, task: TaskSpec, dt_s: float, options: QpOptions,
                 backend, name: str, fallback: bool = True, row_limits=()) -> None:
        super().__init__(robot, task, dt_s)
        n = self.n
        self.name, self.options = name, options
        dq_max = robot.dq_max if options.use_velocity_limits else np.full(n, math.inf)
        self.limits = ViabilityBounds(robot.q_min, robot.q_max, dq_max, self.dt_s,
                                      margin=options.position_margin_rad,
                                      gain=options.position_gain,
                                      ddq_max=options.ddq_max_rad_s2, names=robot.arm_names)
        axes = torque_axes_on(options, task.zero_torque_axes)
        self.sel = np.concatenate([np.arange(task.n_ee), task.n_ee + np.array(
            [task.zero_torque_axes.index(a) for a in axes], dtype=int)])
        self._all_rows = len(axes) == task.n_torque
        self.w = options.weight_vector(n)
        rows = step_rows(options, task.n_ee, axes, self.dt_s)
        self.band_limits = self._actuator_limits(options)
        self._n_task_rows = len(rows)
        self._act_beta = [lim.band_half_width_Nm(self.dt_s) for lim in self.band_limits]
        self._act_beta_all = np.concatenate([np.zeros(0)] + self._act_beta)
        self._act_row_of = [(lim, i) for lim, beta in zip(self.band_limits, self._act_beta)
                            for i in range(beta.size)]  # actuator row -> (limit, its row)
        rows += actuator_rows(options, self._act_beta_all)
        self.qp = StepQp(n, rows, self.w, backend_chain(backend, fallback), options.max_iter,
                         options.slack_regularization, options.kkt_shortcut)
        self.lower, self.upper, self.c = np.zeros(n), np.zeros(n), np.zeros(n)
        self.dq_prev = np.zeros(n)
        self._dq_prev = [0.0] * n
        self._q_rest: np.ndarray | None = None
        self._theta = [0.0] * n
        self._builder: RowBuilder | None = None
        self._state_id = -1
        self.rows: CoreRows | None = None
        self._info_keys = ([f"track_{k}" for k in task.ee_row_names]
                           + [f"torque_{k}" for k in task.zero_torque_axes])
        self.row_limits = list(row_limits)
        # the step's rows with the actuator rows after the task's, preallocated (views)
        self._A_all, self._r_all = np.zeros((len(rows), n)), np.zeros(len(rows))
        self._act_A = self._A_all[self._n_task_rows:]
        self._act_c = self._r_all[self._n_task_rows:]
        self._ineq: list[tuple[Any, Any]] = []  # (limit, its rows) of the step
        self._arm_iq = [j.idx_q for j in robot.arm]  # theta = q[_arm_iq] without continuous
        i = self._arm_iq  # a run of indices: theta is a slice of q
        self._arm_run = (slice(i[0], i[-1] + 1) if i and i == list(range(i[0], i[-1] + 1))
                         else None)
        self._continuous = any(j.kind == "continuous" for j in robot.arm)
        self._theta_arr = np.zeros(n)
        self._workspaces(task.n_ee + task.n_torque, len(self.sel))

    def _workspaces(self, m: int, m_sel: int) -> None:
        """Per-step buffers: the full right-hand side [v_task - drift; b] (m,), and the
        used rows [A, r] (m_sel rows) in one contiguous buffer, so that one dot product with
        ones checks them all for a NaN or inf (it propagates through the sum). When every
        row is used the right-hand side is that buffer's r (written in place, no copy)."""
        n = self.n
        self._Ar = np.zeros(m_sel * n + m_sel)
        self._A_use = self._Ar[: m_sel * n].reshape(m_sel, n)
        self._r_use = self._Ar[m_sel * n:]
        self._rhs = self._r_use if self._all_rows else np.zeros(m)
        n_ee = self.task.n_ee
        self._rhs_ee, self._rhs_tau = self._rhs[:n_ee], self._rhs[n_ee:]
        self._res = np.zeros(m)
        self._ones = np.ones(self._Ar.size)
        self._rows_c: tuple[Any, np.ndarray, np.ndarray] = (None, self._res, self._res)

    def _actuator_limits(self, options: QpOptions) -> list:
        out: list = []
        if options.joint_effort_limits:
            effort = JointTorqueLimit(self.robot)
            out += [effort, StaticTorqueLimit(effort)]
        if options.tau_rate_max_Nm_s is not None:
            rate = TorqueRateLimit(options.tau_rate_max_Nm_s)
            rate.set_rows(self.task.zero_torque_axes)
            out.append(rate)
        return out

    def set_ee_force(self, F_N: np.ndarray | None) -> None:
        """The load's force on the EE for the coming step, N, world (Eqs. 35-36): the
        joint-effort rows include its moment -J_m^T F (the planner sets it after a grasp)."""
        for lim in self.band_limits:
            if isinstance(lim, JointTorqueLimit):
                lim.set_ee_force(F_N)

    def reset(self) -> None:
        self.dq_prev[:] = 0.0  # every run starts at rest
        self._dq_prev = [0.0] * self.n
        self._q_rest = (None if self.options.rest_q_rad is None
                        else np.array(self.options.rest_q_rad, dtype=float))
        self.qp.reset()
        for lim in self.row_limits + self.band_limits:
            lim.reset()

    def compiled_step(self, state: RobotState):
        """This method's step on ``state`` for the planner's compiled whole step
        (``kernel.COMPILED.QpStep``: the compiled rows, viable box and KKT shortcut, and past
        a declined shortcut this method's own ``StepQp.solve_declined``), or None: the numpy
        reference, limit objects (collision, actuator rows), a posture term, continuous
        joints, or a solve or QP other than this class's own (a subclass's, or one replaced
        on the instance): then :meth:`solve` runs step by step. The step writes ``dq_prev`` as
        :meth:`commit` would; the caller commits the last rate after a run of steps."""
        if (getattr(self.solve, "__func__", None) is not QpMethod.solve
                or not isinstance(self.qp, StepQp)):  # a solve or a QP of one's own
            return None
        qpk, via = self.qp.compiled_kernel, self.limits.compiled_kernel
        if (qpk is None or via is None or self.row_limits or self.band_limits
                or self.options.posture_gain_per_s > 0 or self._continuous):
            return None
        self._rows(state, np.zeros(6))  # the builder of this state
        rows = self._builder.kernel
        if rows is None:
            return None
        return kernel.COMPILED.QpStep(
            state.kernel_state, rows, via, qpk, [int(i) for i in self.sel],
            [int(i) for i in self._arm_iq], self.dq_prev, self.rate_check.inverse_limits,
            RATE_TOLERANCE, bool(self.qp.shortcut),
            self.qp.solve_declined if self.qp.shortcut else self.qp.solve,
            StepStatus.OPTIMAL.value, [s.value for s in StepStatus if s.usable],
            self.qp.compiled_daqp if self.qp.shortcut else None,
            tuple(s.value if s.usable else None for s in (
                StepStatus.OPTIMAL, StepStatus.TORQUE_RELAXED, StepStatus.TRACKING_RELAXED)))

    def commit(self, dq: np.ndarray) -> None:
        self.dq_prev[:] = dq
        self._dq_prev = self.dq_prev.tolist()
        self.qp.commit()  # the step's active set: the next step's warm set
        for lim in self.row_limits + self.band_limits:
            lim.commit(dq)

    def _inequalities(self, state: RobotState, rows: CoreRows, b_tau: np.ndarray
                      ) -> tuple[np.ndarray | None, np.ndarray | None, list | None]:
        """The stacked rows G dq <= h of every limit object this step (None: none), and
        their keys (:meth:`StepQp.solve`'s g_keys: a collision row's pair, else the limit's
        index and the row's)."""
        self._ineq = []
        for lim in self.row_limits:
            got = lim.compute_qp_inequalities(state, rows, self.dt_s, torque_rhs=b_tau)
            if got is not None:
                self._ineq.append((lim, got))
        if not self._ineq:
            return None, None, None
        keys = []
        for k, (_, got) in enumerate(self._ineq):
            pairs = getattr(got, "pairs", None)
            keys += (list(pairs) if pairs is not None
                     else [(k, i) for i in range(len(tuple(got)[1]))])
        if len(self._ineq) == 1:  # one limit (the collision dampers): its rows as they are
            G, h = self._ineq[0][1]
            return G, h, keys
        Gs, hs = zip(*(tuple(g) for _, g in self._ineq))  # every limit's rows unpack as (G, h)
        return np.vstack(Gs), np.concatenate(hs), keys

    def _binding(self, dq: np.ndarray, tol: float = 1e-7) -> list[str]:
        """The limit rows that hold with equality at ``dq``: collision pairs by name, the
        actuator limits by kind (``joint torque``, ``torque rate``)."""
        names: list[str] = []
        for lim, got in self._ineq:
            if hasattr(got, "active"):
                names += [f"collision {p}" for p in got.active(dq, tol)]
            else:
                G, h = got
                if np.any(G @ dq - h >= -tol):
                    names.append(getattr(lim, "label", type(lim).__name__))
        return names

    def _with_actuator_rows(self, state, rows, A, r):
        """(A, r) of the step with the actuator limits' band rows appended (N m; their
        half-widths are the StepQp's bounded rows'), and '' or why the rows are unusable."""
        o = 0
        for lim, beta in zip(self.band_limits, self._act_beta):
            band = lim.compute_qp_band(state, rows, self.dt_s, torque_rhs=self._rhs_tau)
            k = beta.size
            if band is None and k:
                return A, r, f"{self.name}: {lim.label} gave no rows ({k} expected)"
            if k:
                self._act_A[o:o + k] = band[0]
                self._act_c[o:o + k] = band[1]
            o += k
        # a sum is finite only if every entry is; the exact test only if it is not
        if not math.isfinite(self._act_A.sum() + self._act_c.sum()) and not (
                np.isfinite(self._act_A).all() and np.isfinite(self._act_c).all()):
            return A, r, f"{self.name}: non-finite actuator rows (the state or the load)"
        k = self._n_task_rows
        self._A_all[:k] = A
        self._r_all[:k] = r
        return self._A_all, self._r_all, ""

    def _actuator_binding(self, residual: np.ndarray, tol: float = 1e-7) -> list[str]:
        """The actuator rows at their bound (``joint torque joint_2``) or relaxed past it
        (``joint torque joint_2 relaxed by 0.012 N m``), from the step's residuals."""
        names: list[str] = []
        beta = self._act_beta_all
        e = np.abs(residual[self._n_task_rows:]) - beta  # every actuator row at once
        hit = np.flatnonzero(e >= -tol * (1.0 + beta)).tolist()  # at or past the bound
        for j, x in zip(hit, e[hit].tolist()):
            lim, i = self._act_row_of[j]
            names.append(f"{lim.label} {lim.row_names[i]}"
                         + (f" relaxed by {x:.3g} N m" if x > STATUS_TOL else ""))
        return names

    def _posture(self, theta: np.ndarray) -> np.ndarray | None:
        """c = -W dq_0, dq_0 = -k (q - q_rest) (Eq. 7), or None without a posture term."""
        k = self.options.posture_gain_per_s
        if not k > 0:
            return None
        if self._q_rest is None:
            self._q_rest = theta.copy()
        np.multiply(theta - self._q_rest, k * self.w, out=self.c)
        return self.c

    def _rows(self, state: RobotState, h: np.ndarray) -> CoreRows:
        if self._builder is None or self._state_id != id(state):
            self._builder, self._state_id = RowBuilder(state, self.task), id(state)
        return self._builder.build(state, h)

    def _arm_theta(self, q: np.ndarray) -> np.ndarray:
        """The arm coordinates (n,) of ``q`` into a persistent buffer; ``_theta`` the list."""
        if self._continuous:
            self._theta_arr[:] = self.robot.arm_coordinates(q)
            self._theta = self._theta_arr.tolist()
        elif self._arm_run is not None:
            theta = q[self._arm_run]
            self._theta = theta.tolist()
            self._theta_arr[:] = theta
        else:
            ql = q.tolist()
            self._theta = [ql[i] for i in self._arm_iq]
            self._theta_arr[:] = self._theta
        return self._theta_arr

    def _step_rows(self, state, h, v_task, k_arm_target) -> tuple[CoreRows, bool]:
        """The rows of the step and its rhs (Eqs. 26, 34) into the persistent buffers; the
        used rows (``_A_use``, ``_r_use``) copied into one buffer; whether they are finite."""
        rows = self.rows = self._rows(state, h)
        held, drift, k_free = self._rows_c
        if held is not rows:  # views of the builder's persistent c (once per builder)
            held, drift, k_free = self._rows_c = rows, rows.c[: rows.n_ee], rows.c[rows.n_ee:]
        np.subtract(v_task, drift, out=self._rhs_ee)  # Eq. 26
        np.dot(rows.R_sel, k_arm_target, out=self._rhs_tau)  # Eq. 34, corrected
        np.subtract(self._rhs_tau, k_free, out=self._rhs_tau)
        if self._all_rows:  # the rhs is _r_use already
            np.copyto(self._A_use, rows.A)
        else:
            np.take(rows.A, self.sel, axis=0, out=self._A_use)
            np.take(self._rhs, self.sel, out=self._r_use)
        return rows, math.isfinite(np.dot(self._ones, self._Ar))

    def solve(self, state, h, v_task, k_arm_target):
        t0 = time.perf_counter()
        rows, finite = self._step_rows(state, h, v_task, k_arm_target)
        A, r, rhs = self._A_use, self._r_use, self._rhs
        theta = self._arm_theta(state.q)
        viable, why = self.limits.box(self._theta, self._dq_prev, self.lower, self.upper)
        c = self._posture(theta)
        t1 = time.perf_counter()
        if not finite:
            why = f"{self.name}: non-finite rows (the state, momentum or command)"
        if not viable or not finite:
            out = self._result(rows, None, rhs, StepStatus.FAILED, why, t0, t1, 0.0)
            out.info.update(qp_shortcut=0.0, qp_fallback=0.0, qp_source=math.nan,
                            qp_iterations=math.nan)
            return out
        G, h_ineq, g_keys = (self._inequalities(state, rows, self._rhs_tau)
                             if self.row_limits else (None, None, None))
        if self.band_limits:
            A, r, why = self._with_actuator_rows(state, rows, A, r)
            if why:
                out = self._result(rows, None, rhs, StepStatus.FAILED, why, t0, t1, 0.0)
                out.info.update(qp_shortcut=0.0, qp_fallback=0.0, qp_source=math.nan,
                                qp_iterations=math.nan)
                return out
        ans = self.qp.solve(A, r, self.lower, self.upper, c, G, h_ineq, g_keys=g_keys)
        reason = ans.reason if ans.dq is None else ""
        if ((G is not None or self.band_limits) and ans.dq is not None and ans.status in (
                StepStatus.TRACKING_RELAXED, StepStatus.TORQUE_RELAXED)):
            held = self._binding(ans.dq) + self._actuator_binding(ans.residual)
            reason = f"{ans.status.value}: {', '.join(held)}" if held else ""
        res_task = (ans.residual[:self._n_task_rows] if self._all_rows and ans.dq is not None
                    else None)
        out = self._result(rows, ans.dq, rhs, ans.status, reason, t0, t1, ans.solve_time_s,
                           res_task)
        info = out.info
        info["qp_shortcut"] = float(ans.shortcut)
        info["qp_fallback"] = float(ans.source == FALLBACK)
        # index into QP_SOURCES; NaN: no answer (failed)
        info["qp_source"] = float(ans.source) if ans.source >= 0 else math.nan
        info["qp_iterations"] = ans.iterations  # the named backend's; NaN: shortcut
        return out

    def _result(self, rows: CoreRows, dq: np.ndarray | None, rhs: np.ndarray,
                status: StepStatus, reason: str, t0: float, t1: float, solve: float,
                residual: np.ndarray | None = None) -> StepResult:
        if dq is None:
            dq = np.zeros(self.n)
            status = StepStatus.FAILED
        if residual is None:
            residual = np.dot(rows.A, dq, out=self._res)
            np.subtract(residual, rhs, out=residual)
        return self._assemble(dq, rows.base_rate(dq), residual, rows.n_ee, status, reason,
                              t1 - t0, solve)

    def _assemble(self, dq: np.ndarray, base: np.ndarray, residual: np.ndarray, n_ee: int,
                  status: StepStatus, reason: str, build_s: float, solve_s: float
                  ) -> StepResult:
        """The step's result: the residuals of every task row, used or not, the step's limit
        violation (this step's arm coordinates and the previous rate) and the rate check."""
        track, torque, info = row_residuals(residual.tolist(), n_ee, self._info_keys)
        dq_list = dq.tolist()
        return self.rate_check.mark(StepResult(
            dq=dq, base_rate=base, status=status,
            tracking_residual=track, torque_residual=torque,
            limit_violation=(self.limits.step_violation(self._theta, dq_list, self._dq_prev)
                             if status.usable else 0.0),
            build_time_s=build_s, solve_time_s=solve_s, info=info, reason=reason), self.name,
            dq_list)

    def compiled_result(self, q, dq, base, residual, status, cond, build_s, solve_s, source,
                        iterations, track, torque, violation, ratio) -> StepResult:
        """:meth:`_assemble`'s result of a step the kernel took (its status usable, its rates
        within their limits), from the kernel's numbers (IkMethod.compiled_result)."""
        info = dict(zip(self._info_keys, residual.tolist()))
        info["qp_shortcut"] = float(source == SHORTCUT)
        info["qp_fallback"] = float(source == FALLBACK)
        info["qp_source"] = float(source)
        info["qp_iterations"] = iterations
        return StepResult(dq=dq, base_rate=base, status=_STATUS_OF[status],
                          tracking_residual=track, torque_residual=torque,
                          limit_violation=violation, build_time_s=build_s,
                          solve_time_s=solve_s, info=info, reason="", rate_ratio=ratio)


def qp_factory(backend, name: str):
    """The registry factory of ``qp-<backend>``: ``backend`` is ``(problem, max_iter) ->
    QpBackend``."""
    def make(robot: RobotModel, task: TaskSpec, dt_s: float, opts: Mapping[str, Any],
             row_limits=()) -> QpMethod:
        return QpMethod(robot, task, dt_s, QpOptions.from_mapping(opts, robot.n),
                        backend, name, row_limits=row_limits)
    return make
