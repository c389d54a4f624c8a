"""One adapter per QP backend. Each adapter is bound to one :class:`QpProblem` of fixed
dimensions, reads its arrays (filled in place by the controller) and returns
``(x or None, solver status string)``. Persistent adapters build the solver workspace on the
first call and only update numbers afterwards, warm-starting from the previous solution.

=============  ==========  ==========  ==================================================
backend        persistent  warm start  tolerances
=============  ==========  ==========  ==================================================
proxqp         yes         yes         eps_abs 1e-10, eps_rel 0, max_iter = max_iter,
                                       eps_primal_inf = eps_dual_inf = 1e-12
osqp           yes         yes         eps_abs = eps_rel = 1e-9, polishing, max_iter 20 x
daqp           no (dense)  no          primal_tol 1e-10 (active set: exact to round-off)
quadprog       no (dense)  no          Goldfarb-Idnani (exact to round-off)
qpsolvers:<s>  no          no          the solver's defaults through qpsolvers.solve_problem
=============  ==========  ==========  ==================================================

The controller checks every answer (finite, inequalities and equalities to tolerance), so a
loose "solved" never passes as a step.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from uamqp.qp.problem import QpProblem

_BIG = 1e20  # stands in for an infinite bound where a solver wants finite numbers


class QpBackend(ABC):
    """Adapter of one solver to one fixed-size :class:`QpProblem`."""

    name = ""
    persistent = False
    warm_start = False

    def __init__(self, problem: QpProblem, max_iter: int = 200) -> None:
        self.problem = problem
        self.max_iter = max_iter

    def reset(self) -> None:
        """Drop warm-start information (a new run starts); stateless backends keep none."""
        return None

    @abstractmethod
    def solve(self) -> tuple[np.ndarray | None, str]:
        """Solve the current numbers of ``self.problem``."""


class ProxQpBackend(QpBackend):
    """proxsuite.proxqp.dense.QP built once (box constraints on), ``update`` each step."""

    name = "proxqp"
    persistent = True
    warm_start = True

    def __init__(self, problem: QpProblem, max_iter: int = 200) -> None:
        super().__init__(problem, max_iter)
        from proxsuite import proxqp

        self._proxqp = proxqp
        self.qp = None

    def reset(self) -> None:
        self.qp = None

    def _args(self):
        p = self.problem
        A = p.A if p.m_eq else None
        b = p.b if p.m_eq else None
        C = p.C if p.m_in else None
        l_ = p.l if p.m_in else None
        u_ = p.u if p.m_in else None
        return dict(H=p.P, g=p.c, A=A, b=b, C=C, l=l_, u=u_, l_box=p.lower, u_box=p.upper)

    def solve(self):
        p = self.problem
        px = self._proxqp
        if self.qp is None:
            qp = px.dense.QP(p.n, p.m_eq, p.m_in, True)
            s = qp.settings
            s.eps_abs = 1e-10
            s.eps_rel = 0.0
            s.max_iter = self.max_iter
            s.verbose = False
            s.eps_primal_inf = 1e-12  # the default 1e-4 calls near-empty level-1 sets
            s.eps_dual_inf = 1e-12    # infeasible that daqp/quadprog/osqp solve
            # proxsuite 0.8.0 crashes if the guess mode changes between init() and the
            # first solve(): set it before init().
            s.initial_guess = px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.init(**self._args())
            self.qp = qp
        else:
            self.qp.update(**self._args())
        self.qp.solve()
        status = self.qp.results.info.status
        if status != px.QPSolverOutput.PROXQP_SOLVED:
            return None, str(status).rsplit(".", 1)[-1]
        return self.qp.results.x.copy(), "solved"


class OsqpBackend(QpBackend):
    """osqp.OSQP set up once on a dense CSC pattern; values updated with
    ``update(Px=, Ax=, q=, l=, u=)`` each step. Constraint rows: [A; C; I]."""

    name = "osqp"
    persistent = True
    warm_start = True

    def __init__(self, problem: QpProblem, max_iter: int = 200) -> None:
        super().__init__(problem, max_iter)
        import osqp

        self._osqp = osqp
        n, m_eq, m_in = problem.n, problem.m_eq, problem.m_in
        m = m_eq + m_in + n
        self.m = m
        self.Ac = np.zeros((m, n))
        self.Ac[m_eq + m_in:] = np.eye(n)
        self.lo = np.zeros(m)
        self.hi = np.zeros(m)
        # upper triangle of P, column by column (CSC order)
        iu, ju = [], []
        for j in range(n):
            for i in range(j + 1):
                iu.append(i)
                ju.append(j)
        self._pi, self._pj = np.array(iu), np.array(ju)
        self.solver = None

    def reset(self) -> None:
        self.solver = None

    def _fill(self) -> None:
        p = self.problem
        me, mi = p.m_eq, p.m_in
        if me:
            self.Ac[:me] = p.A
            self.lo[:me] = p.b
            self.hi[:me] = p.b
        if mi:
            self.Ac[me:me + mi] = p.C
            self.lo[me:me + mi] = p.l
            self.hi[me:me + mi] = p.u
        self.lo[me + mi:] = p.lower
        self.hi[me + mi:] = p.upper

    def solve(self):
        from scipy import sparse

        p = self.problem
        self._fill()
        Px = p.P[self._pi, self._pj]
        Ax = self.Ac.ravel(order="F")
        if self.solver is None:
            n, m = p.n, self.m
            P_csc = sparse.csc_matrix(
                (Px, self._pi, np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])),
                shape=(n, n))
            A_csc = sparse.csc_matrix((Ax, np.tile(np.arange(m), n), m * np.arange(n + 1)),
                                      shape=(m, n))
            s = self._osqp.OSQP()
            s.setup(P_csc, p.c.copy(), A_csc, self.lo.copy(), self.hi.copy(), verbose=False,
                    eps_abs=1e-9, eps_rel=1e-9, polishing=True, warm_starting=True,
                    max_iter=20 * self.max_iter, polish_refine_iter=5)
            self.solver = s
        else:
            self.solver.update(Px=Px, Ax=Ax, q=p.c, l=self.lo, u=self.hi)
        res = self.solver.solve()
        st = res.info.status_val
        if st != self._osqp.SolverStatus.OSQP_SOLVED:
            return None, str(res.info.status)
        return np.array(res.x), "solved"


class DaqpBackend(QpBackend):
    """daqp.solve on the dense data (simple bounds first, then [A; C] with sense 5 on the
    equality rows); stateless, no qpsolvers overhead."""

    name = "daqp"

    def __init__(self, problem: QpProblem, max_iter: int = 200) -> None:
        super().__init__(problem, max_iter)
        import daqp

        self._daqp = daqp
        n, me, mi = problem.n, problem.m_eq, problem.m_in
        self.Ad = np.zeros((me + mi, n))
        self.bu = np.zeros(n + me + mi)
        self.bl = np.zeros(n + me + mi)
        self.sense = np.zeros(n + me + mi, dtype=np.int32)
        self.sense[n:n + me] = 5

    def solve(self):
        p = self.problem
        n, me, mi = p.n, p.m_eq, p.m_in
        self.bu[:n] = p.upper
        self.bl[:n] = p.lower
        if me:
            self.Ad[:me] = p.A
            self.bu[n:n + me] = p.b
            self.bl[n:n + me] = p.b
        if mi:
            self.Ad[me:] = p.C
            self.bu[n + me:] = p.u
            self.bl[n + me:] = p.l
        x, _, flag, _ = self._daqp.solve(p.P, p.c, self.Ad, self.bu, self.bl, self.sense,
                                          primal_tol=1e-10)
        if flag != 1:
            return None, f"exitflag {flag}"
        return np.asarray(x), "solved"


class QuadprogBackend(QpBackend):
    """quadprog.solve_qp (Goldfarb-Idnani dual active set) on the dense data; stateless."""

    name = "quadprog"

    def __init__(self, problem: QpProblem, max_iter: int = 200) -> None:
        super().__init__(problem, max_iter)
        import quadprog

        self._qp = quadprog
        n, me, mi = problem.n, problem.m_eq, problem.m_in
        self.Cq = np.zeros((n, me + 2 * mi + 2 * n))
        self.bq = np.zeros(me + 2 * mi + 2 * n)
        o = me + 2 * mi
        self.Cq[:, o:o + n] = np.eye(n)
        self.Cq[:, o + n:] = -np.eye(n)

    def solve(self):
        p = self.problem
        n, me, mi = p.n, p.m_eq, p.m_in
        if me:
            self.Cq[:, :me] = p.A.T
            self.bq[:me] = p.b
        if mi:
            self.Cq[:, me:me + mi] = p.C.T
            self.bq[me:me + mi] = p.l
            self.Cq[:, me + mi:me + 2 * mi] = -p.C.T
            self.bq[me + mi:me + 2 * mi] = -p.u
        o = me + 2 * mi
        np.clip(p.lower, -_BIG, _BIG, out=self.bq[o:o + n])
        np.clip(-p.upper, -_BIG, _BIG, out=self.bq[o + n:])
        try:
            x = self._qp.solve_qp(p.P, -p.c, self.Cq, self.bq, me)[0]
        except ValueError as e:  # "constraints are inconsistent, no solution"
            return None, str(e)
        return np.asarray(x), "solved"


class QpsolversBackend(QpBackend):
    """Any solver known to qpsolvers, through ``qpsolvers.Problem`` / ``solve_problem``
    (a new problem every call; includes the wrapper's conversion cost)."""

    def __init__(self, problem: QpProblem, solver: str, max_iter: int = 200) -> None:
        super().__init__(problem, max_iter)
        import qpsolvers

        self._qpsolvers = qpsolvers
        self.solver = solver
        self.name = f"qpsolvers:{solver}"

    def solve(self):
        prob = self.problem.to_qpsolvers()
        try:
            sol = self._qpsolvers.solve_problem(prob, solver=self.solver)
        except Exception as e:  # noqa: BLE001 - any solver error is a failed level, named
            return None, f"{type(e).__name__}: {e}"
        if not sol.found or sol.x is None:
            return None, "not found"
        return np.asarray(sol.x, dtype=float), "solved"


NATIVE_BACKENDS: dict[str, type[QpBackend]] = {
    "proxqp": ProxQpBackend,
    "osqp": OsqpBackend,
    "daqp": DaqpBackend,
    "quadprog": QuadprogBackend,
}
