"""ProxSuite (ProxQP) adapter for :mod:`wholebody_cwc.qp_solvers`.

See ``docs/solvers.md`` for what makes ProxQP slow on the CWC problem and the settings used here.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .qp_solvers import QpBackend, QpProblem, QpSolution, _finite_bounds


class ProxsuiteBackend(QpBackend):
    """ProxSuite's ProxQP, sparse backend (github.com/Simple-Robotics/proxsuite).

    See ``docs/solvers.md`` for what makes it slow on this problem and the settings used here.
    """

    name = "proxsuite"

    def __init__(
        self,
        tolerance: float = 1e-8,
        max_iterations: int = 10000,
        verbose: bool = False,
        dense: bool = False,
    ):
        """Configure; ``dense=True`` uses ProxQP's dense backend (small horizons only)."""
        super().__init__(tolerance, max_iterations, verbose)
        self.dense = dense

    def solve(self, problem: QpProblem, initial_guess: np.ndarray | None = None) -> QpSolution:
        """Solve with ProxQP; variable bounds go to its box constraints."""
        import proxsuite

        start = time.perf_counter()
        infinity = 1e20
        n, n_eq = problem.n_variables, problem.A.shape[0]
        g_matrix, upper = problem.G, problem.h
        if self.dense:
            qp = proxsuite.proxqp.dense.QP(n, n_eq, g_matrix.shape[0], True)
        else:  # the sparse backend has no box constraints: bounds become rows
            bounds, bound_rhs = _finite_bounds(problem)
            g_matrix = sp.vstack([g_matrix, bounds]).tocsc()
            upper = np.concatenate([upper, bound_rhs])
            qp = proxsuite.proxqp.sparse.QP(n, n_eq, g_matrix.shape[0])
        qp.settings.eps_abs = self.tolerance
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.max_iterations
        qp.settings.verbose = self.verbose
        qp.settings.check_duality_gap = True
        qp.settings.eps_duality_gap_abs = self.tolerance
        qp.settings.eps_duality_gap_rel = 0.0
        if initial_guess is not None:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
        lower = np.full(g_matrix.shape[0], -infinity)
        if self.dense:
            lb = np.where(np.isfinite(problem.x_lb), problem.x_lb, -infinity)
            ub = np.where(np.isfinite(problem.x_ub), problem.x_ub, infinity)
            qp.init(
                problem.P.toarray(),
                problem.c,
                problem.A.toarray(),
                problem.b,
                g_matrix.toarray(),
                lower,
                upper,
                lb,
                ub,
            )
        else:
            qp.init(problem.P, problem.c, problem.A, problem.b, g_matrix, lower, upper)
        if initial_guess is not None:
            qp.solve(initial_guess, None, None)
        else:
            qp.solve()
        elapsed = time.perf_counter() - start
        raw = str(qp.results.info.status)
        key = raw.split(".")[-1]
        mapped = {
            "PROXQP_SOLVED": "solved",
            "PROXQP_PRIMAL_INFEASIBLE": "infeasible",
            "PROXQP_DUAL_INFEASIBLE": "infeasible",
            "PROXQP_MAX_ITER_REACHED": "max_iterations",
            "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE": "infeasible",
        }
        status = mapped.get(key, "failed")
        x = np.array(qp.results.x) if status in ("solved", "max_iterations") else None
        return QpSolution(x, status, raw, int(qp.results.info.iter), elapsed, self.name)
