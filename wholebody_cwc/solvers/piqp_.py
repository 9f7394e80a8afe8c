"""PIQP adapter (sparse proximal interior point, PREDICT-EPFL/piqp).

The fallback of the knot-structured backend and the reference of its robustness measurements.
"""

from __future__ import annotations

import time

import numpy as np

from ..exceptions import SolverError
from .base import QpBackend, QpProblem, QpSolution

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



