"""Clarabel adapter (interior point for conic programs, clarabel.org).

Solves the planning QPs and the SOCP of the ellipsoid regions (eq. 19).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .base import QpBackend, QpProblem, QpSolution, finite_bounds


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
        bounds, bound_rhs = finite_bounds(problem)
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



