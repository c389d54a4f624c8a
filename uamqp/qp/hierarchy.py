"""The step's QP for the iterative backends (ProxQP, OSQP; docs/qp.md, "The hierarchy"),
in two modes over the same rows, box, G rows and statuses as the single exact-penalty QP of
:mod:`uamqp.qp.formulation`. Mode ``levels``, the strict row levels:

    actuator rows (if any), then
    level 1  tracking rows        min  sum_i (|e_i| + eps/2 e_i^2) + f(dq) / w_track
    level 2  hard/bounded torque  min  sum_i (|e_i - clip(e_i, +-beta_i)| + eps/2 (.)^2)
                                       + f(dq) / w_tau
             (tracking rows kept within their level-1 residual)

with f(dq) = 1/2 dq^T W dq + c^T dq + sum_soft q_i e_i^2; mode ``one``: every row in one
level, i.e. the one QP divided by its largest row weight (slacks 1 and w_i / w_max, dq
W / w_max). Every level is subject to the viable box and G dq <= h; e_i = a_i dq - r_i,
written with one pair of slacks per row (e_i = s+ - s-, s+- >= 0). A row of an earlier
level is kept as the two-sided row |a_i dq - r_i| <= rho_i, rho_i = max(|e_i(dq_L)|,
beta_i) + SLAB_TOL, with e_i(dq_L) computed at that level's own (box-projected) answer: that
answer satisfies it, so every level is feasible by construction, whatever the backend's
accuracy.

A row level is the one QP divided by its rows' L1 weight w_L (rows of other weights keep
their ratio to w_L), with the later levels' rows left out and the earlier ones as slabs:
its weights are of order 1 (slacks: 1 and eps, dq: W / w_L), and the last row level *is*
the one QP wherever the tracking optimum does not depend on the torque rows (w_track
exact against w_tau), so its answer's active set is the one QP's (the caller certifies it).
Where tracking relaxes and trades against strong torque or effort rows (a collision damper
binds on ``spatial/arm7_rotor_strike``: |a| of the torque rows ~ 100x the tracking ones
against w_tau / w_track = 1e-2) the lexicographic answer is another point (0.1 rad/s away,
another active set): the caller's certificate fails, and the one-QP mode answers that step
(:meth:`HierarchyQp.finish`) and, once certified (:meth:`HierarchyQp.certified`), the
following ones (docs/qp.md for the figures). A step tries the one QP first by default
(``HierarchyQp(first="one")``: one backend solve), and the row levels where its answer is
not certified. A mode whose answer is not certified never becomes the next step's first
try."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from uamqp.qp.backends import QpBackend
from uamqp.qp.problem import QpProblem

SLAB_TOL = 1e-10  # relative (1 + |r_i|): how much an earlier level's residual may grow
INF = math.inf
LEVELS, ONE = "levels", "one"  # HierarchyQp.mode: the strict row levels, or the one QP


def _index(rows: Sequence[int]) -> slice | np.ndarray:
    """``rows`` as a slice where they are consecutive (a view, no copy), else an index array."""
    rows = list(rows)
    if rows and rows == list(range(rows[0], rows[0] + len(rows))):
        return slice(rows[0], rows[0] + len(rows))
    return np.array(rows, dtype=np.intp)


class _Level:
    """One level: its own rows (with slacks), the earlier levels' rows as slabs, the G rows
    (room ``max_ineq``), over a fixed-size :class:`QpProblem` with one persistent backend.
    Every step's numbers are written in place into views fixed here (no per-step arrays
    but the row copies numpy makes for a non-consecutive row index)."""

    def __init__(self, n: int, own: Sequence[int], prior: Sequence[int], beta: np.ndarray,
                 l1: np.ndarray, eps: float, mu: float, max_ineq: int,
                 factory: Callable[[QpProblem, int | None], QpBackend],
                 max_iter: int | None) -> None:
        self.n, self.own, self.prior = n, list(own), list(prior)
        self.mu = mu  # f's weight: 1 / w_L (the one QP divided by w_L, docs/qp.md), 1 last
        k = len(self.own)
        self.eq = [i for i in self.own if beta[i] == 0.0]
        self.bnd = [i for i in self.own if beta[i] > 0.0]
        self.k, self.max_ineq = k, max_ineq
        self.problem = p = QpProblem(n + 2 * k, len(self.eq),
                                     len(self.bnd) + len(self.prior) + max_ineq)
        self.beta_b = beta[self.bnd]
        # the rows as slices where consecutive (a list index is converted on every use)
        self.own_i, self.eq_i, self.bnd_i, self.prior_i = (
            _index(v) for v in (self.own, self.eq, self.bnd, self.prior))
        self.beta_o = beta[self.own_i].copy()
        for j in range(k):  # slack columns of the own rows (eq, then bnd): a dq - s+ + s-
            p.Ad[j, n + j] = -1.0
            p.Ad[j, n + k + j] = 1.0
        p.lower[n:] = 0.0
        p.upper[n:] = INF
        # the own rows' L1 weights relative to the level's largest (all 1 in practice)
        rel = l1[self.eq + self.bnd] / l1[self.own].max() if k else np.ones(0)
        self.diag = np.zeros(n + 2 * k)
        self.diag[n:] = eps * np.tile(rel, 2)
        self.c = np.zeros(n + 2 * k)
        self.c[n:] = np.tile(rel, 2)
        me, nb, o_g = len(self.eq), len(self.bnd), len(self.bnd) + len(self.prior)
        self._o_g = o_g
        p.l[o_g:] = -INF
        p.u[o_g:] = INF
        # the views the step writes into
        self._me, self._nb, self._np = me, nb, len(self.prior)
        self._P_dq, self._c_dq = p.P[:n, :n], p.c[:n]
        self._A_eq, self._b_lo = p.Ad[:me, :n], p.bl[p.n:p.n + me]
        self._C_b, self._u_b, self._l_b = p.C[:nb, :n], p.u[:nb], p.l[:nb]
        self._C_p, self._u_p, self._l_p = p.C[nb:o_g, :n], p.u[nb:o_g], p.l[nb:o_g]
        self._C_g, self._u_g = p.C[o_g:, :n], p.u[o_g:]
        self._up, self._lo = p.upper[:n], p.lower[:n]
        self._g_rows = 0
        self._P_of = None  # the P_dq and mu last written (P is rewritten only if they change)
        self._mu_of = math.nan
        self.solved = False
        self.backend = factory(p, max_iter)

    def write(self, A, r, lower, upper, P_dq, c_dq, rho, G, h) -> None:
        """The step's numbers; rho: (m,) half-widths of the earlier levels' rows."""
        p, mu = self.problem, self.mu
        if P_dq is not self._P_of or mu != self._mu_of:  # in place (the slack block is fixed)
            if self._P_of is None:
                p.set_objective(np.diag(self.diag).ravel(), self.c)
            np.multiply(P_dq, mu, out=self._P_dq)
            p.P_version += 1
            self._P_of, self._mu_of = P_dq, mu
        np.multiply(c_dq, mu, out=self._c_dq)
        if self._me:
            self._A_eq[:] = A[self.eq_i]
            p.b[:] = r[self.eq_i]
            self._b_lo[:] = p.b
        if self._nb:
            rb = r[self.bnd_i]
            self._C_b[:] = A[self.bnd_i]
            np.add(rb, self.beta_b, out=self._u_b)
            np.subtract(rb, self.beta_b, out=self._l_b)
        if self._np:
            q = self.prior_i
            rq, hq = r[q], rho[q]
            self._C_p[:] = A[q]
            np.add(rq, hq, out=self._u_p)
            np.subtract(rq, hq, out=self._l_p)
        g = 0 if G is None else G.shape[0]
        if g:
            self._C_g[:g] = G
            self._u_g[:g] = h
        if g < self._g_rows:  # the rows of the last step's G not written now: 0 <= inf
            self._C_g[g:self._g_rows] = 0.0
            self._u_g[g:self._g_rows] = INF
        self._g_rows = g
        self._up[:] = upper
        self._lo[:] = lower

    def solve(self, lower, upper) -> tuple[np.ndarray | None, str]:
        """The level's dq (projected on the box) or None and why. An iterate the backend
        does not call converged is used as it is: the next levels keep this answer's own
        residuals (feasible by construction) and the step's answer is certified at the end
        (a KKT point of the one QP), so accuracy here decides only whether that succeeds."""
        x, why = self.backend.solve()
        if x is None:
            return None, why
        x = np.asarray(x, dtype=float)
        if not np.isfinite(x).all():  # a NaN iterate would seed every later warm start:
            self.backend.reset()         # the workspace is rebuilt on the next solve
            return None, "not finite"
        dq = np.maximum(x[:self.n], lower)  # the slabs are taken here
        np.minimum(dq, upper, out=dq)
        return dq, why


class HierarchyQp:
    """The two modes of the module docstring for one row layout: :attr:`levels` (the row
    levels, in order) and :attr:`one` (the one QP as one level), each level with its own
    persistent backend; :attr:`mode` is tried first on each step: the last one the caller
    certified (:meth:`certified`), ``first`` on the first step and after :meth:`reset`. The
    default first mode is the one QP: one backend solve where the row levels take two or
    three, and its answer is the one QP's wherever the backend converges (docs/qp.md, "The
    one QP first").

    Args:
        n: arm DOF; beta: (m,) half-widths of the rows (0: equality); kinds: (m,) 1
        tracking, 2 hard/bounded torque, 3 actuator (bounded, weighted above tracking:
        their own first level), 0 soft; quad: (m,) soft weights q_i; weights:
        (n,) diag(W); eps: slack regularisation; factory: the backend; max_iter: its cap
        (None: the backend's own); max_ineq:
        room for G rows; l1: (m,) the rows' exact-penalty weights w_i (> 0 on tracking and
        hard/bounded torque rows; a level's f weight is 1 / max of its rows' w_i);
        first: the mode of the first step and after :meth:`reset`, ``"one"`` or
        ``"levels"``.
    """

    def __init__(self, n: int, beta: Sequence[float], kinds: Sequence[int],
                 quad: Sequence[float], weights: np.ndarray, eps: float,
                 factory: Callable[[QpProblem, int | None], QpBackend], max_iter: int | None,
                 max_ineq: int = 0, *, l1: Sequence[float], first: str = ONE) -> None:
        if first not in (LEVELS, ONE):
            raise ValueError(f"HierarchyQp first mode {first!r}: one of {LEVELS!r}, {ONE!r}")
        self.n, self.beta = n, np.asarray(beta, float)
        self.l1 = np.asarray(l1, float)
        kinds = list(kinds)
        self.track = [i for i, k in enumerate(kinds) if k == 1]
        self.torque = [i for i, k in enumerate(kinds) if k == 2]
        self.actuator = [i for i, k in enumerate(kinds) if k == 3]  # a level before tracking
        self.soft = np.array([i for i, k in enumerate(kinds) if k == 0], int)
        self.q2 = 2.0 * np.asarray(quad, float)[self.soft] if self.soft.size else np.zeros(0)
        self.W = np.diag(np.asarray(weights, float))
        self._rho = np.zeros(self.beta.size)  # the row half-widths of the earlier levels
        self.eps, self.factory, self.max_iter = eps, factory, max_iter
        self.max_ineq = -1
        self._held = False  # the last step's earlier row levels held (they may be skipped)
        self._extra_its = 0.0
        self.first = first
        self.mode = first  # the first try of a step (the last certified mode)
        self._ran = first  # the mode that gave the last answer (certified() keeps it)
        self.resize(max_ineq)

    def resize(self, max_ineq: int) -> None:
        """(Re)build the levels with room for ``max_ineq`` G rows (new workspaces)."""
        if max_ineq == self.max_ineq:
            return
        self.max_ineq = max_ineq
        levels, prior = [], []
        for own in (self.actuator, self.track, self.torque):
            if own:
                levels.append(self._new_level(own, list(prior)))
                prior += own
        self.levels = levels
        rows = sorted(prior)
        self.one = self._new_level(rows, [])  # the one QP divided by its largest w_i
        self._all = (*levels, self.one)
        self._tried: list[str] = []

    def _new_level(self, own: list[int], prior: list[int]) -> _Level:
        mu = 1.0 / float(self.l1[own].max()) if own else 1.0
        return _Level(self.n, own, prior, self.beta, self.l1, self.eps, mu, self.max_ineq,
                      self.factory, self.max_iter)

    def reset(self) -> None:
        for lv in self._all:
            lv.backend.reset()
        self._held = False
        self.mode = self._ran = self.first

    @property
    def iterations(self) -> float:
        """The levels' iterations of the last solve, summed (a skipping attempt's too)."""
        return self._extra_its + float(sum(lv.backend.iterations
                                           for lv in self._all if lv.solved))

    def solve(self, A, r, lower, upper, c_dq, G, h) -> tuple[np.ndarray | None, str]:
        """dq (n,) of the current mode (:attr:`mode`: the row levels, or the one QP as one
        level), or, where that mode gives none, of the other; None and why if neither does.
        :meth:`finish` then answers the same step by the mode not tried yet; the caller
        tells which answer it certified (:meth:`certified`)."""
        P_dq, c = self.W, c_dq
        if self.soft.size:  # f's soft rows: q (a dq - r)^2
            As = A[self.soft]
            P_dq = self.W + (As.T * self.q2) @ As
            c = c_dq - As.T @ (self.q2 * r[self.soft])
        self._step = (A, r, lower, upper, P_dq, c, G, h)
        self._tol = SLAB_TOL * (1.0 + np.abs(r))  # how much a kept row's residual may grow
        self._extra_its = 0.0
        for lv in self._all:
            lv.solved = False
        self._tried = []
        dq, why = self._run(self.mode)
        if dq is None:
            first = why
            dq, why = self.finish()
            if dq is None:
                return None, f"{first}; {why}"
        return dq, why

    def finish(self) -> tuple[np.ndarray | None, str]:
        """The same step by the mode not tried yet (the answer of the tried one was not a KKT
        point of the one QP, or there was none); it becomes :attr:`mode`, the next steps'
        first try, only if the caller certifies its answer (:meth:`certified`). None and why
        if both were tried."""
        rest = [m for m in (LEVELS, ONE) if m not in self._tried]
        if not rest:
            return None, "both the row levels and the one QP were tried"
        return self._run(rest[0])

    def certified(self) -> None:
        """The caller certified the last answer (:meth:`solve`'s or :meth:`finish`'s) as the
        one QP's optimum: its mode is the next steps' first try. Without this call the mode
        stays: a mode whose answers are not certified (OSQP's row levels on the spatial
        steps, docs/qp.md) is not tried first again."""
        self.mode = self._ran

    def _run(self, mode: str) -> tuple[np.ndarray | None, str]:
        self._tried.append(mode)
        self._ran = mode if self.levels else ONE
        if not self.levels:  # no row levels: the one QP is the only mode
            self._tried.append(ONE)
        if mode == ONE or not self.levels:
            return self._level(-1, self.one)
        return self._row_levels()

    def _row_levels(self) -> tuple[np.ndarray | None, str]:
        """The strict chain: each row level with the earlier ones' rows as slabs."""
        last = len(self.levels) - 1  # the last row level
        if self._held and last > 0:
            dq = self._skip_to_last_row_level(last)
            if dq is not None:
                return dq, "solved"
        held, rho, tol = True, self._rho, self._tol
        for j, lv in enumerate(self.levels):
            dq, why = self._level(j, lv)
            if dq is None:
                return None, why
            if j < last:  # held: |e_i| <= beta_i (its slab at beta_i + SLAB_TOL (1 + |r_i|))
                o = lv.own_i
                held = held and bool((rho[o] <= lv.beta_o + 2.0 * tol[o]).all())
        self._held = held
        return dq, "solved"

    def _skip_to_last_row_level(self, last: int) -> np.ndarray | None:
        """The last row level with every earlier level's rows held (|e_i| <= beta_i + SLAB_TOL
        (1 + |r_i|)), where they held on the last step: if the backend solves it, each earlier
        level's least violation phi = 0 is proven (this answer meets it) and the slabs are the
        ones the earlier levels would have given; else None (the levels then run in full,
        this attempt's iterations counted)."""
        for lv in self.levels[:last]:
            o = lv.own_i
            self._rho[o] = lv.beta_o + self._tol[o]
        lv = self.levels[last]
        dq, why = self._level(last, lv)
        if dq is not None and why == "solved":
            return dq
        self._extra_its = float(lv.backend.iterations)
        lv.solved = False
        self._held = False
        return None

    def _level(self, j: int, lv: _Level) -> tuple[np.ndarray | None, str]:
        A, r, lower, upper, P_dq, c, G, h = self._step
        lv.write(A, r, lower, upper, P_dq, c, self._rho, G, h)
        dq, why = lv.solve(lower, upper)
        lv.solved = True
        if dq is None:
            where = "the one QP" if j < 0 else f"row level {j + 1} of {len(self.levels)}"
            return None, f"{where}: {why}"
        if lv.k:  # the level's own rows are kept at its answer's residuals
            o = lv.own_i
            e = A[o] @ dq
            e -= r[o]
            np.abs(e, out=e)
            np.maximum(e, lv.beta_o, out=e)
            e += self._tol[o]
            self._rho[o] = e
        return dq, why
