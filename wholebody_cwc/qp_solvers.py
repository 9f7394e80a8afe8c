"""Sparse QP backends behind one interface, chosen by name (PIQP, ProxSuite, Clarabel).

Every backend solves the same :class:`QpProblem`::

    minimize    1/2 x^T P x + c^T x
    subject to  A x = b,   G x <= h,   x_lb <= x <= x_ub

and returns a :class:`QpSolution`. Backends are imported where used.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .exceptions import SolverError


@dataclass
class QpProblem:
    """A sparse convex QP in the form of the module docstring.

    Attributes:
        P: (n, n) symmetric positive semi-definite cost matrix (CSC).
        c: (n,) linear cost.
        A: (n_eq, n) equality matrix (CSC).
        b: (n_eq,) equality right-hand side.
        G: (n_in, n) inequality matrix (CSR from :class:`CwcProblem`; backends convert).
        h: (n_in,) inequality right-hand side.
        x_lb: (n,) lower bounds (``-inf`` for none).
        x_ub: (n,) upper bounds (``+inf`` for none).
        soc: Optional second-order cones ``(F, g, dims)``: ``g - F x`` lies in the product of
            second-order cones of sizes ``dims`` (``{(t, u) | |u| <= t}`` each, rows stacked in
            order); only backends with ``supports_soc`` accept them.
        knot_block: Variables a knot when the QP is knot-banded (rows touch one knot, or two
            consecutive ones for equalities): the ``knot-ipm`` backend uses it.
    """

    P: sp.csc_matrix
    c: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    G: sp.csc_matrix
    h: np.ndarray
    x_lb: np.ndarray
    x_ub: np.ndarray
    soc: tuple | None = None
    knot_block: int | None = None

    @property
    def n_variables(self) -> int:
        """Number of variables n."""
        return self.P.shape[0]

    @property
    def n_constraints(self) -> int:
        """Equality, inequality and second-order-cone rows (variable bounds not counted)."""
        return self.A.shape[0] + self.G.shape[0] + (0 if self.soc is None else self.soc[0].shape[0])

    def objective(self, x: np.ndarray) -> float:
        """Objective value at ``x``."""
        return float(0.5 * x @ (self.P @ x) + self.c @ x)

    def residuals(self, x: np.ndarray) -> tuple[float, float, float]:
        """Max equality residual, max inequality violation, max bound violation at ``x``."""
        eq = float(np.max(np.abs(self.A @ x - self.b), initial=0.0))
        ineq = float(np.max(self.G @ x - self.h, initial=0.0))
        bound = float(max(np.max(self.x_lb - x, initial=0.0), np.max(x - self.x_ub, initial=0.0)))
        return eq, max(ineq, 0.0), max(bound, 0.0)


@dataclass
class QpSolution:
    """Result of a backend.

    Attributes:
        x: Primal solution (n,), or None when nothing usable was found.
        status: ``"solved"``, ``"infeasible"``, ``"max_iterations"`` or ``"failed"``.
        raw_status: The backend's own status text.
        iterations: Iterations of the backend.
        solve_time_s: Wall time of setup + solve [s].
        solver: Backend name.
    """

    x: np.ndarray | None
    status: str
    raw_status: str
    iterations: int
    solve_time_s: float
    solver: str

    @property
    def found(self) -> bool:
        """Whether the backend reports an optimal solution."""
        return self.status == "solved" and self.x is not None


class QpBackend(ABC):
    """A QP solver adapter: one :meth:`solve` method."""

    name: str = ""
    supports_soc: bool = False
    #: Backend this one hands the QPs it does not solve to (its result is then that one's).
    fallback: str | None = None

    def __init__(self, tolerance: float = 1e-8, max_iterations: int = 500, verbose: bool = False):
        """Configure the backend's absolute tolerance, iteration limit and verbosity."""
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.verbose = verbose

    @abstractmethod
    def solve(self, problem: QpProblem, initial_guess: np.ndarray | None = None) -> QpSolution:
        """Solve ``problem`` (optionally warm-started)."""


def finite_bound_entries(problem: QpProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Finite variable bounds as one-entry rows ``sign x[col] <= rhs``: ``(col, sign, rhs)``.

    Lower bounds first (``-x <= -x_lb``), then upper bounds (``x <= x_ub``).
    """
    lower = np.flatnonzero(np.isfinite(problem.x_lb))
    upper = np.flatnonzero(np.isfinite(problem.x_ub))
    return (
        np.concatenate([lower, upper]).astype(np.int64),
        np.concatenate([-np.ones(len(lower)), np.ones(len(upper))]),
        np.concatenate([-problem.x_lb[lower], problem.x_ub[upper]]),
    )


def _finite_bounds(problem: QpProblem) -> tuple[sp.csc_matrix, np.ndarray]:
    """Finite variable bounds as rows ``E x <= f`` (for backends without native bounds)."""
    cols, signs, rhs = finite_bound_entries(problem)
    rows = sp.csc_matrix(
        (signs, (np.arange(len(cols)), cols)), (len(cols), problem.n_variables)
    )
    return rows, rhs


#: PIQP's KKT back-end used by default (see :class:`PiqpBackend`).
PIQP_KKT_SOLVER = "sparse_ldlt_cond"


def solve_with_piqp(problem: QpProblem, tolerance: float, max_iterations: int = 500,
                    verbose: bool = False, kkt_solver: str = PIQP_KKT_SOLVER):
    """Set up and run ``piqp.SparseSolver`` on ``problem``; returns ``(solver, status)``.

    Raises:
        SolverError: ``kkt_solver`` is not a ``piqp.KKTSolver`` member (the message lists them).
    """
    import piqp

    members = piqp.KKTSolver.__members__
    if kkt_solver not in members:
        raise SolverError(
            f"kkt_solver = {kkt_solver!r} is not a PIQP KKT solver; choose one of "
            f"{', '.join(members)}."
        )
    solver = piqp.SparseSolver()
    solver.settings.verbose = verbose
    solver.settings.eps_abs = tolerance
    solver.settings.eps_rel = 1e-10
    solver.settings.max_iter = max_iterations
    solver.settings.kkt_solver = members[kkt_solver]
    solver.setup(problem.P, problem.c, problem.A, problem.b, problem.G.tocsc(), None, problem.h,
                 problem.x_lb, problem.x_ub)
    return solver, solver.solve()


class PiqpBackend(QpBackend):
    """PIQP: proximal interior point, sparse KKT factorization (github.com/PREDICT-EPFL/piqp).

    The KKT back-end is ``sparse_ldlt_cond`` (inequality rows condensed into the variables'
    block): on 40 planning QPs it takes the same iterations as PIQP's default ``sparse_ldlt``
    and 5-50 % less time on 36 of them (paper-flat 0.22 -> 0.19 s), and it solves badly scaled
    relaxed problems (``relax=True``) that ``sparse_ldlt`` does not (Talos's tilted course with
    derived regions: 62 iterations and 1.2 s against 500 iterations and 13.7 s):
    docs/benchmarks.md.
    """

    name = "piqp"

    def __init__(self, tolerance: float = 1e-8, max_iterations: int = 500, verbose: bool = False,
                 kkt_solver: str = PIQP_KKT_SOLVER):
        """Configure; ``kkt_solver`` names a ``piqp.KKTSolver`` member."""
        super().__init__(tolerance, max_iterations, verbose)
        self.kkt_solver = kkt_solver

    def solve(self, problem: QpProblem, initial_guess: np.ndarray | None = None) -> QpSolution:
        """Solve with ``piqp.SparseSolver`` (native variable bounds)."""
        if problem.soc is not None:
            raise SolverError("PIQP solves QPs only; use solver='clarabel' for second-order cones.")

        start = time.perf_counter()
        solver, status = solve_with_piqp(
            problem, self.tolerance, self.max_iterations, self.verbose, self.kkt_solver
        )
        elapsed = time.perf_counter() - start
        raw = str(status)
        mapped = {
            "PIQP_SOLVED": "solved",
            "PIQP_PRIMAL_INFEASIBLE": "infeasible",
            "PIQP_DUAL_INFEASIBLE": "infeasible",
            "PIQP_MAX_ITER_REACHED": "max_iterations",
        }
        key = raw.split(".")[-1]
        x = np.array(solver.result.x) if key in ("PIQP_SOLVED", "PIQP_MAX_ITER_REACHED") else None
        return QpSolution(
            x, mapped.get(key, "failed"), raw, int(solver.result.info.iter), elapsed, self.name
        )


class ClarabelBackend(QpBackend):
    """Clarabel: interior point for conic programs (clarabel.org); handles second-order cones."""

    name = "clarabel"
    supports_soc = True

    def __init__(self, tolerance: float = 1e-8, max_iterations: int = 500, verbose: bool = False,
                 gap_tolerance: float = 1e-7):
        """Configure the feasibility (``tolerance``) and duality-gap tolerances.

        ``gap_tolerance`` is Clarabel's absolute and relative gap tolerance; it bounds the
        objective's error. On paper-flat 1e-7 moves the optimum by 2e-9 relative to 1e-8, the CoM
        by < 1 µm, and saves 1-3 of ~21 iterations (SOCP 0.29 -> 0.25 s); the residuals of
        eq. 11 stay at ``tolerance`` (docs/benchmarks.md).
        """
        super().__init__(tolerance, max_iterations, verbose)
        self.gap_tolerance = gap_tolerance

    def solve(self, problem: QpProblem, initial_guess: np.ndarray | None = None) -> QpSolution:
        """Solve with Clarabel: equalities in a zero cone, the rest in nonnegative / SOC cones."""
        import clarabel

        start = time.perf_counter()
        bounds, bound_rhs = _finite_bounds(problem)
        blocks = [problem.A, problem.G, bounds]
        rhs = [problem.b, problem.h, bound_rhs]
        cones = [
            clarabel.ZeroConeT(problem.A.shape[0]),
            clarabel.NonnegativeConeT(problem.G.shape[0] + bounds.shape[0]),
        ]
        if problem.soc is not None:
            f_matrix, g_vector, dims = problem.soc
            blocks.append(f_matrix)
            rhs.append(g_vector)
            cones += [clarabel.SecondOrderConeT(int(d)) for d in dims]
        a_all = sp.vstack(blocks).tocsc()
        settings = clarabel.DefaultSettings()
        settings.verbose = self.verbose
        settings.tol_gap_abs = self.gap_tolerance
        settings.tol_gap_rel = self.gap_tolerance
        settings.tol_feas = self.tolerance
        settings.max_iter = self.max_iterations
        settings.direct_solve_method = "faer"  # supernodal LDL: 1.4x faster than qdldl here
        # iterative refinement costs a third of the time here and changes nothing measurable
        # (paper-flat SOCP: 0.58 s -> 0.37 s, objective equal to 1e-11 relative)
        settings.iterative_refinement_enable = False
        solver = clarabel.DefaultSolver(
            sp.triu(problem.P).tocsc(), problem.c, a_all, np.concatenate(rhs), cones, settings
        )
        result = solver.solve()
        elapsed = time.perf_counter() - start
        raw = str(result.status)
        if raw in ("Solved", "AlmostSolved"):
            status = "solved"
        elif "Infeasible" in raw:
            status = "infeasible"
        elif "MaxIterations" in raw:
            status = "max_iterations"
        else:
            status = "failed"
        x = np.array(result.x) if status in ("solved", "max_iterations") else None
        return QpSolution(x, status, raw, int(result.iterations), elapsed, self.name)


def _proxsuite_backend() -> type[QpBackend]:
    from .proxsuite_backend import ProxsuiteBackend

    return ProxsuiteBackend


def _knot_ipm_backend() -> type[QpBackend]:
    from .knot_ipm import KnotIpmBackend

    return KnotIpmBackend


#: Backend classes by name (ProxSuite's adapter lives in :mod:`wholebody_cwc.proxsuite_backend`,
#: the structure-exploiting interior point in :mod:`wholebody_cwc.knot_ipm`).
BACKENDS = {
    "knot-ipm": _knot_ipm_backend,
    "piqp": lambda: PiqpBackend,
    "proxsuite": _proxsuite_backend,
    "clarabel": lambda: ClarabelBackend,
}


def get_backend(name: str | QpBackend, **options) -> QpBackend:
    """Backend instance by name (``"piqp"``, ``"proxsuite"``, ``"clarabel"``) or pass-through.

    Raises:
        SolverError: unknown name (the message lists the valid ones) or backend not installed.
    """
    if isinstance(name, QpBackend):
        return name
    if name not in BACKENDS:
        raise SolverError(f"unknown solver {name!r}; choose one of {', '.join(BACKENDS)}.")
    module = {"knot-ipm": "numba", "piqp": "piqp", "proxsuite": "proxsuite",
              "clarabel": "clarabel"}[name]
    try:
        __import__(module)
    except ImportError as error:
        raise SolverError(
            f"solver {name!r} is not installed; install it with `pip install {module}`."
        ) from error
    return BACKENDS[name]()(**options)
