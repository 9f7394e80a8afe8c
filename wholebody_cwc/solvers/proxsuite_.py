"""ProxSuite (ProxQP) adapter for :mod:`wholebody_cwc.solvers.base`.

ProxQP 0.8 alone is not usable on the CWC QP (``docs/proxsuite.md`` has the measurements):

* its primal-infeasibility test has a sign error in the lower-bound term
  (``- l^T [dz]_-`` where the Farkas condition needs ``+ l^T [dz]_-``), so with the one-sided rows
  ``-1e20 <= G x <= h`` any Newton step that lowers one multiplier "proves" infeasibility
  whenever it is mostly a dual step: feasible problems end as ``PROXQP_PRIMAL_INFEASIBLE``;
* its fill-reducing ordering comes out nearly the identity on this KKT pattern (zero Hessian on
  most variables: no diagonal in the pattern), so its LDL^T factor is ~50x denser than needed and
  grows quadratically with the horizon; every active-set change (a row update of that factor) and
  every change of mu (one rank-1 update per active row) then costs time proportional to the
  horizon, thousands of them a solve; past 1e7 factor entries (~100 knots with box regions, ~32 with
  derived regions) it silently switches to its matrix-free MINRES backend, seconds per Newton step.

So by default this backend lets PIQP find the optimum and the active set, then runs ProxQP from
that primal-dual point on the rows PIQP found (nearly) active (the others are checked afterwards
and added back if violated): the result is PIQP's solution polished and certified by ProxQP's own
termination test. ``warm_start=None`` runs ProxQP alone with the settings that were best on this
problem. Every ProxQP run happens in a forked child process killed after ``time_limit`` seconds,
because a single ProxQP iteration can take minutes on a large horizon.
"""

from __future__ import annotations

import multiprocessing
import time

import numpy as np
import scipy.sparse as sp

from .base import QpBackend, QpProblem, QpSolution, finite_bounds
from .piqp_ import solve_with_piqp

_INFINITY = 1e20  # ProxQP's "no lower bound" for the rows G x <= h
_STATUS = {
    "PROXQP_SOLVED": "solved",
    "PROXQP_PRIMAL_INFEASIBLE": "infeasible",
    "PROXQP_DUAL_INFEASIBLE": "infeasible",
    "PROXQP_MAX_ITER_REACHED": "max_iterations",
    "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE": "infeasible",
}


class ProxsuiteBackend(QpBackend):
    """ProxSuite's ProxQP (github.com/Simple-Robotics/proxsuite), by default polishing PIQP's point.

    Args:
        tolerance: ProxQP's absolute tolerance ``eps_abs`` (primal and dual residuals; the relative
            one is 0). Default 1e-8.
        max_iterations: ProxQP's outer (ALM) iteration limit ``max_iter``. Default 1000; ProxQP
            caps each outer iteration at ``max_inner_iterations`` Newton steps on its own.
        verbose: ProxQP's (and PIQP's) console log.
        dense: Use ProxQP's dense backend (variable bounds as its box constraints); small horizons
            only (it is O(n^2) memory and O(n^2) per active-set change). Default False.
        warm_start: ``"piqp"`` (default) or ``"clarabel"``: solve with that backend first and
            start ProxQP from its primal-dual point; the result is then that backend's optimum
            polished by ProxQP, which is reported in ``raw_status``. ``None``: ProxQP alone, cold
            (see ``docs/proxsuite.md`` for how slowly that scales).
        screen_rows: With a warm start, hand ProxQP only the inequality rows whose slack at the
            warm point is at most ``screen_slack`` (plus those with a nonzero multiplier); rows
            violated by ProxQP's answer are added back and ProxQP is run again (at most 3 rounds).
            Keeps ProxQP's KKT small enough for its sparse Cholesky backend. Default True.
        screen_slack: Slack threshold of ``screen_rows``. Default 1e-3.
        time_limit: Wall-clock limit [s] for each ProxQP run, enforced by running it in a forked
            child process that is killed when it expires (status ``"max_iterations"``, no ``x``).
            ``None`` runs ProxQP in this process without a limit. Default 300: on paper-flat
            (549 knots, box regions) ProxQP's MatrixFree backend needs ~110 s. Where ``fork``
            is not available (Windows) ProxQP runs in-process without a limit.
        infeasibility_detection: Use ProxQP's infeasibility test. Off by default because of the
            sign error above; when on, a ``PROXQP_PRIMAL_INFEASIBLE`` is accepted only if the
            returned certificate passes the correct Farkas test (otherwise status ``"failed"``).
        rho: ProxQP's initial proximal weight. Default None: 1e-4 cold, ProxQP's 1e-6 when warm.
        mu_in: ProxQP's initial inequality penalty ``mu_in``. Default None: 1e-2 cold, 1e-6 when
            warm (already small, so ProxQP does not sweep rank-1 updates over the active rows).
        max_inner_iterations: ProxQP's ``max_iter_in`` (Newton steps per outer iteration).
            Default 1500 (ProxQP's).
    """

    name = "proxsuite"

    def __init__(
        self,
        tolerance: float = 1e-8,
        max_iterations: int = 1000,
        verbose: bool = False,
        dense: bool = False,
        warm_start: str | None = "piqp",
        screen_rows: bool = True,
        screen_slack: float = 1e-3,
        time_limit: float | None = 300.0,
        infeasibility_detection: bool = False,
        rho: float | None = None,
        mu_in: float | None = None,
        max_inner_iterations: int = 1500,
    ):
        """Configure (see the class docstring for every option and its default)."""
        super().__init__(tolerance, max_iterations, verbose)
        if warm_start not in (None, "piqp", "clarabel"):
            raise ValueError(f"warm_start = {warm_start!r}; expected 'piqp', 'clarabel' or None.")
        self.dense = dense
        self.warm_start = warm_start
        self.screen_rows = screen_rows
        self.screen_slack = screen_slack
        self.time_limit = time_limit
        self.infeasibility_detection = infeasibility_detection
        self.rho = rho
        self.mu_in = mu_in
        self.max_inner_iterations = max_inner_iterations

    # ------------------------------------------------------------------ public
    def solve(self, problem: QpProblem, initial_guess: np.ndarray | None = None) -> QpSolution:
        """Solve ``problem``; ``initial_guess`` (primal only) is used when ``warm_start=None``."""
        start = time.perf_counter()
        if self.warm_start is None:
            result = self._run(problem, np.arange(problem.G.shape[0]), initial_guess, None, None)
            return self._solution(problem, result, start, "")
        warm = self._warm_point(problem)
        if warm["status"] != "solved":
            return QpSolution(
                None,
                warm["status"],
                f"{warm['raw']} ({self.warm_start}; ProxQP not run)",
                0,
                time.perf_counter() - start,
                self.name,
            )
        rows = np.arange(problem.G.shape[0])
        if self.screen_rows:
            rows = np.flatnonzero((warm["slack"] <= self.screen_slack) | (warm["z"] != 0))
        prefix = f"{self.warm_start}: {warm['raw']} in {warm['iterations']} it, then "
        iterations = 0
        for _ in range(3):
            result = self._run(problem, rows, warm["x"], warm["y"], warm)
            iterations += result.get("iterations", 0)
            if result.get("x") is None or result.get("key") != "PROXQP_SOLVED":
                break
            violation = problem.G @ result["x"] - problem.h
            dropped = np.setdiff1d(np.arange(problem.G.shape[0]), rows)
            bad = dropped[violation[dropped] > self.tolerance]
            if not len(bad):
                break
            rows = np.union1d(rows, bad)
        else:
            result = dict(result, key="PROXQP_SOLVED_BUT_SCREENED_ROWS_VIOLATED")
        result["iterations"] = iterations
        note = f"{prefix}ProxQP on {len(rows)} of {problem.G.shape[0]} inequality rows: "
        return self._solution(problem, result, start, note)

    # ------------------------------------------------------------------ warm point
    def _warm_point(self, problem: QpProblem) -> dict:
        """Primal-dual point of PIQP or Clarabel in ProxQP's sign convention.

        ProxQP's dual: ``P x + c + A^T y + C^T z = 0`` with ``z > 0`` on active upper bounds.
        Interior-point multipliers are never exactly zero, and ProxQP's warm start marks every row
        with a nonzero multiplier active (thousands of row updates), so a multiplier smaller than
        its slack is set to zero.
        """
        if self.warm_start == "piqp":
            solver, status = solve_with_piqp(problem, self.tolerance, verbose=self.verbose)
            key = str(status).split(".")[-1]
            result = solver.result
            out = {
                "raw": key,
                "iterations": int(result.info.iter),
                "status": {"PIQP_SOLVED": "solved", "PIQP_MAX_ITER_REACHED": "max_iterations"}.get(
                    key, "infeasible" if "INFEASIBLE" in key else "failed"
                ),
            }
            if out["status"] != "solved":
                return out
            x, y = np.array(result.x), np.array(result.y)
            z = np.array(result.z_u) - np.array(result.z_l)
            z_bound = np.nan_to_num(np.array(result.z_bu)) - np.nan_to_num(np.array(result.z_bl))
        else:
            out, x, y, z, z_bound = self._clarabel(problem)
            if out["status"] != "solved":
                return out
        slack = problem.h - problem.G @ x
        z = np.where(np.abs(z) < np.maximum(slack, 0.0), 0.0, z)
        distance = np.minimum(x - problem.x_lb, problem.x_ub - x)  # inf where unbounded
        z_bound = np.where(np.abs(z_bound) < distance, 0.0, z_bound)
        out.update(x=x, y=y, z=z, slack=slack, z_bound=z_bound)
        return out

    def _clarabel(self, problem: QpProblem):
        """Clarabel's status, x and duals (``y``, ``z``, bound duals as ``z_bu - z_bl``)."""
        import clarabel

        bounds, bound_rhs = finite_bounds(problem)
        a_all = sp.vstack([problem.A, problem.G, bounds]).tocsc()
        settings = clarabel.DefaultSettings()
        settings.verbose = self.verbose
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = self.tolerance
        cones = [
            clarabel.ZeroConeT(problem.A.shape[0]),
            clarabel.NonnegativeConeT(problem.G.shape[0] + bounds.shape[0]),
        ]
        rhs = np.concatenate([problem.b, problem.h, bound_rhs])
        solver = clarabel.DefaultSolver(
            sp.triu(problem.P).tocsc(), problem.c, a_all, rhs, cones, settings
        )
        result = solver.solve()
        raw = str(result.status)
        status = "solved" if raw in ("Solved", "AlmostSolved") else "failed"
        status = "infeasible" if "Infeasible" in raw else status
        out = {"raw": raw, "iterations": int(result.iterations), "status": status}
        if status != "solved":
            return out, None, None, None, None
        # Clarabel: P x + c + A_all^T z = 0 with z >= 0 on the rows A_all x <= rhs, as ProxQP
        dual = np.array(result.z)
        n_eq, n_in = problem.A.shape[0], problem.G.shape[0]
        z_bound = np.zeros(problem.n_variables)
        rows = bounds.tocoo()
        np.add.at(z_bound, rows.col, rows.data * dual[n_eq + n_in + rows.row])
        return out, np.array(result.x), dual[:n_eq], dual[n_eq : n_eq + n_in], z_bound

    # ------------------------------------------------------------------ ProxQP
    def _run(self, problem, rows, x0, y0, warm) -> dict:
        """One ProxQP run on the inequality ``rows`` of ``problem`` (time-limited)."""

        def job():
            return self._proxqp(problem, rows, x0, y0, warm)

        if self.time_limit is None:
            return job()
        try:
            context = multiprocessing.get_context("fork")
        except ValueError:  # no fork on this platform: run in-process, unlimited
            return job()
        receiver, sender = context.Pipe(duplex=False)

        def child():
            try:
                sender.send(job())
            except BaseException as error:  # report, never hang the parent
                sender.send({"key": "ERROR", "error": repr(error)})
            finally:
                sender.close()

        process = context.Process(target=child, daemon=True)
        process.start()
        sender.close()
        result = {"key": "TIME_LIMIT", "iterations": 0}
        if receiver.poll(self.time_limit):
            try:
                result = receiver.recv()
            except EOFError:
                result = {"key": "ERROR", "error": "ProxQP child process died", "iterations": 0}
        process.kill()
        process.join()
        receiver.close()
        return result

    def _proxqp(self, problem: QpProblem, rows, x0, y0, warm) -> dict:
        import proxsuite

        n, n_eq = problem.n_variables, problem.A.shape[0]
        g_matrix, upper = problem.G[rows], problem.h[rows]
        z0 = None if warm is None else warm["z"][rows]
        lb = np.where(np.isfinite(problem.x_lb), problem.x_lb, -_INFINITY)
        ub = np.where(np.isfinite(problem.x_ub), problem.x_ub, _INFINITY)
        if self.dense:
            qp = proxsuite.proxqp.dense.QP(n, n_eq, g_matrix.shape[0], True)
        else:  # the sparse backend has no box constraints: bounds become rows
            bounds, bound_rhs = finite_bounds(problem)
            g_matrix = sp.vstack([g_matrix, bounds]).tocsc()
            upper = np.concatenate([upper, bound_rhs])
            if z0 is not None:  # rows -x <= -lb then x <= ub, as finite_bounds stacks them
                lower_idx = np.flatnonzero(np.isfinite(problem.x_lb))
                upper_idx = np.flatnonzero(np.isfinite(problem.x_ub))
                zb = warm["z_bound"]
                z0 = np.concatenate(
                    [z0, np.maximum(-zb[lower_idx], 0.0), np.maximum(zb[upper_idx], 0.0)]
                )
            qp = proxsuite.proxqp.sparse.QP(n, n_eq, g_matrix.shape[0])
        settings = qp.settings
        settings.eps_abs = self.tolerance
        settings.eps_rel = 0.0
        settings.max_iter = self.max_iterations
        settings.max_iter_in = self.max_inner_iterations
        settings.verbose = self.verbose
        if not self.infeasibility_detection:  # a negative threshold can never be met
            settings.eps_primal_inf = -1.0
            settings.eps_dual_inf = -1.0
        guess = proxsuite.proxqp.InitialGuess
        if x0 is not None:
            settings.initial_guess = guess.WARM_START
        else:  # the equality-constrained guess puts x at ~1/rho: every row violated
            settings.initial_guess = guess.NO_INITIAL_GUESS
        warm_run = warm is not None
        rho = self.rho if self.rho is not None else (1e-6 if warm_run else 1e-4)
        mu_in = self.mu_in if self.mu_in is not None else (1e-6 if warm_run else 1e-2)
        mu_eq = 1e-7 if warm_run else 1e-3
        lower = np.full(g_matrix.shape[0], -_INFINITY)
        if self.dense:
            matrices = (problem.P.toarray(), problem.A.toarray(), g_matrix.toarray())
            qp.init(
                matrices[0],
                problem.c,
                matrices[1],
                problem.b,
                matrices[2],
                lower,
                upper,
                lb,
                ub,
                rho=rho,
                mu_eq=mu_eq,
                mu_in=mu_in,
            )
        else:
            qp.init(
                problem.P,
                problem.c,
                problem.A,
                problem.b,
                g_matrix,
                lower,
                upper,
                rho=rho,
                mu_eq=mu_eq,
                mu_in=mu_in,
            )
        if x0 is None:
            qp.solve()
        else:
            qp.solve(np.asarray(x0, float), y0, z0)
        info = qp.results.info
        key = str(info.status).split(".")[-1]
        result = {
            "key": key,
            "iterations": int(info.iter),
            "backend": str(getattr(info, "sparse_backend", "dense")).split(".")[-1],
            "x": np.array(qp.results.x),
        }
        if key == "PROXQP_PRIMAL_INFEASIBLE":  # x, y, z hold the certificate: check it properly
            y, z = np.array(qp.results.y), np.array(qp.results.z)
            result["x"] = None
            result["certified"] = _is_farkas_certificate(
                problem.A, g_matrix, problem.b, lower, upper, y, z, self.tolerance
            )
        return result

    def _solution(self, problem, result, start, note) -> QpSolution:
        key = result.get("key", "ERROR")
        status = _STATUS.get(key, "max_iterations" if key == "TIME_LIMIT" else "failed")
        raw = key
        if key == "TIME_LIMIT":
            raw = f"time limit of {self.time_limit} s reached (ProxQP killed)"
        elif key == "ERROR":
            raw = f"ProxQP error: {result.get('error')}"
        elif key == "PROXQP_PRIMAL_INFEASIBLE" and not result.get("certified"):
            status = "failed"
            raw = f"{key} (spurious: the certificate fails the Farkas test)"
        if result.get("backend") not in (None, "SparseCholesky", "dense"):
            raw += f" [{result['backend']}]"
        x = result.get("x") if status in ("solved", "max_iterations") else None
        return QpSolution(
            x,
            status,
            note + raw,
            int(result.get("iterations", 0)),
            time.perf_counter() - start,
            self.name,
        )


def _is_farkas_certificate(A, C, b, lower, upper, y, z, tolerance=1e-8) -> bool:
    """Whether ``(y, z)`` proves ``{A x = b, lower <= C x <= upper}`` empty.

    ``A^T y + C^T z = 0`` and ``b^T y + upper^T [z]_+ + lower^T [z]_- < 0`` (ProxQP 0.8 has the
    sign of the last term wrong).
    """
    y, z = np.asarray(y, float), np.asarray(z, float)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    scale = max(np.max(np.abs(y), initial=0.0), np.max(np.abs(z), initial=0.0))
    if scale == 0.0:
        return False
    stationarity = np.max(np.abs(A.T @ y + C.T @ z), initial=0.0)
    support = b @ y + upper @ np.maximum(z, 0.0) + lower @ np.minimum(z, 0.0)
    return bool(stationarity <= 1e-6 * scale and support < -max(tolerance, 1e-9) * scale)
