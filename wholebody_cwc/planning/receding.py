"""Receding-horizon CWC re-planning: the planner of Sec. III re-solved from a measured state.

A walk's nominal plan (:class:`CentroidalPlan`, planned once by a :class:`CwcPlanner`) cannot
answer a push. :class:`RecedingHorizonPlanner` re-plans the same convex program (eqs. 10, 11,
14, 18 and the planner's objective, eq. 23 or the robust one) over a window of the walk's knots:

* **start**: knot ``i0``, the last knot at or before the current time t [s]; the measured CoM
  r [m], CoM velocity ṙ [m/s] and centroidal angular momentum k_G [kg m²/s] pin r[i0], ṙ[i0]
  and ``k_O[i0] = k_G + m r × ṙ`` (eq. 12). r̈[i0] and k̇_O[i0] (eq. 11 leaves them in no
  integration row: they act over the interval *before* i0, the past) are pinned to the
  nominal's, so that a re-plan from the nominal state is the nominal plan;
* **horizon**: the knots up to ``t[i0] + horizon`` (default 1.6 s: 65 knots at the walks'
  25 ms), or to the walk's end; the footholds and phase timing are the schedule's (fixed);
* **terminal condition** ``terminal="nominal"``: the nominal plan's state at the horizon's end
  knot ``i1``: r[i1], ṙ[i1] and k_O[i1] pinned to the nominal's (the rest of the walk, planned
  already, continues from there). The robust objective's difference terms that straddle the
  horizon's end (``c_j |r̈[i1+1] - r̈[i1]|²`` and ``c_k |g[i1+1] - g[i1]|²``, with knot i1+1 the
  nominal's) are added as a terminal cost, and its worst-margin term ``-c_min N ε_min`` is taken
  with the walk's N (the weight is scaled by N / N_h) and ε_min capped at the nominal's smallest
  margin: by the principle of optimality the nominal plan restricted to the horizon is then the
  horizon problem's optimum (tests/test_receding_horizon.py checks it to solver tolerance);
* or ``terminal="capture"``: a capture-point terminal set, the end state free but its
  instantaneous capture point ``r_xy + ṙ_xy / ω`` inside the terminal support polygon (measured
  against ``"nominal"`` in docs/replanning.md: the same largest pushes are solved).

**Structure reuse.** One :class:`CwcProblem` is built per start knot, lazily, the first time
that knot starts a re-plan; later re-plans from that knot only :meth:`CwcProblem.update` its
boundary data (no rebuild), and with the ``knot-ipm`` backend the analysed structure of the QP
(:class:`~wholebody_cwc.solvers.knot_ipm.KnotBandedQp`: permutation, components, row templates,
buffers) is kept and only its data refreshed. Other backends get the previous solution from
that knot as initial guess.

**Infeasible pushes.** When the plain problem has no solution (a push too large for the fixed
footholds: the CoM cannot reach the nominal's terminal state with every wrench in its cone),
the re-plan does not raise: it solves the relaxed problem (the margin floor and the CoM region
softened with penalized slacks, as :meth:`CwcPlanner.plan` with ``relax=True``) and returns its
least-violating plan with status ``"relaxed"`` and the violated knots.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from ..contact.schedule import ContactSchedule
from ..exceptions import InvalidInputError
from ..solvers.base import QpBackend
from ..solvers.registry import get_backend
from ..validation import finite_array, finite_scalar
from .plan import CentroidalPlan
from .planner import DEFAULT_SOLVER, CwcPlanner
from .problem import KD, RDD, BoundaryConditions, CwcProblem
from .weights import CwcWeights

#: Default horizon [s] (issue 19: the next 1.6 s, ≈ 65 knots at 25 ms).
DEFAULT_HORIZON = 1.6
#: Terminal conditions of the horizon problem.
TERMINALS = ("nominal", "capture")
#: Margin [m] by which the capture point must lie inside the terminal support polygon
#: (``terminal="capture"``).
CAPTURE_MARGIN = 0.02
#: Momentum bounds of the horizon problem (:class:`RecedingHorizonPlanner`).
MOMENTUM_BOUNDS = ("nominal", "bounding-box")
#: Statuses of a :class:`ReplanResult`.
STATUSES = ("solved", "relaxed", "failed")
#: knot-ipm iterations of a re-plan's plain problem before it is taken for infeasible and the
#: relaxed problem is solved (feasible re-plans of the default walk: 20-35 iterations).
PLAIN_ITERATIONS = 50
#: Backend of the relaxed problem when the re-plan's backend does not solve it (its large slack
#: penalties are badly scaled, see :meth:`CwcPlanner._diagnose`).
RELAXED_FALLBACK_SOLVER = "clarabel"


@dataclass
class ReplanResult:
    """One re-plan.

    Attributes:
        plan: The plan over the horizon (:class:`CentroidalPlan`; ``t`` the walk's times of the
            horizon knots), or None when even the relaxed problem had no solution (status
            ``"failed"``).
        status: ``"solved"`` (every constraint holds), ``"relaxed"`` (the plain problem was
            infeasible: the least-violating plan, its violations in ``violations``) or
            ``"failed"`` (no plan; the caller keeps its previous one).
        wall_time_s: Wall time of the whole re-plan [s] (data update, solve(s), plan).
        solve_time_s: The backend's time [s] (sum over the plain and relaxed solves).
        iterations: Solver iterations (sum over the plain and relaxed solves).
        horizon_knots: Knots of the horizon problem.
        start_knot: ``i0``, the walk's knot the re-plan starts at.
        end_knot: ``i1``, the walk's knot of the terminal condition.
        structure_reused: Whether this start knot's QP was reused (no rebuild), and with
            ``knot-ipm`` the solver's analysed structure.
        violations: The relaxed plan's violations (dicts of :class:`Violation`); empty if solved.
    """

    plan: CentroidalPlan | None
    status: str
    wall_time_s: float
    solve_time_s: float
    iterations: int
    horizon_knots: int
    start_knot: int
    end_knot: int
    structure_reused: bool
    violations: list = field(default_factory=list)


@dataclass
class _Window:
    """What one start knot keeps between re-plans: its planner view, problems, structures."""

    start: int
    end: int
    view: CwcPlanner
    problems: dict = field(default_factory=dict)  # relax (bool) -> CwcProblem
    structures: dict = field(default_factory=dict)  # relax -> KnotBandedQp
    guesses: dict = field(default_factory=dict)  # relax -> last solution x
    uses: int = 0


class RecedingHorizonPlanner:
    """Re-plans a walk's CWC plan over a receding horizon from measured states (module doc).

    Args:
        planner: The :class:`CwcPlanner` that planned ``nominal`` (its schedule, cones, regions,
            objective and disturbance model are the horizon problems').
        nominal: The walk's plan over the whole schedule (:class:`CentroidalPlan`, planner
            ``"cwc"``). Its weights, momentum reference and momentum linearization (if any,
            e.g. from :func:`~wholebody_cwc.momentum_consistent_plan`) are kept.
        horizon: Horizon length [s] (> 0; default 1.6 s).
        solver: QP backend name or instance (None: :data:`DEFAULT_SOLVER`, ``knot-ipm``).
        terminal: Terminal condition: ``"nominal"`` (the nominal's state at the horizon's end)
            or ``"capture"``, a capture-point style terminal set: at the horizon's end knot
            the CoM, its velocity and k_O are free, and the instantaneous capture point
            ``ξ = r_xy + ṙ_xy / ω`` (``ω = sqrt(|g| / h)``, h the nominal CoM height above the
            soles; the linear inverted pendulum's divergent component) must lie in the support
            polygon of that knot's stance soles, :data:`CAPTURE_MARGIN` inside its edges (one
            row an edge, at the last knot: the structure stays knot-banded).
        weights: Objective weights of the re-plans (None: the nominal plan's).
        momentum_bound: ``"nominal"`` (the planner's bound, e.g. eq. 18 over the derived
            regions' pruned vertices: about 80 rows a knot, the nominal plan's QP exactly) or
            ``"bounding-box"``: s bounds |k_G|_1 over each region's axis-aligned bounding box
            (the exact box reduction of eq. 18, 20 rows and 6 auxiliaries a knot; the CoM
            region constraint stays the polytope). The box contains the region, so s is still
            an upper bound of |k_G|_1 (looser: the plan's momentum term differs from the
            nominal's); on the default walk's 65-knot horizon 4 845 rows instead of 8 599, 21
            iterations instead of 26 (docs/replanning.md).
        linearize: When the nominal plan has no momentum linearization, bound k_G linearized
            at the nominal's (r, ṙ) (8 rows a knot, :meth:`CwcProblem._momentum_rows_linearized`)
            instead of eq. 18 over the region's vertices (8 a vertex). Fewer rows, but
            measured *slower* with knot-ipm (the rows differ knot by knot, so no shared row
            templates, and they join r, ṙ, k_O and s in one component): 100 ms instead of
            65 ms median on the default walk's 65-knot horizon, measured before the vertex
            pruning of eq. 18 (docs/replanning.md). The
            nominal's own linearization (e.g. the walk's momentum re-plan) is always kept.

    Raises:
        InvalidInputError: a wrong type, a plan of another schedule, a bad horizon or terminal
            condition, ellipsoidal CoM regions (an SOCP; re-planning supports the QP).
    """

    def __init__(
        self,
        planner: CwcPlanner,
        nominal: CentroidalPlan,
        horizon: float = DEFAULT_HORIZON,
        solver: str | QpBackend | None = None,
        terminal: str = "nominal",
        weights: CwcWeights | None = None,
        linearize: bool = False,
        momentum_bound: str = "nominal",
    ):
        """Check the inputs and keep the nominal plan (see the class docstring)."""
        if not isinstance(planner, CwcPlanner):
            raise InvalidInputError(
                f"planner is a {type(planner).__name__}; expected the CwcPlanner that planned "
                "the nominal plan."
            )
        if not isinstance(nominal, CentroidalPlan) or nominal.planner != "cwc":
            raise InvalidInputError(
                f"nominal = {type(nominal).__name__}"
                f"{'' if not isinstance(nominal, CentroidalPlan) else ' of ' + nominal.planner}; "
                "expected a CWC CentroidalPlan of the planner's schedule (planner.plan(...))."
            )
        schedule = planner.schedule
        if nominal.n_knots != schedule.n_knots or not np.allclose(nominal.t, schedule.t):
            raise InvalidInputError(
                f"the nominal plan has {nominal.n_knots} knots over {nominal.duration:.3f} s, "
                f"the planner's schedule {schedule.n_knots} over {schedule.duration:.3f} s; "
                "expected the plan of this planner's schedule."
            )
        if planner.is_ellipsoidal:
            raise InvalidInputError(
                "the planner has ellipsoid CoM regions (an SOCP); receding-horizon re-planning "
                "supports polytope regions (a QP): use regions='derived' or 'paper-box'."
            )
        self.horizon = finite_scalar("horizon", horizon, "s", positive=True)
        if terminal not in TERMINALS:
            raise InvalidInputError(
                f"terminal = {terminal!r}; expected one of {', '.join(TERMINALS)} (the "
                "nominal plan's state at the horizon's end)."
            )
        if weights is None:
            weights = CwcWeights(**nominal.weights)
        if not isinstance(weights, CwcWeights):
            raise InvalidInputError(
                f"weights is a {type(weights).__name__}; expected CwcWeights or None (the "
                "nominal plan's)."
            )
        self.planner, self.nominal = planner, nominal
        self.terminal, self.weights = terminal, weights
        if momentum_bound not in MOMENTUM_BOUNDS:
            raise InvalidInputError(
                f"momentum_bound = {momentum_bound!r}; expected one of "
                f"{', '.join(MOMENTUM_BOUNDS)}."
            )
        if momentum_bound == "bounding-box" and (linearize or (
                nominal.momentum_linearization is not None)):
            raise InvalidInputError(
                "momentum_bound='bounding-box' with a momentum linearization (linearize=True or "
                "a nominal plan that has one): choose one bound of k_G; use "
                "momentum_bound='nominal'."
            )
        self.momentum_bound = momentum_bound
        self.backend = get_backend(DEFAULT_SOLVER if solver is None else solver)
        self.builds = 0  #: CwcProblems built so far (one per start knot and relax mode)
        self._windows: dict[int, _Window] = {}
        self._reference = (nominal.momentum_reference
                           if nominal.extra.get("momentum_reference") is not None else None)
        self._linearization = nominal.momentum_linearization
        if self._linearization is None and linearize:
            self._linearization = (nominal.r.copy(), nominal.rd.copy())
        self._worst = float(nominal.extra.get("worst_margin", np.min(nominal.margin)))
        height = planner.nominal_com_height
        if height is None and planner.objective == "robust":
            height = nominal.extra.get("com_target_height")
        self._height = height
        support = np.array([p.support_center for p in schedule.phases])[schedule.phase_of_knot]
        self._targets = None if height is None else support + np.array([0.0, 0.0, height])

    # ------------------------------------------------------------------ windows
    def knots(self, t: float) -> tuple[int, int]:
        """``(i0, i1)``: the start knot (last knot at or before t [s]) and the horizon's end.

        Raises:
            InvalidInputError: t not finite or outside ``[t_0, t_{N-1})`` of the walk.
        """
        grid = self.planner.schedule.t
        t = finite_scalar("t (current time)", t, "s")
        if not grid[0] - 1e-9 <= t < grid[-1] - 1e-9:
            raise InvalidInputError(
                f"t = {t} s is outside the walk ({grid[0]:.3f} s to {grid[-1]:.3f} s); expected "
                f"a time in [{grid[0]:.3f}, {grid[-1]:.3f}) s (the walk has ended at its last "
                "knot: nothing is left to re-plan)."
            )
        i0 = int(np.searchsorted(grid, t + 1e-9, side="right") - 1)
        i0 = min(max(i0, 0), len(grid) - 2)
        i1 = int(np.searchsorted(grid, grid[i0] + self.horizon + 1e-9, side="right") - 1)
        return i0, max(i1, i0 + 1)

    def _window(self, i0: int, i1: int) -> _Window:
        window = self._windows.get(i0)
        if window is not None:
            return window
        planner, schedule = self.planner, self.planner.schedule
        p0, p1 = int(schedule.phase_of_knot[i0]), int(schedule.phase_of_knot[i1])
        sub = ContactSchedule(schedule.phases[p0 : p1 + 1], schedule.t[i0 : i1 + 1])
        sub.phase_of_knot = schedule.phase_of_knot[i0 : i1 + 1] - p0  # knot i0's own phase
        view = copy.copy(planner)  # the planner over the horizon: its plan records and checks
        view.schedule = sub
        view.cones = planner.cones[p0 : p1 + 1]
        view.regions = planner.regions[p0 : p1 + 1]
        view.disturbance_points = planner.disturbance_points[i0 : i1 + 1]
        view._problems = {}
        window = _Window(i0, i1, view)
        self._windows[i0] = window
        return window

    def _weights(self, window: _Window) -> CwcWeights:
        """The worst-margin weight times N / N_h: ``-c_min N ε_min`` as in the walk's problem."""
        n_h = window.end - window.start + 1
        if self.planner.objective != "robust":
            return self.weights
        return replace(self.weights, worst_margin=self.weights.worst_margin
                       * self.planner.schedule.n_knots / n_h)

    def _problem(self, window: _Window, boundary: BoundaryConditions, relax: bool):
        problem = window.problems.get(relax)
        reused = problem is not None
        weights = self._weights(window)
        i0, i1 = window.start, window.end
        if problem is None:
            view = window.view
            linearization = None
            if self._linearization is not None:
                linearization = tuple(x[i0 : i1 + 1] for x in self._linearization)
            regions, bound = view.regions, view.momentum_bound
            if self.momentum_bound == "bounding-box":  # box reduction over the bounding boxes
                regions = [region if region.is_box else dataclasses.replace(
                    region, box_center=0.5 * (region.vertices.min(0) + region.vertices.max(0)),
                    box_half_sizes=0.5 * (region.vertices.max(0) - region.vertices.min(0)))
                    for region in regions]
                bound = "box"
            problem = CwcProblem(
                view.schedule, view.mass, view.cones, regions, view.disturbance_points,
                view.disturbance_norm, boundary, weights, bound,
                view.margin_lower_bound, view.gravity, relax, objective=view.objective,
                nominal_com_height=self._height, momentum_linearization=linearization,
            )
            if problem.robust:  # ε_min capped at the nominal's (module docstring)
                problem.x_ub[problem.index(problem._z)] = self._worst
            if self.terminal == "capture":
                self._capture_rows(problem)
            window.problems[relax] = problem
            self.builds += 1
        else:
            problem.update(boundary=boundary)
        if self._reference is not None:
            problem.set_momentum_reference(self._reference[i0 : i1 + 1])
        problem.set_margin_floor(self.planner.margin_lower_bound)
        self._terminal_cost(problem, window, weights)
        return problem, reused

    def _capture_rows(self, problem: CwcProblem) -> None:
        """``terminal="capture"``: ``a.(r_xy + ṙ_xy / ω) <= b - margin`` at the last knot.

        One row an edge of the support polygon (the convex hull of the last knot's stance sole
        points, horizontal); appended to G (data of the structure, built once a start knot).
        """
        from scipy.spatial import ConvexHull

        last = problem.n_knots - 1
        phase = problem.schedule.phases[int(problem.schedule.phase_of_knot[last])]
        points = np.vstack([contact.points for contact in phase.contacts])[:, :2]
        hull = ConvexHull(points)
        normals, offsets = hull.equations[:, :2], -hull.equations[:, 2]  # n.x <= offset
        scale = np.linalg.norm(normals, axis=1)
        normals, offsets = normals / scale[:, None], offsets / scale - CAPTURE_MARGIN
        height = self._height if self._height is not None else float(
            self.nominal.r[0, 2] - self.planner.schedule.phases[0].support_center[2])
        omega = np.sqrt(np.linalg.norm(self.planner.gravity) / height)
        r = problem.index(0, [last])[0] + np.arange(2)  # R = 0
        rd = problem.index(3, [last])[0] + np.arange(2)  # RD = 3
        rows = np.repeat(np.arange(len(offsets)), 4)
        cols = np.tile(np.concatenate([r, rd]), len(offsets))
        vals = np.hstack([normals, normals / omega]).ravel()
        extra = sp.csr_matrix((vals, (rows, cols)), (len(offsets), problem.n_variables))
        problem.G = sp.vstack([problem.G, extra], format="csr")
        problem.h = np.concatenate([problem.h, offsets])
        problem.row_counts["capture_point"] = len(offsets)

    def _terminal_cost(self, problem: CwcProblem, window: _Window, weights: CwcWeights) -> None:
        """The robust objective's difference terms across the horizon's end (module docstring).

        ``c_j |r̈[i1] - r̈_nom[i1+1]|²`` and, with c_k > 0, ``c_k |g[i1] - g_nom[i1+1]|²`` with
        ``g = k̇_O - m r̄ × r̈`` (r̄ the CoM targets): a 6 x 6 block of P at the last knot and a
        linear term; the pattern is the same at every re-plan (data only).
        """
        i1, n = window.end, self.planner.schedule.n_knots
        if not problem.robust or i1 >= n - 1:
            return
        nominal, m = self.nominal, self.nominal.mass
        last = problem.index(RDD, [problem.n_knots - 1])[0] - RDD
        columns = last + np.concatenate([RDD + np.arange(3), KD + np.arange(3)])  # r̈, k̇_O
        quadratic = np.zeros((6, 6))
        linear = np.zeros(6)
        if problem._with_jerk:
            quadratic[:3, :3] += weights.com_jerk * np.eye(3)
            linear[:3] += -weights.com_jerk * nominal.rdd[i1 + 1]
        if problem._with_kd_change:
            from ..geometry.spatial import skew

            here = problem.com_targets()[-1]
            after = self._targets[i1 + 1]
            lin = np.hstack([-m * skew(here), np.eye(3)])  # g = L (r̈, k̇_O)
            g_next = nominal.k_O_dot[i1 + 1] - m * np.cross(after, nominal.rdd[i1 + 1])
            quadratic += weights.momentum_rate_change * lin.T @ lin
            linear += -weights.momentum_rate_change * lin.T @ g_next
        size = 6 if problem._with_kd_change else 3
        rows, cols = (x.ravel() for x in np.meshgrid(columns[:size], columns[:size],
                                                      indexing="ij"))
        base = problem.P.tocoo()
        # one COO → CSC conversion sums the duplicates and keeps explicit zeros: the same
        # pattern at every re-plan (an addition of sparse matrices would drop zeros)
        problem.P = sp.csc_matrix(
            (np.concatenate([base.data, 2.0 * quadratic[:size, :size].ravel()]),
             (np.concatenate([base.row, rows]), np.concatenate([base.col, cols]))),
            problem.P.shape,
        )
        problem.c[columns] += 2.0 * linear

    # ------------------------------------------------------------------ re-planning
    def boundary(self, i0: int, i1: int, com, com_velocity, momentum) -> BoundaryConditions:
        """The horizon's boundary conditions: the measured start, the nominal's end state.

        ``momentum`` is k_G [kg m²/s]; the problem's variable is ``k_O = k_G + m r × ṙ``.
        """
        nominal = self.nominal
        k_O = momentum + nominal.mass * np.cross(com, com_velocity)
        capture = self.terminal == "capture"  # the end state free, in the capture set
        return BoundaryConditions(
            initial_com=com,
            initial_com_velocity=com_velocity,
            initial_com_acceleration=nominal.rdd[i0],
            initial_k_O=k_O,
            initial_k_O_dot=nominal.k_O_dot[i0],
            final_com=None if capture else nominal.r[i1],
            final_com_velocity=None if capture else nominal.rd[i1],
            final_k_O=None if capture else nominal.k_O[i1],
        )

    def replan(self, t: float, com, com_velocity, momentum=(0.0, 0.0, 0.0)) -> ReplanResult:
        """Re-plan from the measured state at time t (never raises for an infeasible push).

        Args:
            t: Current time [s] of the walk, in ``[t_0, t_{N-1})``; the re-plan starts at the
                last knot at or before it (:meth:`knots`).
            com: Measured CoM r [m] (3,), world frame.
            com_velocity: Measured CoM velocity ṙ [m/s] (3,).
            momentum: Measured centroidal angular momentum k_G [kg m²/s] (3,), about the CoM.

        Returns:
            A :class:`ReplanResult` (status ``"solved"``, ``"relaxed"`` or ``"failed"``).

        Raises:
            InvalidInputError: a non-finite or mis-shaped state, or t outside the walk.
        """
        start = time.perf_counter()
        com = finite_array("com (measured CoM r [m])", com, (3,))
        com_velocity = finite_array("com_velocity (measured CoM velocity [m/s])",
                                    com_velocity, (3,))
        momentum = finite_array("momentum (measured centroidal angular momentum k_G "
                                "[kg m^2/s])", momentum, (3,))
        i0, i1 = self.knots(t)
        window = self._window(i0, i1)
        boundary = self.boundary(i0, i1, com, com_velocity, momentum)
        solve_time, iterations = 0.0, 0
        reused = False
        plan, status, violations = None, "failed", []
        inside = window.view.regions[0].contains(com, 1e-9)
        for relax in (False, True):
            if not relax and not inside:
                continue  # the start is outside its CoM region: only the relaxed problem
            build = time.perf_counter()
            problem, was_built_before = self._problem(window, boundary, relax)
            build_time = time.perf_counter() - build
            reused = reused or was_built_before
            solution = self._solve(window, problem, relax)
            solve_time += solution.solve_time_s
            iterations += solution.iterations
            if not solution.found and relax and self.backend.name != RELAXED_FALLBACK_SOLVER:
                solution = get_backend(RELAXED_FALLBACK_SOLVER).solve(problem.qp())
                solve_time += solution.solve_time_s
                iterations += solution.iterations
            if solution.found:
                window.guesses[relax] = solution.x
                plan = window.view._make_plan(problem, solution, build_time)
                if relax:
                    violations = [vars(v) for v in window.view._violations(problem, solution.x)]
                    plan.extra["violations"] = violations
                status = "relaxed" if relax else "solved"
                break
        window.uses += 1
        if plan is not None:
            plan.extra["receding_horizon"] = {
                "start_knot": i0, "end_knot": i1, "horizon_s": self.horizon,
                "terminal": self.terminal, "status": status,
            }
        return ReplanResult(plan, status, time.perf_counter() - start, solve_time, iterations,
                            i1 - i0 + 1, i0, i1, reused, violations)

    def _solve(self, window: _Window, problem: CwcProblem, relax: bool):
        """Solve with the kept structure (knot-ipm) or the last solution as initial guess."""
        qp = problem.qp()
        if self.backend.name == "knot-ipm":
            structure = window.structures.get(relax)
            if structure is None:
                structure = self.backend.structure(qp)  # analysed once for this knot
                if structure is None:  # not knot-banded: knot-ipm hands it to PIQP
                    return self.backend.solve(qp)
                window.structures[relax] = structure
            # the plain problem: no PIQP fallback, at most PLAIN_ITERATIONS; an infeasible push
            # then goes to the relaxed problem at once (with PIQP's 500 iterations first, a
            # 3 m/s push took 4.5 s instead of 0.5 s)
            return self.backend.solve(qp, structure=structure, fallback=relax,
                                      max_iterations=None if relax else PLAIN_ITERATIONS)
        return self.backend.solve(qp, window.guesses.get(relax))
