"""The one QP of a step, backend-agnostic (docs/qp.md), shared by the planar ``QpMethod``
and the core ``QpMethod``.

Unknowns x = [dq (n, rad/s); s+ (m); s- (m)], one pair of non-negative slacks per row:

    minimise  1/2 (dq - dq_0)^T W (dq - dq_0)                                    (Eqs. 5, 7)
              + sum_i w_i (s+_i + s-_i + eps/2 (s+_i^2 + s-_i^2)) + q_i (s+_i^2 + s-_i^2)
    s.t.      a_i dq - s+_i + s-_i = r_i                  hard, soft and tracking rows
              r_i - beta_i <= a_i dq - s+_i + s-_i <= r_i + beta_i      bounded rows
              lower <= dq <= upper   (viability box),   s+, s- >= 0

Tracking rows (J* dq = v - drift, Eqs. 25-26) carry the L1 weight w_track; hard and bounded
zero-torque rows (f dq = b, Eq. 34; |f dq - b| <= tau_max dt) the weight w_tau << w_track;
soft rows no L1 weight but q_i = w_soft (the penalty w_soft (f dq - b)^2). eps (1e-4 per row
unit) makes the QP strictly convex and keeps P well conditioned: the slacks' unconstrained
minimiser -1/eps stays small enough for an active-set solver to cancel without losing
digits (with an absolute 1e-6 next to w = 1e6 DAQP lost 1e-7 on the rows). The slacks make
the QP feasible whenever the box is non-empty. The
L1 terms are exact penalties: with w_i above the multiplier the hard-constrained problem
gives row i, the optimum has s_i = 0 and equals that problem's answer exactly; where the
rows cannot all hold, the answer moves continuously into the least violation, tracking
last. P is constant (diagonal), so the persistent backends never refactor it.

Actuator rows (joint effort, reaction-torque rate; :mod:`uamqp.qp.actuators`) enter as
bounded rows |a_i dq - c_i| <= beta_i in N m with the L1 weight
w_act = ``ACTUATOR_PENALTY_FACTOR`` w_track: above tracking, so tracking gives way first
and the rows hold wherever the box allows; relaxed only where the hard box (a braking
bound) leaves no rate inside them, so such a step is ``torque_relaxed`` (or
``tracking_relaxed``), never failed (docs/actuators.md).

Every answer is checked: finite, in the box to ``BOX_TOL``, rows as claimed (a dq - s+ + s-
in the row's range) to ``ROW_TOL``; the status follows from the residuals e_i = a_i dq - r_i.
Extra rows G dq <= h can be passed per step (hard, like the box: the collision dampers).
The iterative backends (ProxQP, OSQP) solve the step as the hierarchy of
:mod:`uamqp.qp.hierarchy` and their answer is polished into this QP's KKT point;
``QP_SOURCES`` names who answered (docs/qp.md).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from uamqp import kernel
from uamqp.core.result import StepStatus
from uamqp.errors import ParameterError
from uamqp.qp.backends import DaqpBackend, QpBackend, QuadprogBackend
from uamqp.qp.problem import QpProblem

BOX_TOL = 1e-9  # rad/s: accepted box violation (the answer is then projected onto the box)
G_ROW_NORM_MIN = 1e-9  # relative to the largest G row (inf-norm): below, a G row is never held
KKT_RCOND_MIN = 1e-13  # the polish's KKT system with a smaller reciprocal condition: rejected
ROW_TOL = 1e-9  # relative (to 1 + |a||dq| + |r|): accepted row error of a checked answer
POLISH_TOLS = (1e-7, 1e-4)  # rad/s, row units: active-set guesses from an iterative answer
LEVEL_POLISH_TOLS = (1e-9, 1e-7, 1e-4)  # the same for the hierarchy's answer (1e-10 slabs)
REFINE_TOL = 1e-9  # rad/s, row units: the active set of an exact backend's answer
STATUS_TOL = 1e-8  # row units (m/s, kg m^2/s): a residual above this is a relaxed row
INF = math.inf
ACTUATOR_PENALTY_FACTOR = 1e2  # w_act / w_track of the actuator rows (module docstring)
QP_SOURCES = ("shortcut", "warm_set", "backend", "polish", "fallback")
WARM_EXCHANGES = 4  # primal-dual exchanges of the warm set past its first KKT solve (_warm)
"""Who answered a step (``QpAnswer.source`` and a QP step's ``info["qp_source"]`` index this):
the KKT shortcut (no backend called), the last step's active set solved exactly (the warm
set, no backend called), the named backend's own checked answer, its iterate polished on its
active set, or another backend of the chain (directly or polished). In this order a later
source did more work (a step of two solves records the larger index)."""
SHORTCUT, WARM_SET, BACKEND, POLISH, FALLBACK = range(5)
_EMPTY = "empty"  # the warm set that is the shortcut's: no joint fixed, no row relaxed


@dataclass(frozen=True)
class Row:
    """One row of the step.

    Attributes:
        kind: ``track``, ``torque`` or ``actuator`` (bounded, N m).
        mode: ``hard``, ``soft`` or ``bounded`` (tracking rows are ``hard``).
        l1: exact-penalty weight w_i (0 for soft rows).
        quad: soft weight q_i.
        beta: half-width of a bounded row, in the row's units (at least 0).
    """

    kind: str
    mode: str
    l1: float
    quad: float = 0.0
    beta: float = 0.0


@dataclass
class QpAnswer:
    """What one solve gives: ``dq`` (n,) (None if failed), ``residual`` (m,) = A dq - r in the
    caller's row order, ``status``, ``reason`` (why not optimal / why failed), ``backend``
    (the name of the one that answered, ``kkt`` for the equality shortcut), ``solve_time_s``,
    ``shortcut`` (the KKT shortcut gave the answer, no backend was called), ``source`` (an
    index into :data:`QP_SOURCES`; -1 if no backend answered) and ``iterations`` (the first, named
    backend's iteration count on this step, also when it failed and another answered; NaN
    if the shortcut answered or the backend reports none)."""

    dq: np.ndarray | None
    residual: np.ndarray
    status: StepStatus
    reason: str
    backend: str
    solve_time_s: float
    shortcut: bool = False
    source: int = SHORTCUT
    iterations: float = math.nan


BackendFactory = Callable[[QpProblem, int], QpBackend]


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as a slice when it is a run of consecutive rows (a view, no copy)."""
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


def step_rows(options, n_track: int, axes: Sequence[str], dt: float) -> list[Row]:
    """The rows of a step from validated :class:`~uamqp.qp.options.QpOptions`: ``n_track``
    tracking rows, then one torque row per axis in ``axes`` whose mode is not ``off``
    (bounded: beta = tau_max dt, kg m^2/s)."""
    rows = [Row("track", "hard", options.tracking_penalty) for _ in range(n_track)]
    for axis in axes:
        mode = options.axis("torque_mode", axis)
        if mode == "hard":
            rows.append(Row("torque", "hard", options.torque_penalty))
        elif mode == "soft" and options.axis("torque_weight", axis) > 0.0:  # 0: as off
            rows.append(Row("torque", "soft", 0.0, quad=options.axis("torque_weight", axis)))
        elif mode == "bounded":
            rows.append(Row("torque", "bounded", options.torque_penalty,
                            beta=options.axis("tau_max_Nm", axis) * dt))
    return rows


def actuator_rows(options, half_widths_Nm: Sequence[float]) -> list[Row]:
    """One bounded ``actuator`` row per half-width beta_i > 0 (N m) with the exact-penalty
    weight ``ACTUATOR_PENALTY_FACTOR`` times the tracking weight (module docstring)."""
    w = ACTUATOR_PENALTY_FACTOR * options.tracking_penalty
    out = []
    for b in half_widths_Nm:
        if not (b > 0.0 and math.isfinite(b)):
            raise ParameterError("actuator row half-width", b, "a finite number > 0 (N m)")
        out.append(Row("actuator", "bounded", w, beta=float(b)))
    return out


def torque_axes_on(options, axes: Sequence[str]) -> list[str]:
    """The axes of ``axes`` whose torque row enters the QP (mode not ``off``, and not
    ``soft`` with weight 0, which is the same problem)."""
    return [a for a in axes if options.axis("torque_mode", a) != "off"
            and not (options.axis("torque_mode", a) == "soft"
                     and options.axis("torque_weight", a) == 0.0)]


def backend_chain(primary: BackendFactory, fallback: bool = True) -> list[BackendFactory]:
    """``primary``, then (if ``fallback``) the exact dense active-set backends of another
    kind (DAQP, then quadprog) for the steps whose answer fails the check (their answers
    are counted as ``fallback``, never as the primary's)."""
    chain = [primary]
    if not fallback:
        return chain
    import importlib.util

    for cls, mod in ((DaqpBackend, "daqp"), (QuadprogBackend, "quadprog")):
        if primary is not cls and importlib.util.find_spec(mod) is not None:
            chain.append(cls)
    return chain


class StepQp:
    """Preallocated QP of one step (module docstring).

    Args:
        n: arm DOF; rows: the m rows in the caller's order; weights: (n,) diag(W) > 0;
        backends: factories ``(problem, max_iter) -> QpBackend``, tried in order until one
            gives a checked answer; max_iter: iteration cap; eps: slack regularisation
            (per row unit, times w_i); max_ineq: room for general inequality rows
            ``G dq <= h`` passed per step (:meth:`solve`); more rows than that rebuild the
            problem (and the persistent workspaces) once, with room for them.
    """

    def __init__(self, n: int, rows: Sequence[Row], weights: Sequence[float],
                 backends: Sequence[BackendFactory], max_iter: int | None = None,
                 eps: float = 1e-4, shortcut: bool = True, max_ineq: int = 0) -> None:
        self.n, self.rows = n, tuple(rows)
        m = self.m = len(self.rows)
        eq = [i for i, r in enumerate(self.rows) if r.mode != "bounded" or r.beta == 0.0]
        ineq = [i for i in range(m) if i not in eq]
        self.order = np.array(eq + ineq, dtype=int)  # solver row -> caller row
        self._perm = None if list(self.order) == list(range(m)) else self.order
        self._factories, self._max_iter = tuple(backends), max_iter
        self._n_eq, self._n_bnd = len(eq), len(ineq)
        self._build(np.asarray(weights, float), eps, max_ineq)
        self.beta = np.array([self.rows[i].beta for i in self.order])
        self._wdq = np.asarray(weights, float)
        self._w_col = self._wdq[:, None]
        self._w_unit = bool(np.all(self._wdq == 1.0))
        self.shortcut = shortcut
        self._eps = eps
        self._G: np.ndarray | None = None
        self._h: np.ndarray | None = None
        kinds = [(r.mode == "soft", r.mode == "bounded" and r.beta > 0.0) for r in self.rows]
        self._eq = np.array([i for i, (so, bo) in enumerate(kinds) if not (so or bo)], int)
        self._soft = np.array([i for i, (so, _) in enumerate(kinds) if so], int)
        self._bnd = np.array([i for i, (_, bo) in enumerate(kinds) if bo], int)
        self._l1_eq = np.array([self.rows[i].l1 for i in self._eq])
        self._q2 = np.array([2.0 * self.rows[i].quad for i in self._soft])
        self._beta_b = np.array([self.rows[i].beta for i in self._bnd])
        self._c_dq = np.zeros(n)
        self._beta_c = [r.beta for r in self.rows]  # caller's order
        self._beta_a = np.array(self._beta_c, float)  # the polish's per-row arrays (caller's)
        self._l1_a = np.array([r.l1 for r in self.rows], float)
        self._k2_a = np.array([2.0 * (r.quad + 0.5 * eps * r.l1) for r in self.rows], float)
        self._soft_m = np.array([r.mode == "soft" for r in self.rows], bool)
        self._soft_c = self._soft_m.tolist()  # the polish's per-row numbers as lists
        self._l1_c, self._k2_c = self._l1_a.tolist(), self._k2_a.tolist()
        self._neg_k2_c = (-self._k2_a).tolist()
        self._eye = np.eye(n)
        self._kind_c = [1 if r.kind == "track" else 2 if (r.kind == "torque" and r.mode != "soft")
                        else 3 if r.kind == "actuator" else 0 for r in self.rows]
        self._all_eq = self._eq.size == m and list(self._eq) == list(range(m))
        self._eq_sl, self._bnd_sl = _as_slice(self._eq), _as_slice(self._bnd)
        self._l1_eq_list = self._l1_eq.tolist()
        # the compiled shortcut, check and status (uamqp.kernel; tests/test_kernel_qp.py)
        self._k = None if kernel.COMPILED is None else kernel.COMPILED.StepQpKernel(
            n, self._eq.tolist(), self._soft.tolist(), self._bnd.tolist(), self.order.tolist(),
            self._kind_c, self._wdq.tolist(), self._l1_eq_list, self._q2.tolist(),
            self._beta_c, BOX_TOL, ROW_TOL, STATUS_TOL)
        if self._k is not None:  # and the polish (tests/test_kernel_polish.py)
            self._k.set_polish(self._l1_c, self._k2_c, self._soft_c, KKT_RCOND_MIN,
                               G_ROW_NORM_MIN, REFINE_TOL, WARM_EXCHANGES)
        # the warm set (numpy reference; the compiled kernel keeps its own): the active set
        # of the last committed answer and of the last answer (_remember, commit)
        self._warm_set: tuple | str | None = None
        self._pending_set: tuple | str | None = None
        self._exchanges = WARM_EXCHANGES
        # the G rows' keys (solve's g_keys) of this step, of the pending and of the warm set
        self._g_keys: tuple | None = None
        self._pending_keys: tuple | None = None
        self._warm_keys: tuple | None = None
        self._hier = None  # the iterative backends solve the hierarchy (uamqp.qp.hierarchy)
        if getattr(backends[0], "hierarchy", False):
            from uamqp.qp.hierarchy import HierarchyQp

            self._hier = HierarchyQp(n, self._beta_c, self._kind_c,
                                     [r.quad for r in self.rows], self._wdq, eps, backends[0],
                                     max_iter, max_ineq, l1=[r.l1 for r in self.rows])

    def _build(self, w: np.ndarray, eps: float, max_ineq: int) -> None:
        """The fixed-size problem (room for ``max_ineq`` rows G dq <= h after the bounded
        rows; unused ones are 0 <= inf) and one workspace per backend."""
        self.max_ineq = max_ineq
        self.problem = p = QpProblem(self.n + 2 * self.m, self._n_eq, self._n_bnd + max_ineq)
        self._fill_constants(w, eps)
        o = self._n_bnd
        p.l[o:] = -INF
        p.u[o:] = INF
        self._g_rows = 0  # rows of G written at the last step
        self.backends = [f(p, self._max_iter) for f in self._factories]

    def _fill_constants(self, w: np.ndarray, eps: float) -> None:
        p, n, m = self.problem, self.n, self.m
        P = np.zeros(p.n)
        P[:n] = w
        c = np.zeros(p.n)
        for k, i in enumerate(self.order):
            r = self.rows[i]
            P[n + k] = P[n + m + k] = eps * r.l1 + 2.0 * r.quad
            c[n + k] = c[n + m + k] = r.l1
            p.Ad[k, n + k] = -1.0
            p.Ad[k, n + m + k] = 1.0
        p.set_objective(np.diag(P).ravel().tolist(), c.tolist())
        p.lower[n:] = 0.0
        p.upper[n:] = INF

    @property
    def compiled_kernel(self):
        """The compiled shortcut, answer check and polish (``kernel.COMPILED.StepQpKernel``)
        or None (numpy reference)."""
        return self._k

    @property
    def compiled_daqp(self):
        """The compiled DAQP of the first backend (``kernel.COMPILED.DaqpSolver``) where the
        step past a declined shortcut is that backend alone: a :class:`DaqpBackend` of this
        class's own (no hierarchy, no refinement); else None. The compiled whole step then
        calls it and checks its answer in C++ (``QpStep``), the rest in :meth:`solve_declined`."""
        be = self.backends[0]
        if self._hier is not None or type(be) is not DaqpBackend:
            return None
        return be.compiled

    def reset(self) -> None:
        for be in self.backends:
            be.reset()
        if self._hier is not None:
            self._hier.reset()
        self._warm_set = self._pending_set = None
        self._warm_keys = self._pending_keys = None
        if self._k is not None:
            self._k.reset_set()

    def commit(self) -> None:
        """The step of the last answer is taken: its active set is the next step's warm set
        (:meth:`_warm`). A step answered and not taken leaves the warm set as it was."""
        self._warm_keys = self._pending_keys
        if self._k is not None:
            self._k.commit_set()
        else:
            self._warm_set = self._pending_set

    def set_step(self, A: np.ndarray, r: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 c_dq: np.ndarray | None, G: np.ndarray | None = None,
                 h: np.ndarray | None = None) -> None:
        """Write the step's numbers: rows A (m, n) and r (m,) in the caller's order, the box
        (n,) rad/s, the dq part of the linear term c = -W dq_0 (None: zero), the general
        inequality rows G (k, n) dq <= h (k,) (None: none; k <= ``max_ineq``). The compiled
        kernel (when built) writes the same numbers; the code below is the reference."""
        p, n, m = self.problem, self.n, self.m
        if self._k is not None:
            self._g_rows = self._k.set_step(A, r, lower, upper, c_dq, G, h, p.Ad, p.bu, p.bl,
                                            p.c, p.m_eq, self._g_rows)
            return
        if self._perm is not None:
            A, r = A[self._perm], r[self._perm]
        me, N = p.m_eq, p.n
        p.Ad[:m, :n] = A
        p.b[:] = r[:me]
        p.bl[N:N + me] = r[:me]  # b lives in both packed halves (QpProblem)
        if m > me:
            p.u[:m - me] = r[me:] + self.beta[me:]
            p.l[:m - me] = r[me:] - self.beta[me:]
        k = 0 if G is None else G.shape[0]
        if k or self._g_rows:
            o = m - me  # the G rows follow the bounded rows in C
            p.C[o:o + self._g_rows, :n] = 0.0  # last step's rows, now unused
            p.u[o:o + self._g_rows] = INF
            if k:
                p.C[o:o + k, :n] = G
                p.u[o:o + k] = h
            self._g_rows = k
        p.upper[:n] = upper
        p.lower[:n] = lower
        p.c[:n] = 0.0 if c_dq is None else c_dq

    def _shortcut(self, A: np.ndarray, r: np.ndarray, lower: np.ndarray, upper: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray] | None:
        """(x, A x - r) of :meth:`_equality_optimum`, or None: by the compiled kernel when
        built (the same decisions; non-finite inputs go to the reference)."""
        if self._k is not None:
            ans = self._k.shortcut(A, r, lower, upper, self._c_dq, self._G, self._h)
            if ans is not None:
                return ans or None  # False: rejected
        x = self._equality_optimum(A, r, lower, upper)
        return None if x is None else (x, A @ x - r)

    def _equality_optimum(self, A: np.ndarray, r: np.ndarray, lower: np.ndarray,
                          upper: np.ndarray) -> np.ndarray | None:
        """The QP's optimum when no inequality is active and no slack is needed, else None.

        x minimises 1/2 x^T W x + c^T x + sum_soft q_i (a_i x - r_i)^2 subject to the
        tracking and hard rows as equalities: with P = W + 2 A_s^T Q A_s, g = c - 2 A_s^T Q
        r_s, Y = P^-1 A_e^T, x = -P^-1 g + Y lambda, (A_e Y) lambda = r_e + A_e P^-1 g. With
        zero slacks this is a KKT point of the exact-penalty QP (module docstring) iff x is
        in the box, keeps the bounded rows, and |lambda_i| <= w_i (the slack multipliers
        w_i +- lambda_i >= 0); the QP being strictly convex, it is then *the* optimum.
        """
        w = self._wdq
        # a block of consecutive rows of a C-ordered A is a view with the copy's layout
        eq, bnd = ((self._eq_sl, self._bnd_sl) if A.flags.c_contiguous
                   else (self._eq, self._bnd))
        Ae = A if self._all_eq else A[eq]
        if self._soft.size:
            As = A[self._soft]
            P = np.diag(w) + (As.T * self._q2) @ As
            g = self._c_dq - As.T @ (self._q2 * r[self._soft])
            _, x0, info = lapack.dposv(P, -g)
            if info != 0:
                return None
            if Ae.shape[0]:
                _, Y, info = lapack.dposv(P, Ae.T)
        else:
            x0 = -self._c_dq / w
            Y = Ae.T if self._w_unit else Ae.T / self._w_col
        me = Ae.shape[0]
        if me:
            if me > self.n:
                return None
            re = r if self._all_eq else r[eq]
            _, lam, info = lapack.dposv(Ae @ Y, re - Ae @ x0)
            if info != 0:
                return None
            for li, wi in zip(lam.tolist(), self._l1_eq_list):
                if not abs(li) < wi:  # also catches NaN
                    return None
            x = x0 + Y @ lam
        else:
            x = x0
        for xj, lj, uj in zip(x.tolist(), lower.tolist(), upper.tolist()):
            if not lj <= xj <= uj:  # also catches NaN
                return None
        if self._bnd.size and (np.abs(A[bnd] @ x - r[bnd]) > self._beta_b).any():
            return None
        if self._G is not None and (self._G @ x > self._h).any():  # inactive rows: mu = 0
            return None
        return x

    def solve(self, A: np.ndarray, r: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              c_dq: np.ndarray | None = None, G: np.ndarray | None = None,
              h: np.ndarray | None = None, g_keys: Sequence | None = None) -> QpAnswer:
        """Solve the step: rows A (m, n), r (m,) in the caller's order, box (n,) rad/s, the
        dq part of the linear term c = -W dq_0 (None: zero), and general inequality rows
        G (k, n) dq <= h (k,) (row units of the caller, e.g. rad/s or m/s), kept as hard as
        the box: where they bind, the tracking and torque rows relax, never them. The KKT
        shortcut first (if on); the problem arrays are written (:meth:`set_step`) only when
        a backend is needed. ``g_keys``: one hashable key per G row naming what the row
        limits (a collision pair), so that the warm set carries a held row to the step
        where the same limit has another index (None: rows match by index, and only
        between steps with the same number of rows).

        Raises:
            ParameterError: G and h not of shapes (k, n) and (k,), or not finite; g_keys
                not one per G row.
        """
        t0 = time.perf_counter()
        self._G, self._h = self._inequalities(G, h)
        self._g_keys = self._keys(g_keys)
        if c_dq is None:
            self._c_dq[:] = 0.0
        else:
            self._c_dq[:] = c_dq
        if self.shortcut:
            ans = self._shortcut(A, r, lower, upper)
            if ans is not None:  # every row but the soft ones holds by construction: optimal
                self._remember(None, A, r, lower, upper)
                return QpAnswer(ans[0], ans[1], StepStatus.OPTIMAL, "", "kkt",
                                time.perf_counter() - t0, True)
            ans = self._warm(A, r, lower, upper)
            if ans is not None:
                self._remember(ans[0], A, r, lower, upper)
                status, why = self._status(ans[1])
                return QpAnswer(ans[0], ans[1], status, why, "warm set",
                                time.perf_counter() - t0, source=WARM_SET)
        out = self._backends(A, r, lower, upper, t0)
        self._remember_answer(out, A, r, lower, upper)
        return out

    def solve_declined(self, A: np.ndarray, r: np.ndarray, lower: np.ndarray,
                       upper: np.ndarray) -> QpAnswer:
        """:meth:`solve` of a step without G rows or linear term whose KKT shortcut and warm
        set have already declined (the compiled whole step's call, ``QpStep``): the backends,
        as :meth:`solve` continues. ``solve_time_s`` counts from this call."""
        t0 = time.perf_counter()
        self._G = self._h = self._g_keys = None
        self._c_dq[:] = 0.0
        out = self._backends(A, r, lower, upper, t0)
        self._remember_answer(out, A, r, lower, upper)
        return out

    def _warm(self, A: np.ndarray, r: np.ndarray, lower: np.ndarray, upper: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray] | None:
        """(x, A x - r) on the warm set, or None.

        The warm set is the active set of the last step taken (:meth:`commit`), read from
        its answer at REFINE_TOL: the joints at a bound, the rows relaxed (and on which
        side), the bounded rows at an edge, the G rows held. Consecutive control steps rarely
        change it, so the equality-constrained QP on that set (:meth:`_on_set`: one KKT
        solve) is usually this step's optimum; it is accepted only as a KKT point of the
        full QP, i.e. as *the* optimum of this strictly convex QP, the same point any backend
        reaches (to round-off). Where it is not, up to ``WARM_EXCHANGES`` primal-dual
        exchanges (:meth:`_exchange`) move the set to the one its point's failed tests point
        to, each certified the same way; the shortcut's set (which declined) seeds them too.
        Held G rows are carried by key (solve's ``g_keys``) where both steps have keys;
        else a step with another number of G rows starts with none held. None: no set to
        try (none yet) or no set reached is a KKT point: then the backend solves the step.
        DAQP's warm start (its last multipliers) is the same idea inside one solver; this
        one serves every backend. The compiled kernel (when built) keeps the sets and takes
        the same decisions (non-finite inputs: the reference).
        """
        if self._k is not None:
            g_try = self._g_try(self._k.warm_g_held()) if self._g_keys is not None else None
            ans = self._k.warm(A, r, lower, upper, self._c_dq, self._G, self._h, g_try)
            if ans is not None:
                return ans or None  # False: rejected
        act = self._warm_set
        k = 0 if self._G is None else self._h.size
        if act is None or (act == _EMPTY and not self._exchanges):
            return None
        if act == _EMPTY:  # the shortcut's set (it declined): its point seeds the exchanges
            act = self._empty_set(k)
        else:
            g_held = self._g_try(act[3]) or act[3] or []
            if len(g_held) != k:  # G rows of another step: none held (the exchanges add them;
                if any(g_held) and not self._exchanges:  # without, a held one: no set)
                    return None
                g_held = [False] * k
            act = (*act[:3], g_held if k else None)
        for t in range(self._exchanges + 1):
            pt = self._set_point(act, A, r, lower, upper)
            if pt is None:
                return None
            if self._point_is_kkt(act, pt, A, r, lower, upper):
                return pt[0], A @ pt[0] - r
            act = self._exchange(act, pt, A, r, lower, upper) if t < self._exchanges else None
            if act is None:
                return None
        return None

    def _empty_set(self, k: int) -> tuple:
        """The shortcut's active set as :meth:`_active_set`'s tuple (k G rows, none held)."""
        codes = [0 if so else 1 if b > 0.0 else 2 for so, b in zip(self._soft_c, self._beta_c)]
        return codes, [False] * self.n, [False] * self.n, [False] * k if k else None

    def _keys(self, g_keys) -> tuple | None:
        """solve's ``g_keys`` checked against this step's G rows (None: none given)."""
        if g_keys is None:
            return None
        k = 0 if self._G is None else self._h.size
        keys = tuple(g_keys)
        if len(keys) != k or len(set(keys)) != k:
            raise ParameterError("qp.g_keys", f"{len(keys)} keys ({len(set(keys))} distinct)",
                                 f"one distinct key per G row ({k} rows)")
        return keys

    def _g_try(self, held: Sequence[bool] | None) -> list[bool] | None:
        """The warm set's held G rows ``held`` (of the step it was taken on) carried to this
        step's G rows by key (:meth:`solve`'s g_keys), or None if the keys are not known on
        both steps."""
        old, new = self._warm_keys, self._g_keys
        if old is None or new is None or held is None or len(held) != len(old):
            return None
        on = {key for key, v in zip(old, held) if v}
        return [key in on for key in new]

    def _remember(self, dq: np.ndarray | None, A: np.ndarray, r: np.ndarray,
                  lower: np.ndarray, upper: np.ndarray) -> None:
        """The active set of the answer ``dq`` on this step's numbers (None: the shortcut's
        answer), pending until :meth:`commit`. A non-finite answer leaves none."""
        self._pending_keys = self._g_keys
        if self._k is not None:
            self._k.remember(dq, A, r, lower, upper, self._G, self._h)
            return
        self._pending_set = None
        if dq is None:
            self._pending_set = _EMPTY
            return
        if not (np.isfinite(dq).all() and np.isfinite(A).all() and np.isfinite(r).all()):
            return
        e = A @ dq - r
        act = self._active_set(dq, self._slacks(e), e, lower, upper, REFINE_TOL, None)
        codes, lo_fix, hi_fix, g_held = act
        empty = (not any(lo_fix) and not any(hi_fix) and not any(g_held or ())
                 and all(c <= 1 or (c == 2 and b == 0.0) for c, b in zip(codes, self._beta_c)))
        self._pending_set = _EMPTY if empty else act

    def _remember_answer(self, out: QpAnswer, A, r, lower, upper) -> None:
        """:meth:`_remember` of a backend's answer; a failed step leaves no set pending."""
        if out.dq is not None:
            self._remember(out.dq, A, r, lower, upper)
        elif self._k is not None:
            self._k.forget()
        else:
            self._pending_set = None

    def _slacks(self, e: np.ndarray) -> list[float]:
        """The rows' slacks sign(e) max(|e| - beta, 0) of residuals e (m,), per element as
        numpy would."""
        return [(1.0 if v > 0.0 else -1.0 if v < 0.0 else 0.0 if v == 0.0 else v)
                * max(abs(v) - b, 0.0) for v, b in zip(e.tolist(), self._beta_c)]

    def _backends(self, A: np.ndarray, r: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  t0: float) -> QpAnswer:
        """The step past the shortcut: the hierarchy (if any), then each backend in turn."""
        reasons = []
        iterations = math.nan
        first = 0
        if self._hier is not None:
            ans = self._hierarchy(A, r, lower, upper, t0)
            if not isinstance(ans, str):
                return ans
            reasons.append(f"{self.backends[0].name}: {ans}")
            iterations, first = self._hier.iterations, 1
        self.set_step(A, r, lower, upper, self._c_dq, self._G, self._h)
        for k, be in enumerate(self.backends):
            if k < first:
                continue
            ans = self._answer(be, A, r, lower, upper)
            if k == 0:
                iterations = be.iterations
            if isinstance(ans, str):
                reasons.append(f"{be.name}: {ans}")
                continue
            dq, res, polished = ans
            status, why = self._status(res)
            if reasons:
                why = "; ".join(reasons + ([why] if why else []))
            source = FALLBACK if k else POLISH if polished else BACKEND
            return QpAnswer(dq, res, status, why, be.name, time.perf_counter() - t0,
                            source=source, iterations=iterations)
        return QpAnswer(None, np.full(self.m, np.nan), StepStatus.FAILED,
                        "no backend gave a checked answer: " + "; ".join(reasons), "",
                        time.perf_counter() - t0, source=-1, iterations=iterations)

    def _hierarchy(self, A, r, lower, upper, t0: float) -> QpAnswer | str:
        """The step from the hierarchy's levels (the named backend on each), or why not."""
        dq, why = self._hier.solve(A, r, lower, upper, self._c_dq, self._G, self._h)
        xp = None if dq is None else self._certify(dq, A, r, lower, upper)
        if xp is None and dq is not None:  # the hierarchy's other mode, then again
            dq, why = self._hier.finish()
            xp = None if dq is None else self._certify(dq, A, r, lower, upper)
        if dq is None:
            return why
        if xp is None:
            return "the levels' answer is not on a KKT active set of the step's QP"
        self._hier.certified()  # its mode is the next step's first try
        dq = xp
        res = A @ dq - r
        status, why = self._status(res)
        return QpAnswer(dq, res, status, why, self.backends[0].name, time.perf_counter() - t0,
                        source=POLISH, iterations=self._hier.iterations)

    def _certify(self, dq, A, r, lower, upper) -> np.ndarray | None:
        """The one QP's optimum on the active set of the levels' answer ``dq`` (read at
        LEVEL_POLISH_TOLS; a KKT point, G rows kept), or None. An active set read at a
        looser tolerance that equals one already tried is not solved again. The compiled
        kernel (when built) takes the same decision (non-finite inputs: the reference)."""
        if self._k is not None:
            ans = self._k.certify(dq, A, r, lower, upper, self._c_dq, LEVEL_POLISH_TOLS,
                                  self._G, self._h)
            if ans is not None:
                return None if ans is False else ans
        if self._G is not None and self._g_violation(dq) > ROW_TOL:
            return None
        e = A @ dq - r
        sl = self._slacks(e)
        tried: set[tuple] = set()
        for tol in LEVEL_POLISH_TOLS:
            xp = self._polish_dq(dq, sl, e, A, r, lower, upper, tol, tried)
            if xp is not None:
                return xp
        return None

    def _inequalities(self, G, h) -> tuple[np.ndarray | None, np.ndarray | None]:
        """G, h checked (None or k = 0: none); room made for k rows if there is none."""
        if G is None and h is None:
            return None, None
        if not (type(G) is np.ndarray and G.dtype == np.float64 and G.ndim == 2):
            G = np.atleast_2d(np.asarray(G, dtype=float)) if G is not None else None
        if not (type(h) is np.ndarray and h.dtype == np.float64 and h.ndim == 1):
            h = np.atleast_1d(np.asarray(h, dtype=float)) if h is not None else None
        if G is None or h is None or G.shape != (h.size, self.n):
            raise ParameterError("qp.G, qp.h", (None if G is None else G.shape,
                                                None if h is None else h.shape),
                                 f"G of shape (k, {self.n}) and h of shape (k,), both or none")
        # a sum is finite only if every entry is (NaN propagates), so the exact test runs
        # only when the sum is not (an entry is not, or the sum overflowed)
        if ((not math.isfinite(G.sum()) and not np.isfinite(G).all())
                or (math.isnan(h.sum()) and np.isnan(h).any())):
            raise ParameterError("qp.G, qp.h", "non-finite entries",
                                 "finite G and h (h may be +inf for an unused row)")
        if h.size == 0:
            return None, None
        if h.size > self.max_ineq:  # once: a larger fixed-size problem, new workspaces
            self._build(self._wdq, self._eps, h.size)
            if self._hier is not None:
                self._hier.resize(h.size)
        return G, h

    def _answer(self, be: QpBackend, A: np.ndarray, r: np.ndarray, lower: np.ndarray,
                upper: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool] | str:
        """(dq, residual, polished) from backend ``be`` (checked; an iterative backend's
        inexact answer polished on its active set), or why not."""
        x, why = be.solve()
        if x is None:
            return why
        x = np.asarray(x, dtype=float)
        ans = self._check(x, A, r, lower, upper) if why == "solved" else why
        if not isinstance(ans, str):
            # quadprog's answer refined on its own active set (a KKT solve in the free
            # joints: the 1e6 weights cost it up to 1.6e-6 rad/s on the Hextilt); kept
            # only if it is a KKT point, counted as the backend's
            xp = (self._polish(x, A, r, lower, upper, REFINE_TOL) if be.refine and not
                  be.iterative else None)
            if xp is not None:
                return xp, A @ xp - r, False
            return ans[0], ans[1], False
        if be.iterative and x.shape == (self.problem.n,) and np.isfinite(x).all():
            tried: set[bytes] = set()
            for tol in POLISH_TOLS:  # exact on the answer's active set, if it is one
                xp = self._polish(x, A, r, lower, upper, tol, tried)
                if xp is not None:
                    return xp, A @ xp - r, True
        return ans

    def _polish(self, x: np.ndarray, A: np.ndarray, r: np.ndarray, lower: np.ndarray,
                upper: np.ndarray, tol: float = 1e-7,
                tried: set[bytes] | None = None) -> np.ndarray | None:
        """The exact optimum on the active set read from an approximate answer ``x`` =
        [dq; s+; s-] (an iterative backend's), or None if that active set does not satisfy
        the KKT conditions (:meth:`_polish_dq`). The compiled kernel (when built) takes the
        same decision (non-finite inputs: the reference below)."""
        if self._k is not None:
            ans = self._k.polish_x(x, A, r, lower, upper, self._c_dq, tol, tried, self._G,
                                   self._h)
            if ans is not None:
                return None if ans is False else ans
        n, m = self.n, self.m
        dq = x[:n]
        sl = np.empty(m)
        sl[self.order] = x[n:n + m] - x[n + m:]
        return self._polish_dq(dq, sl, A @ dq - r, A, r, lower, upper, tol, tried)

    def _polish_dq(self, dq, sl, e, A, r, lower, upper, tol, tried) -> np.ndarray | None:
        """The exact optimum on the active set read from dq (n,), the rows' slacks
        sl = s+ - s- (m,) and residuals e = A dq - r (m,), caller's order; None if it is not a
        KKT point of the full QP, or (``tried`` not None) if the same set was tried before.

        From dq: joints within ``tol`` of a bound are fixed there; a row with |s| below
        tol holds (a dq = r, a bounded row at r +- beta when there), otherwise it is
        relaxed with the sign of s and enters the cost as w sigma e + (w eps/2 + q) e^2
        (e = a dq - r - sigma beta); soft rows enter as q e^2. The equality-constrained QP
        on that set (held rows, held G rows, fixed joints: M x = t) is solved exactly (one
        LU solve of its KKT system), then accepted only if it is a KKT point of the full QP
        (:meth:`_is_kkt`). The masks and the per-row numbers are Python lists (m and n are
        a handful: a numpy call per mask costs more than the loop); every float is computed
        with the same IEEE operations as the whole-array form, so the answer is the same.

        The compiled kernel (when built) takes the same decision (its ``tried`` keys are
        bytes, not these tuples; docs/compiled-step.md); on non-finite inputs it hands the
        call, ``tried`` untouched, to the reference below.
        """
        if self._k is not None:
            ans = self._k.polish_dq(dq, sl, e, A, r, lower, upper, self._c_dq, tol, tried,
                                    self._G, self._h)
            if ans is not None:
                return None if ans is False else ans
        act = self._active_set(dq, sl, e, lower, upper, tol, tried)
        return None if act is None else self._on_set(act, A, r, lower, upper)

    def _on_set(self, act, A, r, lower, upper) -> np.ndarray | None:
        """The exact optimum on the active set ``act`` (:meth:`_active_set`'s tuple) if it is
        a KKT point of the full QP, else None (:meth:`_polish_dq`)."""
        pt = self._set_point(act, A, r, lower, upper)
        return pt[0] if pt is not None and self._point_is_kkt(act, pt, A, r, lower, upper) \
            else None

    def _set_point(self, act, A, r, lower, upper) -> tuple | None:
        """The equality-constrained QP on the active set ``act`` solved exactly (one LU solve
        of its KKT system): (x, multipliers, held rows, G rows held, fixed joints, the fixed
        joints' multiplier scale), or None if the system is singular or has more rows than
        unknowns."""
        codes, lo_fix, hi_fix, g_held = act
        n, m = self.n, self.m
        lin, wk = self._cost_terms(codes, r.tolist())
        H = (A.T * np.array(wk)) @ A  # soft and relaxed rows: k2/2 e^2
        H.flat[::n + 1] += self._wdq
        g = self._c_dq + A.T @ np.array(lin)
        lo_l, up_l = lower.tolist(), upper.tolist()
        fix = [j for j in range(n) if lo_fix[j] or hi_fix[j]]
        xb = [lo_l[j] if lo_fix[j] else up_l[j] for j in fix]
        held = [i for i in range(m) if 2 <= codes[i] <= 3]
        rl, bl = r.tolist(), self._beta_c
        t = [rl[i] + (bl[i] if codes[i] == 3 else -bl[i]) for i in held]
        gi = [] if g_held is None else [i for i, v in enumerate(g_held) if v]
        if gi:
            hl = self._h.tolist()
            t += [hl[i] for i in gi]
            M = np.concatenate((A[held], self._G[gi], self._eye[fix]))
        else:
            M = np.concatenate((A[held], self._eye[fix]))
        x, lam = self._kkt_solve(H, g, M, t + xb)
        if x is None:
            return None
        if fix:
            x[fix] = xb  # exactly at the bound
        return x, lam.tolist(), held, gi, fix, 1e-9 * (1.0 + float(np.abs(g).max()))

    def _point_is_kkt(self, act, pt, A, r, lower, upper) -> bool:
        """:meth:`_set_point`'s point ``pt`` on the set ``act`` is a KKT point of the full QP."""
        codes, lo_fix, hi_fix, _ = act
        x, lam, held, gi, fix, scale = pt
        return (self._multipliers_ok(lam, codes, held, len(gi), fix, lo_fix, hi_fix, scale)
                and self._is_kkt(x, codes, A, r, lower, upper))

    def _exchange(self, act, pt, A, r, lower, upper) -> tuple | None:
        """The set that the point ``pt`` of ``act`` (not a KKT point) points to, or None if
        it is ``act`` itself. Every constraint whose test failed is exchanged at once (the
        primal-dual active-set rule; docs/qp.md, "The warm set"): a held row whose multiplier
        leaves [-w, w] is relaxed on the side the multiplier pushes (one-sided at a bounded
        row's edge: a multiplier of the wrong sign moves the row inside its range); a
        relaxed row on the wrong side, or an inactive bounded row out of its range, is held
        (at the edge it crossed); a held G row with mu < 0 is dropped, an unheld one that
        x breaks is held (never one of vanishing norm); a fixed joint whose multiplier has
        the wrong sign is freed, a free joint out of the box is fixed at the bound it
        crossed. The tests are :meth:`_multipliers_ok`'s and :meth:`_is_kkt`'s."""
        codes, lo_fix, hi_fix, g_held = act
        x, lam, held = pt[0], pt[1], pt[2]
        added: list[tuple[float, int]] = []  # hard constraints added: (violation, j or -1 - i)
        new = self._exchange_rows(codes, lam, (A @ x - r).tolist())
        lo_new, hi_new = self._exchange_joints(act, pt, lower, upper, added)
        g_new = self._exchange_g(act, pt, added)
        self._fit(new, held, lam, lo_new, hi_new, g_new, added)
        out = (new, lo_new, hi_new, g_new)
        return None if out == (list(codes), list(lo_fix), list(hi_fix), g_held) else out

    def _exchange_rows(self, codes, lam, v) -> list[int]:
        """:meth:`_exchange`'s row codes from the held rows' multipliers ``lam`` (in row
        order first) and the residuals ``v`` (m,) of the set's point."""
        l1, beta = self._l1_c, self._beta_c
        new = list(codes)
        k = 0
        for i, c in enumerate(codes):
            b = beta[i]
            if c == 2 or c == 3:
                lm = lam[k]
                k += 1
                if c == 2 and lm > l1[i]:
                    new[i] = 4
                elif (c == 3 or b == 0.0) and lm < -l1[i]:
                    new[i] = 5
                elif b > 0.0 and (lm < 0.0 if c == 2 else lm > 0.0):
                    new[i] = 1
            elif c == 1 and abs(v[i]) > b:
                new[i] = 3 if v[i] > 0.0 else 2
            elif (c == 4 and -v[i] < b) or (c == 5 and v[i] < b):
                new[i] = 3 if (c == 5 and b > 0.0) else 2
        return new

    def _exchange_joints(self, act, pt, lower, upper, added) -> tuple[list, list]:
        """:meth:`_exchange`'s fixed joints (at lower, at upper); the joints it fixes are
        appended to ``added``."""
        _, lo_fix, hi_fix, _ = act
        x, lam, held, gi, fix, scale = pt
        lo_new, hi_new = list(lo_fix), list(hi_fix)
        o = len(held) + len(gi)
        for kk, j in enumerate(fix):
            nu = lam[o + kk]
            if lo_fix[j] and not hi_fix[j] and nu < -scale:
                lo_new[j] = False
            elif hi_fix[j] and not lo_fix[j] and nu > scale:
                hi_new[j] = False
        for j, (xj, lo, up) in enumerate(zip(x.tolist(), lower.tolist(), upper.tolist())):
            if not (lo_fix[j] or hi_fix[j]):
                lo_new[j], hi_new[j] = xj < lo, xj > up
                if xj < lo or xj > up:
                    added.append((max(lo - xj, xj - up), j))
        return lo_new, hi_new

    def _exchange_g(self, act, pt, added) -> list | None:
        """:meth:`_exchange`'s held G rows; the rows it holds are appended to ``added``."""
        g_held = act[3]
        if g_held is None:
            return None
        x, lam, held, gi = pt[:4]
        g_new = list(g_held)
        for kk, i in enumerate(gi):
            if lam[len(held) + kk] > 0.0:
                g_new[i] = False
        ok = self._g_usable().tolist()
        for i, d in enumerate(self._g_excess(x).tolist()):
            if not g_held[i] and ok[i] and d > ROW_TOL:
                g_new[i] = True
                added.append((d, -1 - i))
        return g_new

    def _fit(self, new, held, lam, lo_fix, hi_fix, g_held, added) -> None:
        """The exchanged set with more held rows, held G rows and fixed joints than joints
        (its KKT system would be singular) made to fit, in place: first the rows held before
        the exchange are relaxed, one at a time, least L1 weight first and among those the
        multiplier nearest its weight first, on the side the multiplier pushes; if the hard
        constraints alone are too many, only the most violated of those just ``added``
        ((violation, joint j or G row -1 - i)) are kept, as many as fit."""
        na = (sum(2 <= c <= 3 for c in new) + sum(a or b for a, b in zip(lo_fix, hi_fix))
              + (sum(g_held) if g_held else 0))
        if na <= self.n:
            return
        l1 = self._l1_c
        cand = [(l1[i], -abs(lam[k]) / l1[i], i, lam[k]) for k, i in enumerate(held)
                if 2 <= new[i] <= 3]
        for _, _, i, lm in sorted(cand)[:na - self.n]:
            new[i] = 4 if lm > 0.0 else 5
            na -= 1
        for _, j in sorted(added)[:max(na - self.n, 0)]:  # the least violated are dropped
            if j >= 0:
                lo_fix[j] = hi_fix[j] = False
            else:
                g_held[-1 - j] = False

    def _cost_terms(self, codes, rl):
        """The linear term (m,) and the e^2 weights (m,) of the rows in the polish's cost:
        soft rows (code 0) -k2 r and k2, relaxed rows (code 4: below, 5: above their range)
        l1 sigma - k2 (r + sigma beta) and k2, the others 0."""
        lin, wk = [0.0] * self.m, [0.0] * self.m
        for i, c in enumerate(codes):
            if c == 0:
                lin[i], wk[i] = self._neg_k2_c[i] * rl[i], self._k2_c[i]
            elif c >= 4:
                s = 1.0 if c == 5 else -1.0
                k2 = self._k2_c[i]
                lin[i], wk[i] = self._l1_c[i] * s - k2 * (rl[i] + s * self._beta_c[i]), k2
        return lin, wk

    def _multipliers_ok(self, lam, codes, held, n_g, fix, lo_fix, hi_fix, scale) -> bool:
        """The multiplier intervals: held rows |lambda| <= w (one-sided at a bounded row's
        edge), G rows lambda = -mu <= 0, fixed joints nu >= 0 at lower, <= 0 at upper (to
        ``scale``). A NaN fails every comparison, as in the whole-array test."""
        l1, beta = self._l1_c, self._beta_c
        for k, i in enumerate(held):
            lo = 0.0 if (beta[i] > 0.0 and codes[i] != 3) else -l1[i]
            hi = 0.0 if codes[i] == 3 else l1[i]
            if not (lam[k] >= lo and lam[k] <= hi):
                return False
        o = len(held)
        for k in range(o, o + n_g):
            if not (lam[k] >= -INF and lam[k] <= 0.0):
                return False
        o += n_g
        for k, j in enumerate(fix):
            v = lam[o + k]
            if not (v >= (-scale if lo_fix[j] else -INF) and v <= (scale if hi_fix[j] else INF)):
                return False
        return True

    def _active_set(self, dq, sl, e, lower, upper, tol, tried):
        """The active set of :meth:`_polish_dq` as (row codes, joints at their lower bound,
        at their upper bound, G rows held or None), or None if ``tried`` (not None) holds it
        already (it is then added). Row codes: 0 soft, 1 an inactive bounded row (inside its
        range by tol), 2 held (at its lower edge if bounded), 3 held at a bounded row's upper
        edge, 4 relaxed below, 5 relaxed above."""
        tl = tol
        sll = sl.tolist() if isinstance(sl, np.ndarray) else sl
        codes = []
        for v, s, b, soft in zip(e.tolist(), sll, self._beta_c, self._soft_c):
            if soft:
                codes.append(0)
            elif b > 0.0 and abs(v) < b - tl:
                codes.append(1)
            elif abs(s) <= tl:
                codes.append(3 if (b > 0.0 and v > 0) else 2)
            else:
                codes.append(5 if s > 0 else 4)
        lo_fix = [d <= lo + tl for d, lo in zip(dq.tolist(), lower.tolist())]
        hi_fix = [d >= up - tl for d, up in zip(dq.tolist(), upper.tolist())]
        g_held = None
        if self._G is not None:  # a row of vanishing norm (a damper whose distance does not
            # move with dq) is never read as held: it would make the KKT system singular
            g_held = ((self._G @ dq >= self._h - tl) & self._g_usable()).tolist()
        if tried is not None:
            key = (tuple(codes), tuple(lo_fix), tuple(hi_fix),
                   None if g_held is None else tuple(g_held))
            if key in tried:
                return None
            tried.add(key)
        return codes, lo_fix, hi_fix, g_held

    def _kkt_solve(self, H, g, M, t):
        """(x, lambda) of min 1/2 x^T H x + g^T x s.t. M x = t (H x + g = M^T lambda): one LU
        solve of the KKT system; (None, None) if singular or more rows than unknowns."""
        n, na = self.n, M.shape[0]
        if na > n:
            return None, None
        K = np.zeros((n + na, n + na))
        K[:n, :n] = H
        K[:n, n:] = -M.T
        K[n:, :n] = M
        rhs = np.empty(n + na)
        np.negative(g, out=rhs[:n])
        rhs[n:] = t
        anorm = float(np.abs(K).sum(axis=0).max())  # the 1-norm, for the condition estimate
        lu, piv, info = lapack.dgetrf(K, overwrite_a=1)
        if info != 0:
            return None, None
        rcond, info = lapack.dgecon(lu, anorm)
        if info != 0 or not rcond > KKT_RCOND_MIN:  # numerically singular: LAPACK's answer
            return None, None  # would be a point off the optimum (tests/test_qp_polish.py)
        sol, info = lapack.dgetrs(lu, piv, rhs)
        if info != 0:
            return None, None
        return sol[:n], sol[n:]

    def _is_kkt(self, x, codes, A, r, lower, upper) -> bool:
        """The rest of the KKT test of a polished point (the multipliers are tested in
        :meth:`_polish_dq`): finite, in the box, G dq <= h, relaxed rows on the side
        assumed, inactive bounded rows inside their range."""
        for v, lo, up in zip(x.tolist(), lower.tolist(), upper.tolist()):
            if not (math.isfinite(v) and v >= lo and v <= up):
                return False
        if self._G is not None and self._g_violation(x) > ROW_TOL:
            return False
        for v, b, c in zip((A @ x - r).tolist(), self._beta_c, codes):
            if c >= 4 and (1.0 if c == 5 else -1.0) * v < b:  # on the side assumed
                return False
            if c == 1 and abs(v) > b:
                return False
        return True

    def _check(self, x: np.ndarray, A: np.ndarray, r: np.ndarray, lower: np.ndarray,
               upper: np.ndarray) -> tuple[np.ndarray, np.ndarray] | str:
        """(dq projected on the box, residual A dq - r) if ``x`` is finite, in the box to
        BOX_TOL and its rows hold as claimed (a dq - r = s+ - s-, or within +-beta) to
        ROW_TOL (1 + max|r|); else why not. The compiled kernel (when built) accepts the
        same answers; what it does not accept, the reference below decides and words."""
        if self._k is not None:
            ans = self._k.check(x, A, r, lower, upper, self._G, self._h)
            if ans is not None:
                return ans
        return self._check_reference(x, A, r, lower, upper)

    def _check_reference(self, x: np.ndarray, A: np.ndarray, r: np.ndarray,
                         lower: np.ndarray, upper: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray] | str:
        """:meth:`_check` in numpy (the reference)."""
        n, m = self.n, self.m
        if x.shape != (n + 2 * m,) or not math.isfinite(float(x.sum())):
            return "not finite"
        dq = x[:n]
        out = max(float(np.max(dq - upper)), float(np.max(lower - dq)),
                  float(-x[n:].min()) if m else 0.0, 0.0)
        if out > BOX_TOL:
            return f"outside the box by {out:.2e}"
        dq = np.minimum(np.maximum(dq, lower), upper) if out > 0.0 else dq.copy()
        if self._G is not None:
            g_out = self._g_violation(dq)
            if g_out > ROW_TOL:
                return f"G dq <= h violated (relative {g_out:.2e})"
        if not m:
            return dq, np.zeros(0)
        res = A @ dq - r
        s = x[n:n + m] - x[n + m:]
        if self._perm is not None:
            s_c = np.empty(m)
            s_c[self.order] = s  # caller's order
            s = s_c
        if self._bnd.size:
            err = np.abs(res - s)
            b = self._bnd_sl  # elementwise: a slice where the rows are consecutive
            err[b] = np.maximum(np.abs(res[b]) - self._beta_b - np.abs(s[b]), 0.0)
            worst = float(err.max())
        else:
            worst = float(np.abs(res - s).max())
        worst /= 1.0 + float(np.abs(r).max())
        if worst > ROW_TOL:
            return f"rows not as claimed (relative error {worst:.2e})"
        return dq, res

    def _g_excess(self, dq: np.ndarray) -> np.ndarray:
        """(k,) G dq - h relative to 1 + max |h| (finite entries)."""
        h = self._h
        hf = np.abs(h[np.isfinite(h)])
        return (self._G @ dq - h) / (1.0 + (hf.max() if hf.size else 0.0))

    def _g_violation(self, dq: np.ndarray) -> float:
        """Largest (G dq - h)_+ relative to 1 + max |h| (finite entries)."""
        return max(0.0, float(np.max(self._g_excess(dq))))

    def _g_usable(self) -> np.ndarray:
        """(k,) the G rows that may be held: not of vanishing norm (G_ROW_NORM_MIN, relative
        to the largest row and at least 1)."""
        norm = np.abs(self._G).max(axis=1)
        return norm > G_ROW_NORM_MIN * max(1.0, float(norm.max()))

    def _status(self, res: np.ndarray) -> tuple[StepStatus, str]:
        """From the residuals (m,): tracking relaxed beats torque relaxed (the reaction-torque
        or an actuator row) beats optimal; the reason names the relaxed tracking or torque
        rows, and relaxed actuator rows in either case."""
        if self._k is not None:  # compiled: None when no row is relaxed
            w = self._k.status(res)
            return (StepStatus.OPTIMAL, "") if w is None else self._status_of(*w)
        worst = [0.0, 0.0, 0.0, 0.0]  # by kind: soft (unused), track, torque, actuator
        for e, b, kind in zip(res.tolist(), self._beta_c, self._kind_c):
            x = abs(e) - b
            if x > worst[kind]:
                worst[kind] = x
        return self._status_of(worst[1], worst[2], worst[3])

    @staticmethod
    def _status_of(track: float, torque: float, actuator: float) -> tuple[StepStatus, str]:
        """The status and reason of :meth:`_status` from the worst excess per row kind."""
        worst = (0.0, track, torque, actuator)
        why = []
        if worst[1] > STATUS_TOL:
            why.append(f"tracking relaxed (residual {worst[1]:.3g})")
        if worst[3] > STATUS_TOL:
            why.append(f"actuator rows relaxed (excess {worst[3]:.3g} N m)")
        if worst[2] > STATUS_TOL and worst[1] <= STATUS_TOL:  # as before: the top kind
            why.append(f"torque rows relaxed (excess {worst[2]:.3g} kg m^2/s)")
        if not why:
            return StepStatus.OPTIMAL, ""
        status = (StepStatus.TRACKING_RELAXED if worst[1] > STATUS_TOL
                  else StepStatus.TORQUE_RELAXED)
        return status, "; ".join(why)
