"""Sparse QP backends behind one interface, chosen by name (PIQP, ProxSuite, Clarabel).

Every backend solves the same :class:`QpProblem`::

    minimize    1/2 x^T P x + c^T x
    subject to  A x = b,   G x <= h,   x_lb <= x <= x_ub

and returns a :class:`QpSolution`. Backends are imported where used.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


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


def finite_bounds(problem: QpProblem) -> tuple[sp.csc_matrix, np.ndarray]:
    """Finite variable bounds as rows ``E x <= f`` (for backends without native bounds)."""
    cols, signs, rhs = finite_bound_entries(problem)
    rows = sp.csc_matrix(
        (signs, (np.arange(len(cols)), cols)), (len(cols), problem.n_variables)
    )
    return rows, rhs


#: PIQP's KKT back-end used by default (see :class:`PiqpBackend`).

