"""The CWC planner (Sec. III): schedule + robot → one convex QP → :class:`CentroidalPlan`."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..contact.schedule import ContactSchedule
from ..contact.wrench_cone import ContactWrenchCone, WrenchConeCache
from ..exceptions import GeometryError, InvalidInputError, PlanningError, SolverError
from ..geometry.spatial import GRAVITY
from ..regions.ellipsoid import ComEllipsoid
from ..regions.paper_box import paper_box_regions
from ..regions.polytope import ComPolytope
from ..solvers.base import QpBackend
from ..solvers.registry import get_backend
from ..validation import finite_array
from ..validation import finite_scalar as _finite_scalar
from .plan import CentroidalPlan, phase_records
from .problem import BoundaryConditions, CwcProblem
from .weights import OBJECTIVES, CwcWeights

#: Default QP backend: the fastest one that meets the accuracy bar (docs/solvers.md).
DEFAULT_SOLVER = "knot-ipm"
#: Default backend for the ellipsoidal (second-order cone) variant.
DEFAULT_SOCP_SOLVER = "clarabel"
#: Backends that solve second-order cones (the ellipsoid regions' SOCP).
SOCP_SOLVERS = ("clarabel",)
#: Built-in CoM regions: derived from the robot's kinematics (``robots/<name>_com_region.json``,
#: QP) and the largest axis-aligned ellipsoid inside them (SOCP); the paper's box (QP) and the
#: ellipsoid with the box's axes (SOCP), for the paper's experiments; the kinematic region alone;
#: the gait box alone (:func:`gait_boxes`, not checked against the kinematics).
REGION_NAMES = (
    "derived",
    "derived-ellipsoid",
    "kinematic",
    "gait-box",
    "paper-box",
    "paper-ellipsoid",
)
#: Region kinds accepted wherever a region name is (``--region polytope|ellipsoid``): the
#: polytope or ellipsoid of a base region's family (:func:`region_of_kind`).
REGION_KINDS = ("polytope", "ellipsoid")
_FAMILIES = (("derived", "derived-ellipsoid"), ("paper-box", "paper-ellipsoid"))


def region_of_kind(name: str, base: str = "derived") -> str:
    """``name`` itself, or for a kind (``"polytope"``, ``"ellipsoid"``) that kind of ``base``.

    ``base`` is the region the caller would use by default (e.g. a scenario's): ``"ellipsoid"``
    with ``base="paper-box"`` is ``"paper-ellipsoid"``, with ``base="derived"`` it is
    ``"derived-ellipsoid"``; ``"polytope"`` maps back the same way and keeps polytope bases.

    Raises:
        InvalidInputError: ``base`` has no ellipsoidal variant (``gait-box``, ``kinematic``).
    """
    if name not in REGION_KINDS:
        return name
    for polytope, ellipsoid in _FAMILIES:
        if base in (polytope, ellipsoid):
            return polytope if name == "polytope" else ellipsoid
    if name == "polytope":
        return base
    raise InvalidInputError(
        f"region 'ellipsoid' of {base!r}: {base} has no ellipsoidal variant; use "
        "'derived-ellipsoid' or 'paper-ellipsoid'."
    )


def named_regions(
    name: str, schedule: ContactSchedule, robot: str, nominal_com_height: float | None = None
) -> list:
    """Regions by name: ``"paper-box"`` (QP), ``"paper-ellipsoid"`` (SOCP), ``"gait-box"``.

    The derived regions (``"derived"``, ``"derived-ellipsoid"``) need the phases' cones and are
    built by :class:`CwcPlanner`: the kinematic region of the stance soles
    (:mod:`kinematic_region`: where the robot can put its CoM) intersected with a *gait box*
    (:func:`gait_boxes`: where a natural gait puts it). A large region makes the |k_G|_1 bound of
    eq. 18 loose, hence large planned angular momentum; the gait box keeps it tight. When the gait
    box lies inside the kinematic region the box itself is used (exact box reduction of eq. 18);
    otherwise the intersection polytope (literal eq. 18, at most 20 vertices); where the
    intersection is empty or cannot hold the robot at rest, the kinematic region alone.
    """
    if name == "gait-box":
        return gait_boxes(schedule, nominal_com_height)
    if name not in ("paper-box", "paper-ellipsoid"):
        raise InvalidInputError(f"named_regions: {name!r} is not 'paper-box' or 'paper-ellipsoid'.")
    boxes = paper_box_regions(schedule, nominal_com_height)
    return boxes if name == "paper-box" else [ComEllipsoid.inscribed_in_box(b) for b in boxes]


def _intersect(kinematic: ComPolytope, box: ComPolytope) -> ComPolytope | None:
    """``kinematic ∩ box`` (the box itself if inside), at most 20 vertices; None if empty."""
    from ..geometry.polytope import prune_vertices, vertices_from_halfspaces

    if np.all(kinematic.A @ box.vertices.T <= kinematic.b[:, None] + 1e-12):
        return box
    a = np.vstack([kinematic.A, box.A])
    b = np.concatenate([kinematic.b, box.b])
    vertices = vertices_from_halfspaces(a, b)
    if len(vertices) < 4 or np.linalg.matrix_rank(vertices[1:] - vertices[0]) < 3:
        return None
    if len(vertices) > 20:
        vertices = prune_vertices(vertices, 20)
        return ComPolytope(*halfspaces_from(vertices), vertices)
    return ComPolytope(a, b, vertices)


#: Height range of the gait box above the lowest stance sole, in units of the nominal CoM height
#: h. The floor 0.88 h (was 0.85 h) keeps the region out of the low CoMs that whole-body IK
#: cannot reach on tilted stances: on Talos's tilted course 98.0 % of random region points are
#: reached (worst phase 87.5 %) instead of 95.8 % (worst 70 %); 0.9 h cost G1's stairs half
#: their smallest margin (7.9 → 3.6).
GAIT_BOX_HEIGHTS = (0.88, 1.1)
#: Horizontal size of the single-support gait box, relative to the double-support one: the CoM
#: passes between the feet at lift-off and touch-down, at the box's back and front edges (with
#: 1.0, Talos's 0.45 s double supports between 15 deg blocks have no feasible transition: the
#: trailing leg reaches 4 mm into the next single support's box).
SINGLE_SUPPORT_BOX_SCALE = 1.3


def gait_boxes(
    schedule: ContactSchedule,
    nominal_com_height: float | None,
    kinematic: Sequence[ComPolytope] | None = None,
) -> list[ComPolytope]:
    """Per phase, the paper's box widened vertically: the global bound of the derived region.

    Horizontally the paper's box scaled to the robot, a ``0.3 h / 0.8`` m square around the
    middle of the stance soles (in single support :data:`SINGLE_SUPPORT_BOX_SCALE` times
    larger), or in double support, when ``kinematic`` regions are given, around
    the middle of their vertices (with feet far apart at different heights the reachable CoMs lie
    off the soles' middle); vertically from ``0.88 h`` to ``1.1 h`` (:data:`GAIT_BOX_HEIGHTS`)
    above the *lowest* stance sole (h: nominal CoM height; the paper's box spans 0.94 h to
    1.06 h above the soles' middle, which is out of reach when one foot stands on a block).
    """
    h = 0.8 if nominal_com_height is None else float(nominal_com_height)
    side = 0.3 * h / 0.8
    out = []
    for index, phase in enumerate(schedule.phases):
        center = phase.support_center.copy()
        if kinematic is not None and phase.kind == "double":
            center[:2] = kinematic[index].vertices[:, :2].mean(axis=0)
        low = min(float(np.min(c.points[:, 2])) for c in phase.contacts)
        z0, z1 = low + GAIT_BOX_HEIGHTS[0] * h, low + GAIT_BOX_HEIGHTS[1] * h
        width = side * (SINGLE_SUPPORT_BOX_SCALE if phase.kind == "single" else 1.0)
        out.append(
            ComPolytope.box([center[0], center[1], 0.5 * (z0 + z1)], [width, width, z1 - z0])
        )
    return out


def halfspaces_from(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Facets ``(A, b)`` of the hull of ``vertices`` (cdd V → H)."""
    from ..geometry.polytope import halfspaces_from_vertices

    return halfspaces_from_vertices(vertices)


@dataclass
class Violation:
    """A constraint a relaxed plan violates at one knot.

    Attributes:
        knot: Knot index.
        phase: Phase index.
        kind: ``"margin"`` (wrench outside the CWC by ``amount`` [wrench norm]) or
            ``"com_region"`` (CoM outside its region by ``amount`` [m]).
        amount: Size of the violation.
    """

    knot: int
    phase: int
    kind: str
    amount: float


class CwcPlanner:
    """Plans CoM and angular momentum maximizing the CWC margin (eqs. 10, 11, 14, 18, 23).

    The QP structure is built once per planner (:attr:`problem`); :meth:`plan` with other boundary
    conditions or weights only updates vectors.

    Args:
        schedule: Contact phases and knots.
        mass: Robot mass m [kg].
        robot: Robot name recorded in the plan.
        regions: CoM region per phase (list of :class:`ComPolytope` or of
            :class:`ComEllipsoid`), or a name of :data:`REGION_NAMES`: ``"derived"`` (default:
            from the robot's kinematics, needs ``robot`` to be a registry name),
            ``"derived-ellipsoid"``, ``"paper-box"``, ``"paper-ellipsoid"``, or a kind of
            :data:`REGION_KINDS` (``"polytope"``: derived, ``"ellipsoid"``: derived-ellipsoid).
        nominal_com_height: Robot CoM height above the soles [m], to scale the paper's box.
        disturbance_norm: Q_w (6, 6); identity by default (Sec. IV-A).
        disturbance_points: p_w per knot (N, 3) [m]; default: the middle of the stance soles.
        n_edges: Friction-pyramid edges per contact point (Fig. 2: 4).
        pyramid: ``"inner"`` (inside the Coulomb cone, default) or ``"outer"``.
        momentum_bound: ``"auto"``, ``"box"`` (exact reduction) or ``"vertices"`` (eq. 18).
        margin_lower_bound: ε_min [wrench norm]; 0 enforces the CWC criterion (eq. 4).
        gravity: g [m/s^2].
        cache: A :class:`WrenchConeCache` to share cones between planners.
        objective: ``"robust"`` (default: the smallest margin first, then the sum, with a
            centred, level, calm CoM where margins tie; :class:`CwcWeights`) or ``"paper"``
            (eq. 23 exactly, as in the paper's experiments).
        com_height_floor: With a derived region: the CoM at least this fraction of
            ``nominal_com_height`` above the mean height of each phase's stance soles (eq. 14's
            polytope cut by ``r_z >= z̄ + f h``; :func:`derived_regions`' ``height_band``), to
            keep the robot out of deep squats on steps (Talos's stairs: 0.88 → 0.90 of the
            nominal height for 4 % of the smallest margin). None (default): the kinematics
            alone.
    """

    def __init__(
        self,
        schedule: ContactSchedule,
        mass: float,
        robot: str = "robot",
        regions: str | Sequence[ComPolytope | ComEllipsoid] = "derived",
        nominal_com_height: float | None = None,
        disturbance_norm: np.ndarray | None = None,
        disturbance_points: np.ndarray | None = None,
        n_edges: int = 4,
        pyramid: str = "inner",
        momentum_bound: str = "auto",
        margin_lower_bound: float = 0.0,
        gravity: np.ndarray = GRAVITY,
        cache: WrenchConeCache | None = None,
        objective: str = "robust",
        com_height_floor: float | None = None,
    ):
        """Compute the cones and regions of every phase (see the class docstring)."""
        start = time.perf_counter()
        if com_height_floor is not None and (
            isinstance(com_height_floor, bool) or not isinstance(com_height_floor, (int, float))
            or not 0.0 < float(com_height_floor) < 1.2 or nominal_com_height is None
        ):
            raise InvalidInputError(
                f"com_height_floor = {com_height_floor!r} (nominal_com_height = "
                f"{nominal_com_height!r}); expected a fraction in (0, 1.2) of a given nominal CoM "
                "height, e.g. 0.9, or None."
            )
        self.com_height_floor = None if com_height_floor is None else float(com_height_floor)
        if objective not in OBJECTIVES:
            raise InvalidInputError(
                f"objective = {objective!r}; expected one of {', '.join(OBJECTIVES)} "
                "('robust': worst margin first; 'paper': eq. 23 exactly)."
            )
        self.objective = objective
        if not isinstance(schedule, ContactSchedule):
            raise InvalidInputError(
                f"schedule is a {type(schedule).__name__}; expected a ContactSchedule (e.g. "
                "ContactSchedule.from_footsteps(...))."
            )
        self.schedule = schedule
        self.mass = _finite_scalar("mass", mass, "kg", positive=True)
        if not isinstance(robot, str):
            raise InvalidInputError(f"robot = {robot!r}; expected a robot name (str).")
        self.robot = robot
        self.gravity = finite_array("gravity", gravity, (3,))
        if not np.linalg.norm(self.gravity) > 0:
            raise InvalidInputError(
                f"gravity = {self.gravity.tolist()} m/s^2; expected a non-zero vector, e.g. "
                "[0, 0, -9.81]."
            )
        if nominal_com_height is not None:
            nominal_com_height = _finite_scalar(
                "nominal_com_height", nominal_com_height, "m", positive=True
            )
        self.nominal_com_height = nominal_com_height
        margin_lower_bound = _finite_scalar("margin_lower_bound", margin_lower_bound, "")
        if isinstance(n_edges, bool) or not isinstance(n_edges, (int, np.integer)) or n_edges < 3:
            raise InvalidInputError(
                f"n_edges = {n_edges!r}; expected a whole number of friction-pyramid edges >= 3 "
                "(Fig. 2: 4)."
            )
        if pyramid not in ("inner", "outer"):
            raise InvalidInputError(f"pyramid = {pyramid!r}; expected 'inner' or 'outer'.")
        if momentum_bound not in ("auto", "box", "vertices"):
            raise InvalidInputError(
                f"momentum_bound = {momentum_bound!r}; expected 'auto', 'box' or 'vertices'."
            )
        self.cache = cache or WrenchConeCache(n_edges, pyramid)
        if (self.cache.n_edges, self.cache.pyramid) != (n_edges, pyramid):
            raise InvalidInputError("the cone cache was built for other n_edges / pyramid.")
        self.cones: list[ContactWrenchCone] = [
            self.cache.get(list(phase.contacts)) for phase in schedule.phases
        ]
        if disturbance_norm is None:
            self.disturbance_norm = np.eye(6)
        else:
            self.disturbance_norm = finite_array("disturbance_norm (Q_w)", disturbance_norm, (6, 6))
            if not np.allclose(self.disturbance_norm, self.disturbance_norm.T) or np.min(
                np.linalg.eigvalsh(0.5 * (self.disturbance_norm + self.disturbance_norm.T))
            ) <= 0:
                raise InvalidInputError(
                    "disturbance_norm (Q_w) must be symmetric positive definite (6, 6); "
                    "default: the identity (Sec. IV-A)."
                )
        if disturbance_points is None:
            centers = np.array([phase.support_center for phase in schedule.phases])
            disturbance_points = centers[schedule.phase_of_knot]
        self.disturbance_points = finite_array(
            f"disturbance_points (one point p_w [m] per knot, {schedule.n_knots} knots)",
            disturbance_points, (schedule.n_knots, 3),
        )
        self.momentum_bound = momentum_bound
        self.margin_lower_bound = float(margin_lower_bound)
        self.n_edges, self.pyramid = n_edges, pyramid
        self.region_notes: list[str] = []
        if isinstance(regions, str):
            regions = region_of_kind(regions)
            if regions not in REGION_NAMES:
                raise InvalidInputError(
                    f"regions = {regions!r}; expected one of "
                    f"{', '.join(REGION_NAMES + REGION_KINDS)} or a list of ComPolytope / "
                    "ComEllipsoid (one per phase)."
                )
            if regions in ("derived", "derived-ellipsoid", "kinematic"):
                regions = self._derived_regions(regions, nominal_com_height)
            elif self.com_height_floor is not None:
                raise InvalidInputError(
                    f"com_height_floor = {self.com_height_floor} applies to the derived regions; "
                    f"regions = {regions!r} has its own heights (drop one of the two)."
                )
            else:
                regions = named_regions(regions, schedule, robot, nominal_com_height)
        elif self.com_height_floor is not None:
            raise InvalidInputError(
                f"com_height_floor = {self.com_height_floor} applies to the derived regions, not "
                "to regions given as a list (cut them yourself, or drop com_height_floor)."
            )
        self.regions = list(regions)
        if len(self.regions) != len(schedule.phases):
            raise InvalidInputError(
                f"{len(self.regions)} CoM regions for {len(schedule.phases)} phases; give one per "
                "phase."
            )
        self.cone_time_s = time.perf_counter() - start
        self._problems: dict[tuple, CwcProblem] = {}
        self.build_time_s = 0.0

    def _derived_regions(self, name: str, nominal_com_height: float | None) -> list:
        """Kinematic regions ∩ gait boxes (``name``: derived, derived-ellipsoid, kinematic).

        A tilted sole's polytope is the one explored at its tilt (:func:`derived_regions`). Per
        phase where the intersection is empty or cannot hold the robot at rest (a static LP),
        the same with the flat soles' polytopes (``tilted="flat"``: the exploration with the
        pelvis exactly upright and only the stance leg moving is conservative, and on G1's 3 deg
        rolled blocks it leaves the stance foot's centre out of reach, which whole-body IK
        reaches), and where that fails too, the gait box alone (centred on the stance soles):
        the kinematic region alone makes the |k_G|_1 bound so loose that the planned angular
        momentum grows tenfold (Talos on the tilted course: max |k_G|_1 116 vs 20 kg m^2/s, and
        the tracked motion flails its arms). ``region_notes`` names every such phase.
        """
        from ..regions.derived import derived_regions

        band = None
        if self.com_height_floor is not None:
            band = (self.com_height_floor * float(nominal_com_height), 10.0)
        try:
            kinematic = derived_regions(self.schedule, self.robot, height_band=band)
        except GeometryError as error:
            if band is None:
                raise
            raise GeometryError(
                f"{error} With com_height_floor = {self.com_height_floor}: lower it (e.g. "
                f"{max(0.05, round(self.com_height_floor - 0.05, 2))}) or drop it."
            ) from error
        if name == "kinematic":
            return kinematic
        regions = []
        plain = gait_boxes(self.schedule, nominal_com_height)

        def at_rest(index, gated):
            return (gated is not None
                    and self._static_margin(index, gated) >= self.margin_lower_bound + 1.0)

        for index, (region, box) in enumerate(
            zip(kinematic, gait_boxes(self.schedule, nominal_com_height, kinematic), strict=True)
        ):
            gated = _intersect(region, box)
            if not at_rest(index, gated) and any(
                c.is_tilted for c in self.schedule.phases[index].contacts
            ):
                alone = ContactSchedule.from_phases([self.schedule.phases[index]], 1.0)
                try:
                    (flat,) = derived_regions(alone, self.robot, tilted="flat",
                                              height_band=band)
                except GeometryError:  # the height floor empties it: the gait box below
                    flat = None
                if flat is not None:
                    (flat_box,) = gait_boxes(alone, nominal_com_height, [flat])
                    gated = _intersect(flat, flat_box)
                if at_rest(index, gated):
                    self.region_notes.append(
                        f"phase {index}: flat soles' polytopes (the ones explored at the "
                        "tilt cannot hold the robot at rest)"
                    )
            if not at_rest(index, gated):
                regions.append(plain[index])
                self.region_notes.append(
                    f"phase {index}: gait box alone"
                    + (" (com_height_floor not applied)" if band is not None else "")
                )
            else:
                regions.append(gated)
        if name == "derived-ellipsoid":
            regions = [ComEllipsoid.inscribed_in_polytope(p) for p in regions]
        return regions

    @property
    def is_ellipsoidal(self) -> bool:
        """Whether the CoM regions are ellipsoids (the problem is then an SOCP)."""
        return isinstance(self.regions[0], ComEllipsoid)

    # ------------------------------------------------------------------ defaults
    def default_boundary(self, initial_com=None) -> BoundaryConditions:
        """At rest at ``initial_com`` (default: the centre of the first knot's region)."""
        if initial_com is None:
            region = self.regions[self.schedule.phase_of_knot[0]]
            initial_com = (
                region.center if isinstance(region, ComEllipsoid) else region.vertices.mean(axis=0)
            )
        return BoundaryConditions(initial_com=np.asarray(initial_com, float))

    def problem(
        self,
        boundary: BoundaryConditions,
        weights: CwcWeights,
        relax: bool = False,
        momentum_reference: np.ndarray | None = None,
        momentum_linearization: tuple[np.ndarray, np.ndarray] | None = None,
        margin_floor: float | None = None,
    ) -> CwcProblem:
        """The QP builder for this planner (cached by structure; data updated in place).

        A problem with a ``momentum_linearization`` is built anew (its rows' values are data).
        """
        if not isinstance(weights, CwcWeights):
            raise InvalidInputError(
                f"weights = {weights!r}; expected a CwcWeights (e.g. CwcWeights(margin=2))."
            )
        key = (relax, tuple(sorted(name for name, _, _ in boundary.pinned())),
               weights.com_jerk > 0, weights.momentum_rate_change > 0)
        linearized = momentum_linearization is not None
        problem = None if linearized else self._problems.get(key)
        if problem is None:
            start = time.perf_counter()
            problem = CwcProblem(
                self.schedule,
                self.mass,
                self.cones,
                self.regions,
                self.disturbance_points,
                self.disturbance_norm,
                boundary,
                weights,
                self.momentum_bound,
                self.margin_lower_bound,
                self.gravity,
                relax,
                objective=self.objective,
                nominal_com_height=self.nominal_com_height,
                momentum_linearization=momentum_linearization,
            )
            self.build_time_s = time.perf_counter() - start
            if not linearized:
                self._problems[key] = problem
        else:
            problem.update(boundary=boundary, weights=weights)
        problem.set_momentum_reference(momentum_reference)
        problem.set_margin_floor(
            self.margin_lower_bound if margin_floor is None
            else max(self.margin_lower_bound, float(margin_floor))
        )
        return problem

    # ------------------------------------------------------------------ planning
    def plan(
        self,
        boundary: BoundaryConditions | None = None,
        weights: CwcWeights | None = None,
        solver: str | QpBackend | None = None,
        relax: bool = False,
        initial_guess: np.ndarray | None = None,
        momentum_reference: np.ndarray | None = None,
        momentum_linearization: tuple[np.ndarray, np.ndarray] | None = None,
        margin_floor: float | None = None,
    ) -> CentroidalPlan:
        """Solve the CWC program.

        Args:
            boundary: Boundary conditions (default: :meth:`default_boundary`).
            weights: Objective weights; None: :meth:`CwcWeights.defaults` of the planner's
                objective.
            solver: Backend name (``"piqp"``, ``"proxsuite"``, ``"clarabel"``) or instance;
                None picks :data:`DEFAULT_SOLVER` (polytopes) or :data:`DEFAULT_SOCP_SOLVER`
                (ellipsoids).
            relax: Return the least-violating plan instead of raising when infeasible; its
                violations are in ``plan.extra["violations"]`` (none when the problem is
                feasible: then the plan is the plain optimum).
            initial_guess: Warm start for backends that use one.
            momentum_reference: k_ref [kg m^2/s] (N, 3): the objective's momentum term bounds
                ``|k_G - k_ref|_1`` instead of ``|k_G|_1`` (eq. 18 / 22 about a reference,
                :meth:`CwcProblem.set_momentum_reference`), e.g. the momentum the whole-body
                motion makes by itself (:func:`~wholebody_cwc.momentum_consistent_plan`);
                None: the paper's ``|k_G|_1``. Recorded in ``plan.extra``.
            momentum_linearization: ``(r̄, ṙ̄)`` [m, m/s] (N, 3) each, e.g. a previous plan's
                ``(r, rd)``: s then bounds ``|k_G - k_ref|_1`` with k_G linearized there
                (:meth:`CwcProblem._momentum_rows_linearized`: tight, but first order) instead
                of eq. 18's vertex bound over the CoM region (polytopes only). Recorded in
                ``plan.extra``.
            margin_floor: For this solve, every knot's margin must reach
                ``max(margin_lower_bound, margin_floor)`` (None: ``margin_lower_bound``); e.g.
                the smallest margin of a plan that is feasible here, so a re-plan cannot lose
                worst-case margin (:func:`~wholebody_cwc.momentum_consistent_plan`).

        Returns:
            The :class:`CentroidalPlan`.

        Raises:
            PlanningError: the schedule is infeasible (names the first phase and knot and the
                likely cause), or the solver failed.
        """
        if boundary is not None and not isinstance(boundary, BoundaryConditions):
            raise InvalidInputError(
                f"boundary is a {type(boundary).__name__}; expected BoundaryConditions (e.g. "
                "BoundaryConditions(initial_com=[x, y, z])) or None."
            )
        if weights is not None and not isinstance(weights, CwcWeights):
            raise InvalidInputError(
                f"weights is a {type(weights).__name__}; expected CwcWeights or None."
            )
        if not isinstance(relax, bool):
            raise InvalidInputError(f"relax = {relax!r}; expected True or False.")
        boundary = boundary or self.default_boundary()
        weights = CwcWeights.defaults(self.objective) if weights is None else weights
        if solver is None:
            solver = DEFAULT_SOCP_SOLVER if self.is_ellipsoidal else DEFAULT_SOLVER
        if not isinstance(solver, (str, QpBackend)):
            raise InvalidInputError(
                f"solver = {solver!r}; expected a backend name (knot-ipm, piqp, proxsuite, "
                "clarabel), a QpBackend, or None."
            )
        backend = get_backend(solver)
        if self.is_ellipsoidal and backend.name not in SOCP_SOLVERS:
            raise SolverError(
                f"solver {backend.name!r} solves QPs only, but ellipsoid CoM regions make this "
                f"problem an SOCP (second-order cones, eq. 19); use solver='clarabel' (the "
                "default for ellipsoids) or a polytope region."
            )
        if not relax:
            self._check_boundary(boundary)
        else:
            plan = self._plain_if_feasible(
                boundary, weights, backend, initial_guess, momentum_reference,
                momentum_linearization, margin_floor,
            )
            if plan is not None:
                return plan
        start = time.perf_counter()
        problem = self.problem(boundary, weights, relax, momentum_reference,
                               momentum_linearization, margin_floor)
        build_time = time.perf_counter() - start
        qp = problem.qp()
        solution = backend.solve(qp, initial_guess)
        if not solution.found:
            if solution.status == "infeasible" and not relax:
                raise self._diagnose(boundary, weights, backend, solution.raw_status)
            raise PlanningError(
                f"solver {backend.name} did not return a solution (status {solution.raw_status} "
                f"after {solution.iterations} iterations, {solution.solve_time_s:.2f} s). Try "
                "solver='piqp' or 'clarabel', or check the schedule with relax=True."
            )
        plan = self._make_plan(problem, solution, build_time)
        if relax:
            plan.extra["violations"] = [vars(v) for v in self._violations(problem, solution.x)]
        return plan

    def _plain_if_feasible(self, boundary, weights, backend, initial_guess, reference=None,
                           linearization=None, floor=None):
        """``relax=True``: the plain problem's plan if it is feasible (no violations), else None.

        The relaxed problem penalizes the slacks linearly (``relax_penalty``, 1e4); such an L1
        penalty is exact only when it exceeds the constraints' multipliers. A small CoM region
        (or large objective weights) makes those multipliers larger, and the relaxed optimum then
        trades a little violation for objective even though the problem is feasible (a 0.1 mm
        CoM box: 8 region "violations" up to 1.9 mm; a standing phase with ``margin`` weight
        1e3: 64 up to 13 mm). The least-violating plan of a feasible problem has no violation:
        that is the plain optimum, so it is tried first.
        """
        start = time.perf_counter()
        problem = self.problem(boundary, weights, False, reference, linearization, floor)
        build_time = time.perf_counter() - start
        solution = backend.solve(problem.qp(), initial_guess)
        if not solution.found:
            return None
        plan = self._make_plan(problem, solution, build_time)
        plan.extra["relaxed"] = True
        plan.extra["violations"] = []
        return plan

    def _make_plan(self, problem: CwcProblem, solution, build_time: float) -> CentroidalPlan:
        values = problem.unpack(solution.x)
        equality, inequality, bound = problem.qp().residuals(solution.x)
        phases = phase_records(self.schedule, self.n_edges, self.pyramid)
        return CentroidalPlan(
            planner="cwc",
            robot=self.robot,
            mass=self.mass,
            gravity=self.gravity,
            t=self.schedule.t.copy(),
            phase=self.schedule.phase_of_knot.copy(),
            phases=phases,
            r=values["r"],
            rd=values["rd"],
            rdd=values["rdd"],
            k_O=values["k_O"],
            k_O_dot=values["k_O_dot"],
            margin=values["margin"],
            s=values["s"],
            com_region={
                "kind": "ellipsoid" if problem.ellipsoid else "polytope",
                "per_phase": [r.to_dict() for r in self.regions],
            },
            weights=problem.weights.to_dict(problem.objective),
            disturbance_points=self.disturbance_points.copy(),
            disturbance_norm=self.disturbance_norm.copy(),
            boundary=problem.boundary.to_dict(),
            solver={
                "name": solution.solver,
                "status": solution.status,
                "raw_status": solution.raw_status,
                "iterations": solution.iterations,
                "build_time_s": build_time,
                "cone_time_s": self.cone_time_s,
                "solve_time_s": solution.solve_time_s,
                "n_variables": problem.n_variables,
                "n_paper_variables": problem.n_paper_variables,
                "n_auxiliary_variables": problem.n_auxiliary_variables,
                "n_constraints": problem.qp().n_constraints,
                "rows": problem.row_counts,
                "objective": problem.qp().objective(solution.x) + problem.objective_constant,
                "residuals": {"equality": equality, "inequality": inequality, "bounds": bound},
            },
            extra={
                "margin_lower_bound": self.margin_lower_bound,
                "momentum_bound": "eq. 22 (second-order cones)"
                if problem.ellipsoid
                else "linearized" if problem.linearization is not None
                else ("box-reduced" if problem.reduced else "vertices"),
                **({"momentum_linearization": {"r": problem.linearization[0].tolist(),
                                               "rd": problem.linearization[1].tolist()}}
                   if problem.linearization is not None else {}),
                "friction_pyramid": {"n_edges": self.n_edges, "kind": self.pyramid},
                "integration": "eq. 11: backward Euler on rdd and k_O_dot, midpoint on rd",
                "relaxed": problem.relax,
                "objective": problem.objective,
                **({"momentum_reference": problem.momentum_reference.tolist()}
                   if problem.momentum_reference is not None else {}),
                **({"worst_margin": float(values["worst_margin"][0]),
                    "com_target_height": float(problem.com_targets()[0, 2]
                                               - problem._support[0, 2])}
                   if problem.robust else {}),
            },
        )

    # ------------------------------------------------------------------ diagnosis
    def _check_boundary(self, boundary: BoundaryConditions) -> None:
        """The initial (and final, if pinned) CoM must lie in its region."""
        schedule = self.schedule
        first = self.regions[schedule.phase_of_knot[0]]
        if not first.contains(boundary.initial_com, 1e-9):
            raise PlanningError(
                f"the initial CoM {np.round(boundary.initial_com, 4).tolist()} m is outside the "
                f"CoM region of phase 0 ({schedule.phases[0].describe()}); start inside it.",
                phase=0,
                knot=0,
                cause="initial CoM outside its region",
            )
        if boundary.final_com is not None:
            last = schedule.phase_of_knot[-1]
            if not self.regions[last].contains(boundary.final_com, 1e-9):
                raise PlanningError(
                    f"the final CoM {boundary.final_com.tolist()} m is outside the CoM region of "
                    f"the last phase {last}.",
                    phase=int(last),
                    knot=schedule.n_knots - 1,
                    cause="final CoM outside its region",
                )

    def _static_margin(self, phase_index: int, region=None) -> float:
        """Max over r in the region of the margin of the static wrench [-m g; -r × m g] (an LP)."""
        from scipy.optimize import linprog

        region = self.regions[phase_index] if region is None else region
        if isinstance(region, ComEllipsoid):  # optimistic: blame only what surely fails
            region = region.bounding_box()
        cone = self.cones[phase_index]
        knots = self.schedule.knots_of_phase(phase_index)
        point = (
            self.disturbance_points[knots[0]]
            if len(knots)
            else self.schedule.phases[phase_index].support_center
        )
        abar = cone.margin_vectors(point, self.disturbance_norm)
        weight = self.mass * self.gravity
        # ε <= ā_f.(-m g) + ā_τ.(-r × m g) = ā_f.(-m g) + (skew(m g) ā_τ)... use (m g) × r
        # ā_τ.((m g) × r) = r.(ā_τ × m g)
        coefficient_r = np.cross(abar[:, 3:], weight)
        constant = -abar[:, :3] @ weight
        n_f = len(abar)
        a_ub = np.vstack(
            [
                np.hstack([-coefficient_r, np.ones((n_f, 1))]),
                np.hstack([region.A, np.zeros((len(region.b), 1))]),
            ]
        )
        b_ub = np.concatenate([constant, region.b])
        result = linprog(
            [0, 0, 0, -1], A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * 4, method="highs"
        )
        if result.status == 2:  # region empty
            return -np.inf
        return float(-result.fun) if result.status == 0 else np.inf

    def low_margin_warnings(
        self, plan: CentroidalPlan, threshold: float | None = None
    ) -> list[str]:
        """One line per phase where ``plan``'s margin is at or below ``threshold``, with the cause.

        Args:
            plan: A plan of this planner.
            threshold: Margin [wrench norm] at or below which a knot is reported; None: 1 % of
                the robot's weight m|g| [N] (a disturbance of 1 % of the weight tips or slides
                the robot there).

        Returns:
            Lines naming the phase, its knots (first-last, count), the smallest margin and the
            likely cause: *static* when even at rest the phase's best margin (an LP over its
            CoM region) is that low (friction, tilt or the region limit it), else *dynamic*
            (the motion through the phase uses the margin up: slower steps, the robust
            objective or a margin floor help).
        """
        limit = 0.01 * self.mass * float(np.linalg.norm(self.gravity)) if threshold is None else (
            float(threshold))
        low = np.flatnonzero(plan.margin <= limit)
        lines = []
        for phase_index in np.unique(plan.phase[low]):
            knots = low[plan.phase[low] == phase_index]
            phase = self.schedule.phases[int(phase_index)]
            static = self._static_margin(int(phase_index))
            if static <= limit:
                cause = (
                    f"static: at rest the best margin of this phase is {static:.2f} "
                    f"({self._static_cause(int(phase_index))})"
                )
            else:
                cause = (
                    f"dynamic: at rest this phase reaches {static:.2f}; the motion through it "
                    "uses the margin up (slower steps, objective='robust' or a margin floor help)"
                )
            lines.append(
                f"phase {int(phase_index)} ({phase.describe()}): margin "
                f"{plan.margin[knots].min():.2f} <= {limit:.2f} at {len(knots)} knot(s) "
                f"{int(knots[0])}-{int(knots[-1])}; {cause}"
            )
        return lines

    def _static_cause(self, phase_index: int) -> str:
        from scipy.optimize import linprog

        region = self.regions[phase_index]
        if isinstance(region, ComEllipsoid):
            region = region.bounding_box()
        probe = linprog(
            np.zeros(3), A_ub=region.A, b_ub=region.b, bounds=[(None, None)] * 3, method="highs"
        )
        if probe.status == 2:
            return "the CoM region of this phase is empty"
        phase = self.schedule.phases[phase_index]
        if any(
            contact.mu < np.tan(np.arccos(min(1.0, contact.normal[2])))
            for contact in phase.contacts
        ):
            return (
                "friction too low: a contact is steeper than its friction cone "
                "(mu < tan(tilt)); raise mu or reduce the tilt"
            )
        return (
            "CoM region too small for the stance or friction too low: the region does "
            "not reach above the support area; enlarge or move the region"
        )

    def _diagnose(self, boundary, weights, backend, raw_status) -> PlanningError:
        """Explain an infeasible schedule, naming its first phase and knot.

        The least-violating (relaxed) plan gives the violated knots; an LP per violated phase (can
        its contacts hold the robot at rest with the CoM in its region?) finds a static root cause
        (friction too low, region away from the stance), reported with its first knot; otherwise
        the first violated knot is reported with a timing (dynamic) cause.
        """
        problem = self.problem(boundary, weights, relax=True)
        # the caller's backend, then the others: the relaxed problem's large slack penalties are
        # badly scaled (PIQP with its sparse_ldlt KKT needed > 500 iterations on Talos's tilted
        # course with derived regions; sparse_ldlt_cond, the default, 62; Clarabel 64)
        names = [backend.name, "clarabel"] + ([] if self.is_ellipsoidal else ["piqp"])
        names = [n for n in dict.fromkeys(names) if n != backend.fallback]  # already ran inside
        tried = []
        for name in names:
            candidate = backend if name == backend.name else get_backend(name)
            solution = candidate.solve(problem.qp())
            tried.append(f"{name}: {solution.raw_status}")
            if solution.found:
                break
        if not solution.found:
            return PlanningError(
                f"the planning problem is infeasible (solver {backend.name}: {raw_status}) and "
                f"the relaxed problem could not be solved either ({'; '.join(tried)}); check "
                "the boundary conditions.",
                cause="unknown",
            )
        violations = self._violations(problem, solution.x)
        if not violations:
            return PlanningError(
                f"solver {backend.name} reported {raw_status}, but the relaxed problem has no "
                "violation: the solver is probably wrong; try solver='piqp' or 'clarabel'.",
                cause="solver",
            )
        first = violations[0]
        # a violated phase that cannot even hold the robot at rest is the root cause
        for phase_index in dict.fromkeys(v.phase for v in violations):
            if self._static_margin(phase_index) < self.margin_lower_bound:
                first = next(v for v in violations if v.phase == phase_index)
                break
        phase = self.schedule.phases[first.phase]
        static = self._static_margin(first.phase)
        if static < self.margin_lower_bound:
            cause = self._static_cause(first.phase)
            detail = (
                f"no CoM position in the phase's region lets its contacts hold the robot "
                f"even at rest (best static CWC margin {static:.3g})"
            )
        else:
            cause = (
                "timing too short: the CoM cannot reach the next phase's region in time (slow "
                "the transitions down, or use a larger CoM region, e.g. regions='gait-box')"
                if first.kind == "com_region"
                else "timing too short or friction too low: the wrench needed to move between "
                "the phases leaves the contact wrench cone"
            )
            detail = "the phase can hold the robot at rest, so the transitions are too fast"
        unit = " m" if first.kind == "com_region" else " (wrench norm, eq. 8)"
        return PlanningError(
            f"infeasible schedule: knot {first.knot} in phase {first.phase} "
            f"({phase.describe()}) violates its {first.kind.replace('_', ' ')} constraint by "
            f"{first.amount:.3g}{unit} in the least-violating plan ({len(violations)} knots "
            f"violate); {detail}. Likely cause: {cause}. Solver status: {raw_status}.",
            phase=first.phase,
            knot=first.knot,
            cause=cause,
        )

    def _violations(self, problem: CwcProblem, x: np.ndarray) -> list[Violation]:
        values = problem.unpack(x)
        out = []
        phase = self.schedule.phase_of_knot
        for kind, key, tol in (
            ("margin", "margin_slack", 1e-5),
            ("com_region", "region_slack", 1e-7),
        ):
            if key not in values:
                continue
            for knot in np.flatnonzero(values[key] > tol):
                out.append(Violation(int(knot), int(phase[knot]), kind, float(values[key][knot])))
        return sorted(out, key=lambda v: (v.knot, v.kind))
