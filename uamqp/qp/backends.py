"""One adapter per QP backend. Each adapter is bound to one :class:`QpProblem` of fixed
dimensions, reads its arrays (filled in place by the controller) and returns
``(x or None, solver status string)``. Persistent adapters build the solver workspace on the
first call and only update numbers afterwards (OSQP warm-starting from the previous
solution; ProxQP starting cold: its warm start, which cannot take the box multipliers,
is what made it slow here).

=============  ==========  ==========  ==================================================
backend        persistent  warm start  tolerances
=============  ==========  ==========  ==================================================
proxqp         yes         no (cold)   eps_abs 1e-12, eps_rel 0, max_iter (default 30),
                                       eps_primal_inf = eps_dual_inf = 1e-12, rho 1e-9,
                                       no preconditioner, equality-constrained initial guess
osqp           yes         yes         eps_abs = eps_rel = 1e-4, polishing, max_iter
                                       (default 400)
daqp           no (dense)  multipliers primal_tol 1e-10, no equality elimination (exact);
                                       in the compiled kernel when built
quadprog       no (dense)  no          Goldfarb-Idnani (exact to round-off)
qpsolvers:<s>  no          no          the solver's defaults through qpsolvers.solve_problem
=============  ==========  ==========  ==================================================

The controller checks every answer (finite, inequalities and equalities to tolerance), so a
loose "solved" never passes as a step.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from uamqp import kernel
from uamqp.qp.problem import QpProblem

_BIG = 1e20  # stands for an infinite bound where a backend needs finite numbers


class QpBackend(ABC):
    settings: dict = {}  # solver settings and tolerances, recorded in reports

    """Adapter of one solver to one fixed-size :class:`QpProblem`."""

    name = ""
    persistent = False
    warm_start = False
    iterative = False  # approximate answers: the formulation polishes them on their active set
    hierarchy = False  # solves the step as the hierarchy of uamqp.qp.hierarchy (well scaled)
    refine = False  # its exact answer is refined on its active set (formulation.REFINE_TOL)
    default_max_iter: int | None = None  # an iterative backend's cap when none is given

    def __init__(self, problem: QpProblem, max_iter: int | None = None) -> None:
        """``max_iter``: the iterative backends' iteration cap per solve (None: the class's
        :attr:`default_max_iter`); the exact backends take none."""
        self.problem = problem
        self.max_iter = self.default_max_iter if max_iter is None else max_iter
        self.iterations = math.nan  # the last solve's iteration count (NaN: not reported)

    def reset(self) -> None:
        """Drop warm-start information (a new run starts); stateless backends keep none."""
        return None

    @abstractmethod
    def solve(self) -> tuple[np.ndarray | None, str]:
        """Solve the current numbers of ``self.problem``; sets :attr:`iterations`."""


PROXQP_MAX_ITER_IN = 10  # ProxQP's inner iterations per outer one (proxsuite's default 1500)


class ProxQpBackend(QpBackend):
    """proxsuite.proxqp.dense.QP built once (box constraints on), ``update`` each step with
    only the changed data (H only when P was rewritten), each solve started cold from the
    equality-constrained guess: on these levels proxsuite 0.8.0's warm start, which takes no
    box multipliers, is what makes it slow (docs/qp.md, "ProxQP starts cold"; with the box
    as rows it carries them, but saves only 4-17 % of a backend step and adds a fallback:
    "ProxQP warm-started with the box as rows")."""

    name = "proxqp"
    persistent = True
    warm_start = False
    iterative = True
    hierarchy = True
    # cold solves of the hierarchy's levels need 10-25 iterations; a cap of 30 bounds the rest
    # (their iterate is still polished, else the fallback answers; docs/qp.md, "ProxQP
    # starts cold"): replayed level solves p99 1348 -> 459 us, solved 96.4 -> 96.2 %
    default_max_iter = 30

    settings = {"solver": "proxsuite.proxqp.dense", "eps_abs": 1e-12, "eps_rel": 0.0,
                "eps_primal_inf": 1e-12, "eps_dual_inf": 1e-12,
                "initial_guess": "EQUALITY_CONSTRAINED_INITIAL_GUESS",
                "default_rho": 1e-9, "compute_preconditioner": False}

    def __init__(self, problem: QpProblem, max_iter: int | None = None) -> None:
        super().__init__(problem, max_iter)
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        self.qp = None
        self._p_version = -1
        p = problem
        self._eq = (p.A, p.b) if p.m_eq else (None, None)
        self._in = (p.C, p.l, p.u) if p.m_in else (None, None, None)

    def reset(self) -> None:
        self.qp = None

    @staticmethod
    def configure(s, max_iter: int, guess=None) -> None:
        """The backend's settings written into a ``proxsuite.proxqp.Settings`` ``s`` (call it
        before ``init()``), with iteration cap ``max_iter`` and initial guess ``guess``
        (None: the backend's cold start; ``scripts/proxqp_cold_start.py`` passes others)."""
        from proxsuite import proxqp

        s.eps_abs = 1e-12
        s.eps_rel = 0.0
        s.max_iter = max_iter
        # the inner (semi-smooth Newton) loop too: its default 1500 per outer iteration let
        # one step take 4 s on the collision and effort-row cases (10: 62 ms; the polish or the
        # fallback answers a step that stops early)
        s.max_iter_in = PROXQP_MAX_ITER_IN
        s.verbose = False
        s.eps_primal_inf = 1e-12  # the default 1e-4 calls near-empty level-1 sets
        s.eps_dual_inf = 1e-12    # infeasible that daqp/quadprog/osqp solve
        # the proximal step rho 1e-9 (default 1e-6) and no Ruiz preconditioner (it is
        # computed once, on the first step's numbers, and kept: stale for later rows):
        # on spatial/arm7_qp_load_picking's torque level 60 instead of 955 of 4000
        # steps over 100 iterations, on hextilt_qp_line 0 instead of 19 (docs/qp.md)
        s.default_rho = 1e-9
        # a cold start on every solve. Warm-started from the previous result, proxsuite
        # 0.8.0 ran to its cap on about one level solve in ten, where a cold start needs
        # 10-25 iterations (replayed level solves of three collision / rate scenarios'
        # backend steps: max 11.7 -> 7.7 ms, solved 90 -> 96 %); warm-started from the
        # converged x, y, z of the same problem (its box multipliers cannot be passed)
        # it converged on none; with the box as rows, 0 iterations from there, but from
        # the last solve only 14 instead of 20 (scripts/proxqp_cold_start.py; docs/qp.md,
        # "ProxQP starts cold", "ProxQP warm-started with the box as rows").
        # proxsuite 0.8.0 crashes if the guess mode changes between init() and the
        # first solve(): set it before init().
        s.initial_guess = (proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
                           if guess is None else guess)

    def solve(self):
        p = self.problem
        A, b = self._eq
        C, l_, u_ = self._in
        if self.qp is None:
            px = self._proxqp
            qp = px.dense.QP(p.n, p.m_eq, p.m_in, True)
            self.configure(qp.settings, self.max_iter)  # before init()
            qp.init(H=p.P, g=p.c, A=A, b=b, C=C, l=l_, u=u_, l_box=p.lower, u_box=p.upper,
                    compute_preconditioner=False)
            self.qp = qp
        elif p.P_version != self._p_version:
            self.qp.update(H=p.P, g=p.c, A=A, b=b, C=C, l=l_, u=u_, l_box=p.lower,
                           u_box=p.upper)
        else:
            self.qp.update(g=p.c, A=A, b=b, C=C, l=l_, u=u_, l_box=p.lower, u_box=p.upper)
        self._p_version = p.P_version
        qp = self.qp
        qp.solve()
        res = qp.results
        self.iterations = float(res.info.iter)
        status = res.info.status
        if status != self._solved:  # the iterate, for the formulation's polish to try
            return res.x.copy(), str(status).rsplit(".", 1)[-1]
        return res.x.copy(), "solved"


class OsqpBackend(QpBackend):
    """osqp.OSQP set up once on a dense CSC pattern; values updated with
    ``update(Px=, Ax=, q=, l=, u=)`` each step (Px only when P changed). Constraint rows:
    [I; A; C], so that l and u are the problem's packed ``bl`` and ``bu`` as they are."""

    name = "osqp"
    persistent = True
    warm_start = True
    iterative = True
    hierarchy = True
    default_max_iter = 400

    # eps 1e-4 (was 1e-5): the answer is only the active-set guess that the formulation's
    # certificate solves exactly; fallbacks over the twelve QP scenarios 1e-5 -> 1e-4, e.g.
    # qp_3dof_same_task 391 -> 57, arm7_qp_load_picking 8663 -> 2954 (docs/qp.md)
    setup_settings = {"eps_abs": 1e-4, "eps_rel": 1e-4, "polishing": True,
                      "polish_refine_iter": 5, "warm_starting": True}
    settings = {"solver": "osqp", **setup_settings, "max_iter": "max_iter (default 400)"}
    # 400 (the former 2 x 200): at 60 the unit test with a binding G row stops uncertified

    def __init__(self, problem: QpProblem, max_iter: int | None = None) -> None:
        super().__init__(problem, max_iter)
        import osqp

        self._osqp = osqp
        self._solved = osqp.SolverStatus.OSQP_SOLVED
        n, m_eq, m_in = problem.n, problem.m_eq, problem.m_in
        m = n + m_eq + m_in
        self.m = m
        self.Ax = np.zeros(m * n)  # column-major values of [I; A; C]
        self.Ac = self.Ax.reshape((m, n), order="F")  # a view
        self.Ac[:n] = np.eye(n)
        # upper triangle of P, column by column (CSC order), as flat row-major indices
        iu, ju = [], []
        for j in range(n):
            for i in range(j + 1):
                iu.append(i)
                ju.append(j)
        self._pi, self._pj = np.array(iu), np.array(ju)
        self._pflat = self._pi * n + self._pj
        self.Px = np.zeros(len(iu))
        self.l = np.zeros(m)  # bl / bu with infinite entries as +-1e30 (OSQP's infinity)
        self.u = np.zeros(m)
        self.solver = None
        self._p_version = -1

    def reset(self) -> None:
        self.solver = None

    def solve(self):
        p = self.problem
        n = p.n
        if p.m_eq + p.m_in:
            self.Ac[n:] = p.Ad
        np.clip(p.bl, -1e30, 1e30, out=self.l)
        np.clip(p.bu, -1e30, 1e30, out=self.u)
        if self.solver is None:
            from scipy import sparse

            m = self.m
            np.take(p.P_flat, self._pflat, out=self.Px)
            P_csc = sparse.csc_matrix(
                (self.Px.copy(), self._pi,
                 np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])), shape=(n, n))
            A_csc = sparse.csc_matrix((self.Ax.copy(), np.tile(np.arange(m), n),
                                       m * np.arange(n + 1)), shape=(m, n))
            s = self._osqp.OSQP()
            s.setup(P_csc, p.c.copy(), A_csc, self.l.copy(), self.u.copy(), verbose=False,
                    **self.setup_settings, max_iter=self.max_iter)
            self.solver = s
        elif p.P_version != self._p_version:
            np.take(p.P_flat, self._pflat, out=self.Px)
            self.solver.update(Px=self.Px, Ax=self.Ax, q=p.c, l=self.l, u=self.u)
        else:
            self.solver.update(Ax=self.Ax, q=p.c, l=self.l, u=self.u)
        self._p_version = p.P_version
        res = self.solver.solve(raise_error=False)  # statuses are checked, not raised
        self.iterations = float(res.info.iter)
        if res.info.status_val != self._solved:  # the iterate, for the polish to try
            return (None if res.x is None else np.array(res.x)), str(res.info.status)
        return np.array(res.x), "solved"


class DaqpBackend(QpBackend):
    """DAQP on the problem's packed arrays as they are (simple bounds first, then [A; C]
    with sense 5 on the equality rows); no copies, no qpsolvers. With the compiled kernel,
    DAQP 0.11.0 compiled into it (``kernel.COMPILED.DaqpSolver``, src/kernel/daqp: the daqp
    wheel's own C sources) is called directly, its Python wrapper's ~13 us a call saved;
    without it, the wheel's ``daqp.solve`` (tests/test_kernel_daqp.py pins the two).

    Warm start: the previous step's multipliers (``dual_start``) give DAQP its initial
    active set, so a step whose active set did not change takes one iteration instead of
    ~30 (spatial/arm7_qp_limits_circle); a warm solve that fails is repeated cold, and
    :meth:`reset` drops them. DAQP's equality elimination is off (``eq_reduction`` -1): on
    these problems (6-9 equality rows over 15-50 unknowns) it costs more than it saves
    (docs/qp.md, "DAQP")."""

    name = "daqp"
    warm_start = True

    settings = {"solver": "daqp", "primal_tol": 1e-10, "eq_reduction": -1,
                "warm_start": "dual_start from the previous step's multipliers"}

    def __init__(self, problem: QpProblem, max_iter: int | None = None, *,
                 compiled: bool = True) -> None:
        """``compiled`` False: the wheel's ``daqp.solve`` even where the kernel is built (the
        answers recorded with it, tests/test_qp_hierarchy.py)."""
        super().__init__(problem, max_iter)
        p = problem
        n, me, mi = p.n, p.m_eq, p.m_in
        self.compiled = None if kernel.COMPILED is None or not compiled else (
            kernel.COMPILED.DaqpSolver(n, me, mi, p.P, p.c, p.Ad, p.bu, p.bl, 1e-10, -1))
        if self.compiled is None:  # the wheel: its call's arrays
            import daqp

            self._solve = daqp.solve
            self.sense = np.zeros(n + me + mi, dtype=np.int32)
            self.sense[n:n + me] = 5
        self._lam: np.ndarray | None = None  # the last optimum's multipliers (the wheel's)

    def reset(self) -> None:
        self._lam = None
        if self.compiled is not None:
            self.compiled.reset()

    @property
    def multipliers(self) -> np.ndarray | None:
        """The last optimum's multipliers (the next warm start), None after a failure."""
        return self.compiled.multipliers if self.compiled is not None else self._lam

    def solve(self):
        if self.compiled is not None:
            x, flag, self.iterations = self.compiled.solve()
            return (x, "solved") if flag == 1 else (None, f"exitflag {flag}")
        p = self.problem
        if self._lam is not None:
            x, _, flag, info = self._solve(p.P, p.c, p.Ad, p.bu, p.bl, self.sense,
                                           primal_tol=1e-10, eq_reduction=-1,
                                           dual_start=self._lam)
            if flag == 1:
                return self._done(x, info)
            warm = float(info["iterations"])
        else:
            warm = 0.0
        x, _, flag, info = self._solve(p.P, p.c, p.Ad, p.bu, p.bl, self.sense,
                                       primal_tol=1e-10, eq_reduction=-1)
        if flag != 1:
            self._lam = None
            self.iterations = warm + float(info["iterations"])
            return None, f"exitflag {flag}"
        out = self._done(x, info)
        self.iterations += warm
        return out

    def _done(self, x, info):
        self.iterations = float(info["iterations"])
        self._lam = np.array(info["lam"], dtype=float)
        return x, "solved"


class QuadprogBackend(QpBackend):
    """quadprog.solve_qp (Goldfarb-Idnani dual active set) on the dense data; stateless.
    The constraint matrix is kept transposed ((m, n), rows [A; C; -C; I; -I]) so that it
    is filled by row copies and passed as a transposed view."""

    name = "quadprog"
    refine = True  # loses up to 1.6e-6 rad/s to the 1e6 weights (spatial/hextilt_qp_line)

    settings = {"solver": "quadprog", "note": "dual active set, exact to round-off"}

    def __init__(self, problem: QpProblem, max_iter: int | None = None) -> None:
        super().__init__(problem, max_iter)
        import quadprog

        self._solve = quadprog.solve_qp
        n, me, mi = problem.n, problem.m_eq, problem.m_in
        m = me + 2 * mi + 2 * n
        self.CqT = np.zeros((m, n))
        self.Cq = self.CqT.T
        self.bq = np.zeros(m)
        self.a = np.zeros(n)
        o = me + 2 * mi
        self.CqT[o:o + n] = np.eye(n)
        self.CqT[o + n:] = -np.eye(n)

    def solve(self):
        p = self.problem
        n, me, mi = p.n, p.m_eq, p.m_in
        if me:
            self.CqT[:me] = p.A
            self.bq[:me] = p.b
        if mi:
            self.CqT[me:me + mi] = p.C
            self.bq[me:me + mi] = p.l
            np.negative(p.C, out=self.CqT[me + mi:me + 2 * mi])
            np.negative(p.u, out=self.bq[me + mi:me + 2 * mi])
        o = me + 2 * mi
        np.maximum(p.lower, -_BIG, out=self.bq[o:o + n])  # quadprog needs finite bounds
        np.negative(np.minimum(p.upper, _BIG), out=self.bq[o + n:])
        np.negative(p.c, out=self.a)
        self.iterations = math.nan
        try:
            out = self._solve(p.P, self.a, self.Cq, self.bq, me)
        except ValueError as e:  # "constraints are inconsistent, no solution"
            return None, str(e)
        self.iterations = float(out[3][0])
        return out[0], "solved"


class QpsolversBackend(QpBackend):
    """Any solver known to qpsolvers, through ``qpsolvers.Problem`` / ``solve_problem``
    (a new problem every call; includes the wrapper's conversion cost)."""

    settings = {"solver": "qpsolvers.solve_problem", "note": "solver defaults"}

    def __init__(self, problem: QpProblem, solver: str, max_iter: int | None = None) -> None:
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
