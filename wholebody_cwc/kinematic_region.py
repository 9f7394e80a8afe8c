"""CoM admissible regions derived from the robot's kinematics (Sec. III-B, eqs. 14-18).

The paper bounds the CoM by a region "due to robot kinematics" and uses a hand-made box. Here the
region is derived from the URDF, in two stages:

1. **Per foot, offline** (:func:`generate_foot_regions`, cached in ``robots/<name>_com_region.json``
   by :func:`regenerate_regions`): with one sole flat at the origin, the set of CoM positions, in
   that sole's frame, that the robot reaches with the sole in place, the pelvis exactly upright
   (hence the torso upright) and every joint within its limits. Only the stance leg and the
   floating base move; the other leg, the torso, the arms and the head stay at the nominal
   posture. The set is explored by inverse kinematics (PlaCo, joint limits as QP constraints)
   along fixed rays from the nominal CoM, so every ray end point is a reached configuration. The
   convex hull of the ray ends is then made conservative: seeded random points inside it, its
   facet centroids and its edge midpoints are checked by IK, the vertices of a facet whose points
   fail are pulled in until every check point is reached, and the polytope is finally eroded by a
   margin (facets moved inward, the vertices re-taken where the rays leave the eroded polytope, so
   at most 26 vertices). See ``docs/com_regions.md``.
2. **Per phase, at planning time** (:func:`derived_regions`, no sampling): the intersection of the
   stance soles' polytopes placed at the soles' poses (tilted soles included), vertices by cdd
   (H → V), pruned to at most ``max_vertices`` vertices by dropping vertices (a subset's hull lies
   inside the intersection, so pruning only removes admissible points). Empty or degenerate
   intersections raise :class:`GeometryError` naming the phase.

:func:`soundness_check` verifies a region a posteriori with whole-body IK (every joint free, the
soles fixed at their footholds): for random CoM points of each phase's region it reports how many
are reached within 1 mm inside the joint limits.
"""

from __future__ import annotations

import hashlib
import json
import re
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .com_region import PAPER_BOX_HEIGHT, PAPER_BOX_SIZE, ComPolytope
from .contact_schedule import ContactSchedule
from .exceptions import GeometryError, InvalidInputError, RobotFileError
from .humanoid import FEET, Humanoid
from .robot_description import robots_directory

#: Format version of the cache files (bump when the generation method changes).
CACHE_VERSION = 1
#: Default number of random interior points checked by IK per foot.
DEFAULT_N_SAMPLES = 300
#: Default erosion of each per-foot polytope [m] (facets moved inward).
DEFAULT_MARGIN = 0.005
#: Default maximum number of vertices of a per-phase region (literal eq. 18 rows: 8 per vertex).
DEFAULT_MAX_VERTICES = 20
#: CoM accuracy that counts as "reached" [m].
REACH_TOLERANCE = 1e-3

_JOINT_LIMIT_TOLERANCE = 1e-6


# ====================================================================== polytope helpers
def _cdd_vertices(a: np.ndarray, b: np.ndarray, interior: np.ndarray | None = None) -> np.ndarray:
    """Vertices of ``{x | a x <= b}`` (cdd H → V); empty (0, 3) array if empty.

    cdd's floating-point pivoting can drop degenerate vertices (several facets through one
    vertex) when the origin is far from the polytope, so the problem is solved with the origin
    moved to ``interior`` (default: the Chebyshev centre), and the result is checked against
    qhull's halfspace intersection (volume); on a mismatch qhull's vertices are used.

    Raises:
        GeometryError: the polyhedron is unbounded.
    """
    import cdd

    a = np.asarray(a, float)
    b = np.asarray(b, float)
    if interior is None:
        radius, interior = _chebyshev_radius(a, b)
        if interior is None or radius <= 0:
            interior = np.zeros(a.shape[1])
    shifted = b - a @ interior
    matrix = cdd.matrix_from_array(
        np.hstack([shifted[:, None], -a]).tolist(), rep_type=cdd.RepType.INEQUALITY
    )
    try:
        generators = np.array(cdd.copy_generators(cdd.polyhedron_from_matrix(matrix)).array)
    except RuntimeError:  # cdd's float arithmetic: "Numerical inconsistency is found"
        return _qhull_vertices(a, shifted, interior)
    if generators.size == 0:
        return np.zeros((0, a.shape[1]))
    if np.any(np.abs(generators[:, 0]) < 0.5):
        raise GeometryError("the polyhedron {x | A x <= b} is unbounded (it has rays).")
    vertices = _unique_rows(generators[:, 1:] / generators[:, :1] + interior)
    if np.all(shifted > 1e-9) and len(vertices) >= 4:
        from scipy.spatial import HalfspaceIntersection

        try:
            qhull = HalfspaceIntersection(np.hstack([a, -shifted[:, None]]), np.zeros(a.shape[1]))
            reference = _unique_rows(qhull.intersections + interior, 1e-7)
        except Exception:  # qhull failure: keep cdd's answer
            return vertices
        volume, expected = _hull_volume(vertices), _hull_volume(reference)
        if abs(volume - expected) > 1e-6 * max(expected, 1e-12):
            return reference
    return vertices


def _cdd_facets(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Irredundant facets ``(A, b)`` (unit rows) of the hull of ``vertices`` (cdd V → H).

    Raises:
        GeometryError: the hull is not full-dimensional.
    """
    import cdd

    vertices = np.asarray(vertices, float)
    matrix = cdd.matrix_from_array(
        np.hstack([np.ones((len(vertices), 1)), vertices]).tolist(),
        rep_type=cdd.RepType.GENERATOR,
    )
    inequalities = cdd.copy_inequalities(cdd.polyhedron_from_matrix(matrix))
    if inequalities.lin_set:
        raise GeometryError(
            f"the hull of {len(vertices)} points is flat (not full-dimensional); a CoM region "
            "needs volume."
        )
    rows = np.array(inequalities.array)
    a, b = -rows[:, 1:], rows[:, 0]
    norms = np.linalg.norm(a, axis=1)
    keep = norms > 1e-12
    return a[keep] / norms[keep, None], b[keep] / norms[keep]


def _qhull_vertices(a: np.ndarray, shifted: np.ndarray, interior: np.ndarray) -> np.ndarray:
    """Vertices by Qhull's halfspace intersection around ``interior`` ((0, n) if not inside)."""
    from scipy.spatial import HalfspaceIntersection

    if not np.all(shifted > 1e-12):
        return np.zeros((0, a.shape[1]))
    qhull = HalfspaceIntersection(np.hstack([a, -shifted[:, None]]), np.zeros(a.shape[1]))
    return _unique_rows(qhull.intersections + interior, 1e-7)


def vertices_from_halfspaces(a, b) -> np.ndarray:
    """Vertices of the bounded polyhedron ``{x | a x <= b}``; (0, n) if empty.

    cdd H → V made robust to degenerate vertices (origin moved inside, qhull cross-check; see
    :func:`_cdd_vertices`).
    """
    return _cdd_vertices(np.asarray(a, float), np.asarray(b, float))


def halfspaces_from_vertices(vertices) -> tuple[np.ndarray, np.ndarray]:
    """Irredundant facets ``(A, b)`` with unit rows of the hull of ``vertices`` (cdd V → H)."""
    return _cdd_facets(np.asarray(vertices, float))


def _unique_rows(points: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    out: list[np.ndarray] = []
    for p in points:
        if not any(np.max(np.abs(p - q)) <= tolerance for q in out):
            out.append(p)
    return np.array(out).reshape(-1, points.shape[1])


def _hull_volume(points: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    try:
        return float(ConvexHull(points).volume)
    except Exception:  # qhull raises on flat point sets
        return 0.0


def _chebyshev_radius(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray | None]:
    """Chebyshev ball of ``{x | a x <= b}`` (rows of ``a`` unit): ``(radius, centre)``.

    The radius is negative when the polyhedron is empty (the least violation), ``-inf`` if the
    LP fails.
    """
    from scipy.optimize import linprog

    n = a.shape[1]
    result = linprog(
        np.r_[np.zeros(n), -1.0],
        A_ub=np.hstack([a, np.ones((len(a), 1))]),
        b_ub=b,
        bounds=[(None, None)] * n + [(None, 10.0)],
        method="highs",
    )
    if result.status != 0:
        return -np.inf, None
    return float(result.x[-1]), result.x[:n]


def prune_vertices(vertices: np.ndarray, max_vertices: int) -> np.ndarray:
    """Drop vertices greedily (least hull volume lost first) until at most ``max_vertices`` remain.

    Each round evaluates the volume lost by removing each vertex alone and removes up to a third
    of the excess at once (the cheapest ones), so large vertex sets prune in a few rounds.

    The hull of a subset of the vertices lies inside the original hull, so the result is an
    inner (conservative) approximation.
    """
    vertices = np.asarray(vertices, float)
    if int(max_vertices) != max_vertices or max_vertices < 4:
        raise InvalidInputError(f"max_vertices = {max_vertices}; expected an integer >= 4.")
    while len(vertices) > max_vertices:
        remaining = [_hull_volume(np.delete(vertices, k, axis=0)) for k in range(len(vertices))]
        # drop up to a third of the excess per round, the vertices whose removal costs least
        count = max(1, (len(vertices) - max_vertices) // 3)
        vertices = np.delete(vertices, np.argsort(remaining)[::-1][:count], axis=0)
    return vertices


def polytope_volume(region: ComPolytope) -> float:
    """Volume of a :class:`ComPolytope` [m^3] (hull of its vertices)."""
    return _hull_volume(np.asarray(region.vertices))


def sample_in_polytope(
    a: np.ndarray, b: np.ndarray, vertices: np.ndarray, n: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` uniform random points of ``{x | a x <= b}`` (rejection from the vertices' box)."""
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    out = np.zeros((0, vertices.shape[1]))
    while len(out) < n:
        candidates = rng.uniform(low, high, size=(max(64, 4 * n), vertices.shape[1]))
        inside = np.all(candidates @ a.T <= b + 1e-12, axis=1)
        out = np.vstack([out, candidates[inside]])
    return out[:n]


# ====================================================================== per-foot region
@dataclass(frozen=True)
class FootCoMRegion:
    """CoM positions reachable with one sole flat at the origin, in that sole's frame.

    The polytope is ``{s | A s <= b}`` with ``s`` the CoM in the sole frame (x forward, z up).

    Attributes:
        robot: Robot name.
        foot: ``"left"`` or ``"right"``.
        A: (n_f, 3) unit facet normals.
        b: (n_f,) offsets [m].
        vertices: (n_v, 3) vertices [m].
        center: Nominal CoM in the sole frame [m] (the rays' origin; inside the polytope).
        directions: (n_rays, 3) unit ray directions used for the exploration.
        ray_lengths: (n_rays,) reachable length along each ray found by IK [m].
        radii: (n_rays,) ray lengths kept after the conservative shrinking [m].
        seed: Seed of the random check points.
        n_samples: Number of random interior points checked by IK.
        margin: Erosion applied after shrinking [m].
        stats: Generation statistics (IK solves, failures, time, volumes).
    """

    robot: str
    foot: str
    A: np.ndarray
    b: np.ndarray
    vertices: np.ndarray
    center: np.ndarray
    directions: np.ndarray
    ray_lengths: np.ndarray
    radii: np.ndarray
    seed: int
    n_samples: int
    margin: float
    stats: dict = field(default_factory=dict)

    def contains(self, point, tolerance: float = 1e-9) -> bool:
        """Whether ``point`` (3,) in the sole frame [m] is inside the polytope."""
        return bool(np.all(self.A @ np.asarray(point, float) <= self.b + tolerance))

    @property
    def volume(self) -> float:
        """Volume [m^3]."""
        return _hull_volume(self.vertices)

    @property
    def height_range(self) -> tuple[float, float]:
        """Lowest and highest CoM height above the sole [m]."""
        return float(self.vertices[:, 2].min()), float(self.vertices[:, 2].max())

    def summary(self) -> str:
        """One line: size, volume, height range and IK checks (for the CLI)."""
        low, high = self.height_range
        checked = self.stats.get("points_checked", 0)
        failed = self.stats.get("points_failed", 0)
        return (
            f"{self.robot} {self.foot} sole: {len(self.vertices)} vertices, {len(self.b)} facets, "
            f"{self.volume * 1e3:.2f} L, CoM height {low:.3f}-{high:.3f} m, {checked} IK checks "
            f"({failed} failed, shrunk away), seed {self.seed}, margin {self.margin * 1e3:.1f} mm"
        )

    def placed(self, position, rotation) -> tuple[np.ndarray, np.ndarray]:
        """Halfspaces ``(A_w, b_w)`` of the polytope with the sole at ``position``, ``rotation``.

        A world point x is in the placed polytope iff ``A R^T (x - p) <= b``.
        """
        rotation = np.asarray(rotation, float)
        a_world = self.A @ rotation.T
        return a_world, self.b + a_world @ np.asarray(position, float)

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "robot": self.robot,
            "foot": self.foot,
            "A": self.A.tolist(),
            "b": self.b.tolist(),
            "vertices": self.vertices.tolist(),
            "center": self.center.tolist(),
            "directions": self.directions.tolist(),
            "ray_lengths": self.ray_lengths.tolist(),
            "radii": self.radii.tolist(),
            "seed": self.seed,
            "n_samples": self.n_samples,
            "margin": self.margin,
            "stats": self.stats,
        }

    @classmethod
    def from_dict(cls, data: dict) -> FootCoMRegion:
        """Inverse of :meth:`to_dict`."""
        arrays = ("A", "b", "vertices", "center", "directions", "ray_lengths", "radii")
        kwargs = {key: np.array(data[key], float) for key in arrays}
        return cls(
            robot=data["robot"],
            foot=data["foot"],
            seed=int(data["seed"]),
            n_samples=int(data["n_samples"]),
            margin=float(data["margin"]),
            stats=dict(data.get("stats", {})),
            **kwargs,
        )


def ray_directions() -> np.ndarray:
    """The 26 unit directions of the exploration rays (cube faces, edges and corners)."""
    grid = np.array(
        [
            [i, j, k]
            for i in (-1, 0, 1)
            for j in (-1, 0, 1)
            for k in (-1, 0, 1)
            if (i, j, k) != (0,) * 3
        ],
        float,
    )
    return grid / np.linalg.norm(grid, axis=1, keepdims=True)


# ====================================================================== PlaCo wrapper
def _import_placo():
    try:
        import placo
    except ImportError as error:  # pragma: no cover - placo is a dependency
        raise RobotFileError(
            "PlaCo is needed to derive CoM regions; install it with `pip install placo==0.10.2`."
        ) from error
    return placo


class _PlacoRobot:
    """PlaCo robot of a :class:`Humanoid` (geometry stripped from the URDF: loads in ms).

    PlaCo's RobotWrapper reads the URDF itself, so sole frames the description *adds* to the
    Pinocchio model (G1) are expressed as their parent link frame times the frame offset.
    """

    def __init__(self, humanoid: Humanoid):
        placo = _import_placo()
        self.humanoid = humanoid
        text = Path(humanoid.description.urdf_path).read_text()
        text = re.sub(r"<visual\b.*?</visual>", "", text, flags=re.S)
        text = re.sub(r"<collision\b.*?</collision>", "", text, flags=re.S)
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "robot.urdf"
            path.write_text(text)
            self.robot = placo.RobotWrapper(str(path), placo.Flags.ignore_collisions)
        model = humanoid.model
        if list(self.robot.model.names) != list(model.names) or self.robot.model.nq != model.nq:
            raise RobotFileError(
                f"PlaCo and Pinocchio load {humanoid.description.urdf_path} with different "
                "joints; cannot derive CoM regions."
            )
        self.root_body = next(
            frame.name
            for frame in model.frames
            if frame.parentJoint == 1 and frame.type == pin.FrameType.BODY
        )
        link_frames = set(self.robot.frame_names())
        self.sole_link: dict[str, tuple[str, pin.SE3]] = {}
        for foot in FEET:
            frame = model.frames[humanoid.frame_id(humanoid.sole_frame(foot))]
            offset = pin.SE3.Identity()  # link <- sole
            while frame.name not in link_frames:
                parent = model.frames[frame.parentFrame]
                offset = parent.placement.inverse() * frame.placement * offset
                frame = parent
            self.sole_link[foot] = (frame.name, offset)
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()

    def link_target(self, foot: str, sole_pose: pin.SE3) -> np.ndarray:
        """4x4 world pose of the sole's URDF link when the sole is at ``sole_pose``."""
        _, offset = self.sole_link[foot]
        return (sole_pose * offset.inverse()).homogeneous

    def set_q(self, q: np.ndarray) -> None:
        self.robot.state.q = np.array(q, float)
        self.robot.update_kinematics()

    @property
    def q(self) -> np.ndarray:
        return self.robot.state.q.copy()

    def com(self) -> np.ndarray:
        return np.array(self.robot.com_world())

    def within_limits(self, q: np.ndarray) -> bool:
        q = np.asarray(q)[7:]
        return bool(
            np.all(q >= self.lower[7:] - _JOINT_LIMIT_TOLERANCE)
            and np.all(q <= self.upper[7:] + _JOINT_LIMIT_TOLERANCE)
        )


class _ComIk:
    """IK toward CoM targets with PlaCo; tasks and masks are configured by the caller."""

    def __init__(self, placo_robot: _PlacoRobot):
        placo = _import_placo()
        self.pr = placo_robot
        self.solver = placo.KinematicsSolver(placo_robot.robot)
        self.solver.enable_joint_limits(True)
        self.solver.dt = 0.01
        self.com_task = self.solver.add_com_task(np.zeros(3))
        self.com_task.configure("com", "soft", 1.0)
        self.n_solves = 0

    def iterate(
        self,
        target: np.ndarray,
        iterations: int,
        tolerance: float,
        step_tolerance: float | None = None,
    ) -> float:
        """Up to ``iterations`` solves toward ``target``; returns the CoM error [m].

        Stops once the CoM error is below ``tolerance`` [m] and, if ``step_tolerance`` is given,
        the last step is below it (the hard tasks have settled). Returns inf if the QP failed.
        """
        placo = _import_placo()
        self.com_task.target_world = np.asarray(target, float)
        error = np.inf
        for _ in range(iterations):
            try:
                dq = self.solver.solve(True)
            except (RuntimeError, placo.QPError):
                self.pr.robot.update_kinematics()
                return np.inf
            self.pr.robot.update_kinematics()
            self.n_solves += 1
            error = float(np.linalg.norm(self.pr.com() - target))
            if error < tolerance and (
                step_tolerance is None or float(np.linalg.norm(dq)) < step_tolerance
            ):
                break
        return error

    def reach(
        self,
        start_q: np.ndarray,
        target: np.ndarray,
        step: float = 0.01,
        iterations_per_step: int = 4,
        final_iterations: int = 60,
        tolerance: float = 1e-4,
        step_tolerance: float | None = None,
    ) -> tuple[float, np.ndarray]:
        """Continuation from ``start_q`` to a CoM ``target``: ``(final CoM error [m], q)``.

        The CoM target moves from the CoM at ``start_q`` to ``target`` in steps of ``step`` [m]
        (a few solves each), then up to ``final_iterations`` solves converge.
        """
        self.pr.set_q(start_q)
        start = self.pr.com()
        target = np.asarray(target, float)
        n = max(1, int(np.ceil(np.linalg.norm(target - start) / step)))
        for k in range(1, n):
            self.iterate(start + (k / n) * (target - start), iterations_per_step, 0.0)
        error = self.iterate(target, final_iterations, tolerance, step_tolerance)
        return error, self.pr.q


def _chain_joints(model: pin.Model, frame_id: int) -> list[str]:
    """Names of the 1-DoF joints between the root and a frame."""
    names = []
    joint = model.frames[frame_id].parentJoint
    while joint > 1:
        names.append(model.names[joint])
        joint = model.parents[joint]
    return names[::-1]


def _sole_at_origin(humanoid: Humanoid, foot: str) -> np.ndarray:
    """The nominal configuration moved rigidly so that ``foot``'s sole frame is the world frame."""
    q = humanoid.q_nominal.copy()
    sole = humanoid.sole_pose(q, foot)
    q[:7] = pin.SE3ToXYZQUAT(sole.inverse() * pin.XYZQUATToSE3(q[:7]))
    return q


class _FootExplorer:
    """IK with one sole fixed at the origin, the pelvis upright and only the stance leg free."""

    def __init__(self, humanoid: Humanoid, foot: str, placo_robot: _PlacoRobot | None = None):
        self.pr = placo_robot or _PlacoRobot(humanoid)
        self.q0 = _sole_at_origin(humanoid, foot)
        self.pr.set_q(self.q0)
        self.center = self.pr.com()
        self.anchor_points: list[np.ndarray] = [self.center]
        self.anchor_q: list[np.ndarray] = [self.q0.copy()]
        self.ik = _ComIk(self.pr)
        solver = self.ik.solver
        free = set(_chain_joints(humanoid.model, humanoid.frame_id(humanoid.sole_frame(foot))))
        for name in list(humanoid.model.names)[2:]:
            if name not in free:
                solver.mask_dof(name)
        link, _ = self.pr.sole_link[foot]
        sole_task = solver.add_frame_task(link, self.pr.link_target(foot, pin.SE3.Identity()))
        sole_task.configure("sole", "hard", 1.0)
        pelvis = self.pr.robot.get_T_world_frame(self.pr.root_body)[:3, :3]
        solver.add_orientation_task(self.pr.root_body, pelvis).configure("pelvis", "hard", 1.0)
        solver.add_regularization_task(1e-6)

    def ray_length(self, direction: np.ndarray, max_length: float = 1.0) -> float:
        """Reachable length along ``center + t direction`` by IK continuation (1 mm resolution).

        The configurations met on the way become warm starts (anchors) of :meth:`reaches`.
        """
        self.pr.set_q(self.q0)
        good_q, t, step = self.q0.copy(), 0.0, 0.01
        while step > 0.9e-3 and t + step <= max_length:
            error = self.ik.iterate(self.center + (t + step) * direction, 30, 1e-4)
            if error < 1e-4:
                t += step
                good_q = self.pr.q
                self._add_anchor(self.pr.com(), good_q)
            else:
                self.pr.set_q(good_q)
                step *= 0.5
        return t

    def _add_anchor(self, point: np.ndarray, q: np.ndarray) -> None:
        self.anchor_points.append(np.asarray(point, float))
        self.anchor_q.append(np.asarray(q, float))

    def reaches(self, point: np.ndarray) -> bool:
        """Whether IK reaches ``point`` within 1 mm (continuation from the nearest reached CoM)."""
        anchors = np.array(self.anchor_points)
        nearest = int(np.argmin(np.linalg.norm(anchors - point, axis=1)))
        error, q = self.ik.reach(
            self.anchor_q[nearest], point, step=0.01, iterations_per_step=3, final_iterations=40
        )
        ok = error < REACH_TOLERANCE and self.pr.within_limits(q)
        if ok:
            self._add_anchor(self.pr.com(), q)
        return ok


def _check_points(vertices: np.ndarray) -> np.ndarray:
    """Facet centroids and edge midpoints of the hull of ``vertices`` (boundary check points)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices)
    points = [vertices[simplex].mean(axis=0) for simplex in hull.simplices]
    edges = set()
    for simplex in hull.simplices:
        for i in range(3):
            edges.add(tuple(sorted((simplex[i], simplex[(i + 1) % 3]))))
    points += [0.5 * (vertices[i] + vertices[j]) for i, j in sorted(edges)]
    return np.array(points)


def _generate_one_foot(
    humanoid: Humanoid,
    foot: str,
    seed: int,
    n_samples: int,
    margin: float,
    placo_robot: _PlacoRobot,
    progress: bool,
    max_rounds: int = 40,
) -> FootCoMRegion:
    from scipy.spatial import ConvexHull
    from tqdm import tqdm

    explorer = _FootExplorer(humanoid, foot, placo_robot)
    center = explorer.center
    directions = ray_directions()
    bar = tqdm(
        total=len(directions) + n_samples,
        desc=f"{humanoid.name} {foot} sole",
        unit="IK",
        disable=not progress,
        leave=progress,
    )
    lengths = np.zeros(len(directions))
    for k, direction in enumerate(directions):
        lengths[k] = explorer.ray_length(direction)
        bar.update(1)
    if np.any(lengths <= margin):
        raise GeometryError(
            f"{humanoid.name} {foot} sole: the nominal CoM is at the edge of the reachable set "
            f"(ray lengths {np.round(lengths, 3).tolist()} m); check the nominal posture."
        )
    rng = np.random.default_rng([seed, FEET.index(foot)])
    radii = lengths.copy()
    samples = np.zeros((0, 3))  # random points drawn so far, inside the current hull
    passed: set[tuple] = set()  # points IK reached (stay reachable when the hull shrinks)
    n_failed = n_checked = n_random_checked = 0
    failed_points: list[list[float]] = []
    for _ in range(max_rounds):
        vertices = center + radii[:, None] * directions
        hull = ConvexHull(vertices)
        a, b = hull.equations[:, :3], -hull.equations[:, 3]
        samples = samples[np.all(samples @ a.T <= b + 1e-12, axis=1)]
        if len(samples) < n_samples:
            extra = sample_in_polytope(a, b, vertices, n_samples - len(samples), rng)
            samples = np.vstack([samples, extra])
        boundary = _check_points(vertices)
        failures = []
        for is_random, point in [(False, p) for p in boundary] + [(True, p) for p in samples]:
            key = tuple(np.round(point, 12))
            if key in passed:
                continue
            n_checked += 1
            if is_random and n_random_checked < n_samples:
                n_random_checked += 1
                bar.update(1)
            if explorer.reaches(point):
                passed.add(key)
            else:
                failures.append(point)
        if not failures:
            break
        n_failed += len(failures)
        failed_points += [np.round(point, 4).tolist() for point in failures]
        # pull in the vertices of the facet each failing point lies behind (seen from the centre)
        for point in failures:
            u = point - center
            facet = int(np.argmax((a @ u) / np.maximum(b - a @ center, 1e-12)))
            radii[hull.simplices[facet]] *= 0.95
    else:
        raise GeometryError(
            f"{humanoid.name} {foot} sole: the CoM polytope still has unreachable points after "
            f"{max_rounds} shrinking rounds."
        )
    bar.update(bar.total - bar.n)
    bar.close()
    # erosion: move every facet inward by ``margin``, then keep, on each ray, the point where it
    # leaves the eroded polytope (their hull lies inside it and has at most n_rays vertices)
    a_hull, b_hull = _cdd_facets(center + radii[:, None] * directions)
    slack = b_hull - margin - a_hull @ center
    if np.any(slack <= 0):
        raise GeometryError(
            f"{humanoid.name} {foot} sole: a margin of {margin} m erodes the nominal CoM away; "
            "use a smaller margin."
        )
    along = directions @ a_hull.T  # (n_rays, n_facets)
    eroded = np.min(np.where(along > 1e-12, slack / np.maximum(along, 1e-12), np.inf), axis=1)
    vertices = _unique_rows(center + eroded[:, None] * directions)
    vertices = vertices[np.sort(ConvexHull(vertices).vertices)]  # drop non-extreme ray points
    a_final, b_final = _cdd_facets(vertices)
    region = FootCoMRegion(
        robot=humanoid.name,
        foot=foot,
        A=a_final,
        b=b_final,
        vertices=vertices,
        center=center,
        directions=directions,
        ray_lengths=lengths,
        radii=radii,
        seed=int(seed),
        n_samples=int(n_samples),
        margin=float(margin),
        stats={
            "ik_solves": explorer.ik.n_solves,
            "points_checked": n_checked,
            "points_failed": n_failed,
            "volume_ray_hull_m3": _hull_volume(center + lengths[:, None] * directions),
            "volume_shrunk_m3": _hull_volume(center + radii[:, None] * directions),
            "volume_m3": _hull_volume(vertices),
            "failed_points": failed_points,
        },
    )
    if not region.contains(center):
        raise GeometryError(
            f"{humanoid.name} {foot} sole: the eroded polytope lost the nominal CoM; use a smaller "
            f"margin than {margin} m."
        )
    return region


def generate_foot_regions(
    humanoid: Humanoid,
    seed: int = 0,
    n_samples: int = DEFAULT_N_SAMPLES,
    margin: float = DEFAULT_MARGIN,
    progress: bool = True,
) -> dict[str, FootCoMRegion]:
    """Derive the per-foot CoM polytopes of ``humanoid`` from its kinematics (seconds).

    For each foot: 26 IK rays from the nominal CoM (sole flat at the origin, pelvis upright, only
    the stance leg and the floating base free, joint limits enforced), hull of the ray ends,
    shrinking until ``n_samples`` seeded random interior points plus every facet centroid and edge
    midpoint are reached by IK within 1 mm, then erosion by ``margin`` [m].

    Args:
        humanoid: The robot.
        seed: Seed of the random check points (the result is deterministic for a given seed).
        n_samples: Random interior points checked per foot.
        margin: Inward offset of every facet after shrinking [m].
        progress: Show a tqdm progress bar.

    Returns:
        ``{"left": FootCoMRegion, "right": FootCoMRegion}``.
    """
    if int(n_samples) != n_samples or n_samples < 0:
        raise InvalidInputError(f"n_samples = {n_samples}; expected an integer >= 0.")
    if not np.isfinite(margin) or margin < 0:
        raise InvalidInputError(f"margin = {margin} m; expected >= 0.")
    placo_robot = _PlacoRobot(humanoid)
    return {
        foot: _generate_one_foot(
            humanoid, foot, int(seed), int(n_samples), float(margin), placo_robot, progress
        )
        for foot in FEET
    }


# ====================================================================== cache
def cache_path(robot_name: str) -> Path:
    """Cache file of a robot's per-foot CoM polytopes: ``robots/<name>_com_region.json``."""
    return robots_directory() / f"{robot_name}_com_region.json"


def model_fingerprint(humanoid: Humanoid) -> str:
    """Short hash of what the regions depend on (joint limits, inertias, nominal posture, soles)."""
    model = humanoid.model
    parts = [
        model.lowerPositionLimit,
        model.upperPositionLimit,
        np.array([inertia.mass for inertia in model.inertias]),
        np.concatenate([inertia.lever for inertia in model.inertias]),
        humanoid.q_nominal[7:],
        np.concatenate([humanoid.sole_pose(humanoid.q_nominal, f).translation for f in FEET]),
    ]
    text = ";".join(",".join(f"{v:.6e}" for v in np.ravel(p)) for p in parts)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def regions_to_json(humanoid: Humanoid, regions: dict[str, FootCoMRegion]) -> dict:
    """Cache-file content for ``regions``."""
    first = regions[FEET[0]]
    return {
        "format": "wholebody_cwc.com_region",
        "version": CACHE_VERSION,
        "robot": humanoid.name,
        "model_fingerprint": model_fingerprint(humanoid),
        "method": (
            "per-foot IK rays (26 directions) from the nominal CoM, sole flat at the origin, "
            "pelvis upright, stance leg + floating base free, joint limits; hull shrunk until "
            "seeded random interior points, facet centroids and edge midpoints are reached "
            "within 1 mm; facets eroded by margin"
        ),
        "seed": first.seed,
        "n_samples": first.n_samples,
        "margin": first.margin,
        "feet": {foot: regions[foot].to_dict() for foot in FEET},
    }


def regenerate_regions(
    robot: str | Humanoid,
    seed: int = 0,
    n_samples: int = DEFAULT_N_SAMPLES,
    margin: float = DEFAULT_MARGIN,
    progress: bool = True,
    path: str | Path | None = None,
) -> Path:
    """Derive a robot's per-foot CoM polytopes and write the cache (``wholebody-cwc regions``).

    Args:
        robot: Registry name (``"talos"``, ``"g1"``) or a :class:`Humanoid`.
        seed: Seed of the random check points.
        n_samples: Random interior points checked by IK per foot.
        margin: Erosion of each polytope [m].
        progress: Show tqdm progress bars.
        path: Output file (default :func:`cache_path`).

    Returns:
        The path written.
    """
    humanoid = robot if isinstance(robot, Humanoid) else Humanoid.from_name(robot)
    regions = generate_foot_regions(humanoid, seed, n_samples, margin, progress)
    path = Path(path) if path is not None else cache_path(humanoid.name)
    path.write_text(json.dumps(regions_to_json(humanoid, regions), indent=1) + "\n")
    return path


def load_foot_regions(
    robot: str | Humanoid, path: str | Path | None = None
) -> dict[str, FootCoMRegion]:
    """Read the cached per-foot CoM polytopes (never samples).

    Args:
        robot: Robot name or :class:`Humanoid` (then the model fingerprint is checked too).
        path: Cache file (default :func:`cache_path`).

    Raises:
        RobotFileError: the cache is missing or malformed (the message gives the command that
            regenerates it).
    """
    name = robot.name if isinstance(robot, Humanoid) else str(robot)
    path = Path(path) if path is not None else cache_path(name)
    command = f"`wholebody-cwc regions --robot {name}`"
    if not path.is_file():
        raise RobotFileError(
            f"no kinematic CoM region cache for robot {name!r} ({path} is missing); generate it "
            f"with {command} (a few seconds)."
        )
    try:
        data = json.loads(path.read_text())
        if data.get("format") != "wholebody_cwc.com_region" or data.get("version") != CACHE_VERSION:
            raise RobotFileError(
                f"{path} has format {data.get('format')!r} version {data.get('version')!r}; "
                f"expected version {CACHE_VERSION}: regenerate it with {command}."
            )
        if data["robot"] != name:
            raise RobotFileError(
                f"{path} holds the regions of {data['robot']!r}, not {name!r}; regenerate it "
                f"with {command}."
            )
        regions = {foot: FootCoMRegion.from_dict(data["feet"][foot]) for foot in FEET}
    except (KeyError, TypeError, ValueError) as error:
        if isinstance(error, RobotFileError):
            raise
        raise RobotFileError(
            f"{path} is malformed ({error}); regenerate it with {command}."
        ) from error
    if isinstance(robot, Humanoid) and data.get("model_fingerprint") != model_fingerprint(robot):
        warnings.warn(
            f"{path} was generated for another model of {name!r} (fingerprint mismatch); "
            f"regenerate it with {command}.",
            stacklevel=2,
        )
    return regions


# ====================================================================== per-phase regions
def intersect_placed(
    placements,
    max_vertices: int | None = DEFAULT_MAX_VERTICES,
    min_radius: float = 1e-3,
    extra: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intersection of per-foot polytopes placed at sole poses: ``(A, b, vertices)``.

    Args:
        placements: Iterable of ``(FootCoMRegion, position, rotation)``.
        max_vertices: Prune to at most this many vertices (None: keep all).
        min_radius: Intersections whose largest inner ball is smaller than this [m] count as
            empty (a CoM region thinner than 2 mm is useless to the planner).
        extra: Further halfspaces ``(A, b)`` to intersect with (a global bound).

    Raises:
        GeometryError: the intersection is empty or thinner than ``2 min_radius``.
    """
    rows = [region.placed(position, rotation) for region, position, rotation in placements]
    if extra is not None:
        rows.append((np.asarray(extra[0], float), np.asarray(extra[1], float)))
    a = np.vstack([r[0] for r in rows])
    b = np.concatenate([r[1] for r in rows])
    radius, _ = _chebyshev_radius(a, b)
    if radius < min_radius:
        if radius == -np.inf:
            detail = "the intersection LP failed"
        elif radius < 0:
            detail = (
                f"they miss each other: the best point violates a facet by {-radius * 1e3:.1f} mm"
            )
        else:
            detail = f"the intersection is only {2e3 * radius:.2f} mm thick"
        raise GeometryError(f"the stance soles' CoM polytopes do not intersect ({detail})")
    vertices = _cdd_vertices(a, b)
    if max_vertices is not None and len(vertices) > max_vertices:
        vertices = prune_vertices(vertices, max_vertices)
    a_out, b_out = _cdd_facets(vertices)
    return a_out, b_out, vertices


def derived_regions(
    schedule: ContactSchedule,
    humanoid: Humanoid | str,
    foot_regions: dict[str, FootCoMRegion] | None = None,
    max_vertices: int | None = DEFAULT_MAX_VERTICES,
    height_band: tuple[float, float] | None = None,
) -> list[ComPolytope]:
    """Kinematic CoM region of every phase: the intersection of its stance soles' polytopes.

    Each stance sole's cached polytope is placed at the contact's pose (``ContactSurface.position``,
    ``.rotation``: the sole frame on the surface, tilted soles included) and the placed polytopes
    are intersected (cdd, H → V). No sampling happens here.

    Args:
        schedule: The contact schedule (its phases' ``feet`` name the stance soles).
        humanoid: The robot (or its name) whose cache is read (see :func:`load_foot_regions`).
        foot_regions: Per-foot polytopes to use instead of the cache.
        max_vertices: Prune each region to at most this many vertices (conservative; None keeps
            all). The planner's literal eq. 18 has 8 rows per vertex and knot.
        height_band: Optional global bound ``(low, high)`` [m] on the CoM height above the
            mean height of the stance soles (e.g. to stay near the nominal height like the
            paper's box, or out of deep squats); None (default) uses the kinematics alone, which
            already bound the region in every direction.

    Returns:
        One :class:`ComPolytope` per phase (``ContactSchedule.phases`` order).

    Raises:
        GeometryError: a phase's region is empty (the message names the phase and its soles).
    """
    regions = foot_regions if foot_regions is not None else load_foot_regions(humanoid)
    if height_band is not None:
        low, high = (float(v) for v in height_band)
        if not (np.isfinite(low) and np.isfinite(high) and low < high):
            raise InvalidInputError(f"height_band = {height_band}; expected finite low < high [m].")
    out = []
    # the intersection commutes with translations: phases whose soles have the same relative
    # placement (a regular walk) share one computation, translated by the first sole's position
    cache: dict[tuple, tuple] = {}
    for k, phase in enumerate(schedule.phases):
        origin = np.asarray(phase.contacts[0].position, float)
        key = tuple(
            (
                foot,
                tuple(np.round(c.position - origin, 12)),
                tuple(np.round(c.rotation, 12).ravel()),
            )
            for foot, c in zip(phase.feet, phase.contacts, strict=True)
        )
        if key not in cache:
            placements = [
                (regions[foot], contact.position - origin, contact.rotation)
                for foot, contact in zip(phase.feet, phase.contacts, strict=True)
            ]
            extra = None
            if height_band is not None:
                z = float(np.mean([c.position[2] for c in phase.contacts]) - origin[2])
                extra = (
                    np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]),
                    np.array([z + high, -z - low]),
                )
            try:
                cache[key] = intersect_placed(placements, max_vertices, extra=extra)
            except GeometryError as error:
                soles = ", ".join(
                    f"{foot} on {c.name!r} at {np.round(c.position, 3).tolist()} m"
                    for foot, c in zip(phase.feet, phase.contacts, strict=True)
                )
                hint = (
                    "The footholds are too far apart (or too different in height/tilt) for both "
                    "legs to reach a common CoM; move them closer"
                    if len(phase.contacts) > 1
                    else "Widen height_band"
                )
                raise GeometryError(
                    f"phase {k} ({phase.describe()}): empty kinematic CoM region: {error}. "
                    f"Soles: {soles}. {hint}."
                ) from error
        a, b, vertices = cache[key]
        out.append(ComPolytope(a, b + a @ origin, vertices + origin))
    return out


def single_foot_region(
    region: FootCoMRegion, position=(0.0, 0.0, 0.0), rotation=None
) -> ComPolytope:
    """One per-foot polytope placed at a sole pose, as a :class:`ComPolytope`."""
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, float)
    a, b = region.placed(position, rotation)
    vertices = np.asarray(position, float) + region.vertices @ rotation.T
    return ComPolytope(a, b, vertices)


# ====================================================================== soundness check
@dataclass
class PhaseSoundness:
    """Whole-body IK check of one phase's CoM region.

    Attributes:
        phase: Phase index.
        kind: ``"single"`` or ``"double"``.
        feet: Stance feet.
        tilted: Whether a stance sole is tilted (normal not vertical).
        n_points: Points tried.
        n_reached: Points reached within :data:`REACH_TOLERANCE` inside the joint limits.
        max_error: Largest final CoM error [m] among reached points.
        max_pelvis_tilt_deg: Largest pelvis tilt from vertical among reached points [deg].
        volume: Region volume [m^3].
        height_range: (min, max) CoM height of the region above the lowest stance sole [m].
        failures: CoM points not reached [m].
    """

    phase: int
    kind: str
    feet: tuple[str, ...]
    tilted: bool
    n_points: int
    n_reached: int
    max_error: float
    max_pelvis_tilt_deg: float
    volume: float
    height_range: tuple[float, float]
    failures: list = field(default_factory=list)

    @property
    def rate(self) -> float:
        """Fraction of points reached."""
        return self.n_reached / self.n_points if self.n_points else 1.0


class _WholeBodyIk:
    """Whole-body IK: stance soles fixed (hard), every joint free, CoM soft, posture regularized."""

    def __init__(
        self, humanoid: Humanoid, placo_robot: _PlacoRobot, phase, pelvis_reference: str = "stance"
    ):
        self.humanoid = humanoid
        self.pr = placo_robot
        self.ik = _ComIk(placo_robot)
        solver = self.ik.solver
        # start: the nominal posture placed on the (mean) stance sole pose
        poses = [pin.SE3(c.rotation, c.position) for c in phase.contacts]
        nominal = [humanoid.sole_pose(humanoid.q_nominal, f) for f in phase.feet]
        if len(poses) == 1:
            shift = poses[0] * nominal[0].inverse()
        else:
            mean_pose = pin.SE3.Interpolate(poses[0], poses[1], 0.5)
            mean_nominal = pin.SE3.Interpolate(nominal[0], nominal[1], 0.5)
            shift = mean_pose * mean_nominal.inverse()
        q = humanoid.q_nominal.copy()
        self.pr.set_q(q)
        nominal_pelvis = self.pr.robot.get_T_world_frame(self.pr.root_body)[:3, :3].copy()
        q[:7] = pin.SE3ToXYZQUAT(shift * pin.XYZQUATToSE3(q[:7]))
        self.pr.set_q(q)
        self.sole_tasks = []
        for foot, pose in zip(phase.feet, poses, strict=True):
            link, _ = self.pr.sole_link[foot]
            task = solver.add_frame_task(link, self.pr.link_target(foot, pose))
            task.configure(f"{foot}_sole", "soft", 100.0, 100.0)
            self.sole_tasks.append((f"{foot}_sole", task, link, self.pr.link_target(foot, pose)))
        # weak pull of the pelvis toward its nominal orientation relative to the (mean) stance
        # sole, as in the per-foot regions ("stance"), or toward upright in world ("upright")
        if pelvis_reference == "stance":
            reference = shift.rotation @ nominal_pelvis
        else:
            yaw = float(np.arctan2(shift.rotation[1, 0], shift.rotation[0, 0]))
            reference = pin.utils.rpyToMatrix(0.0, 0.0, yaw) @ nominal_pelvis
        solver.add_orientation_task(self.pr.root_body, reference).configure("pelvis", "soft", 1e-3)
        posture = solver.add_joints_task()
        posture.set_joints(
            {
                name: float(humanoid.q_nominal[humanoid.model.joints[j].idx_q])
                for j, name in enumerate(humanoid.model.names)
                if j > 1
            }
        )
        posture.configure("posture", "soft", 1e-7)
        solver.add_regularization_task(1e-6)
        self.ik.com_task.configure("com", "soft", 1.0)
        self.ik.iterate(self.pr.com(), 200, 0.0)  # bring the soles onto the footholds
        for name, task, _, _ in self.sole_tasks:
            task.configure(name, "hard", 1.0, 1.0)
        self.home = self.pr.q

    def sole_error(self) -> float:
        """Largest sole position [m] / orientation [rad] error at the current configuration."""
        errors = [0.0]
        for _, _, link, target in self.sole_tasks:
            current = pin.SE3(self.pr.robot.get_T_world_frame(link))
            errors.append(float(np.max(np.abs(pin.log6(pin.SE3(target).inverse() * current)))))
        return max(errors)


def _pelvis_tilt_deg(placo_robot: _PlacoRobot) -> float:
    rotation = placo_robot.robot.get_T_world_frame(placo_robot.root_body)[:3, :3]
    return float(np.degrees(np.arccos(np.clip(rotation[2, 2], -1.0, 1.0))))


def soundness_check(
    humanoid: Humanoid,
    schedule: ContactSchedule,
    regions: list[ComPolytope],
    n_points: int = 40,
    seed: int = 0,
    phases: list[int] | None = None,
    progress: bool = False,
    pelvis_reference: str = "stance",
) -> list[PhaseSoundness]:
    """Check a schedule's CoM regions with whole-body IK.

    For each selected phase, ``n_points`` seeded uniform random CoM points of its region are
    targeted by IK with the stance soles fixed at their footholds (hard tasks), every joint free
    within its limits, a weak posture regularization and a weak upright-pelvis task; a point
    counts as reached when the final CoM error is below 1 mm, the soles are in place and every
    joint is within its limits.

    Args:
        humanoid: The robot.
        schedule: The contact schedule.
        regions: One CoM region per phase (e.g. :func:`derived_regions`).
        n_points: Random points per phase.
        seed: Seed of the points.
        phases: Phase indices to check (default: every phase with a distinct stance).
        progress: Show a tqdm progress bar.
        pelvis_reference: Orientation the weak pelvis task pulls toward: ``"stance"`` (nominal
            pelvis orientation relative to the mean stance sole, the frame in which the per-foot
            regions were derived) or ``"upright"`` (vertical in world, stance heading).

    Returns:
        One :class:`PhaseSoundness` per checked phase.
    """
    from tqdm import tqdm

    if pelvis_reference not in ("stance", "upright"):
        raise InvalidInputError(
            f"pelvis_reference = {pelvis_reference!r}; expected 'stance' or 'upright'."
        )
    if phases is None:
        phases, seen = [], set()
        for k, phase in enumerate(schedule.phases):
            key = tuple(c.name for c in phase.contacts)
            if key not in seen:
                seen.add(key)
                phases.append(k)
    placo_robot = _PlacoRobot(humanoid)
    rng = np.random.default_rng(seed)
    results = []
    bar = tqdm(total=n_points * len(phases), desc="soundness", unit="pt", disable=not progress)
    for k in phases:
        phase, region = schedule.phases[k], regions[k]
        a, b = np.asarray(region.A), np.asarray(region.b)
        vertices = np.asarray(region.vertices)
        _, center = _chebyshev_radius(
            a / np.linalg.norm(a, axis=1, keepdims=True), b / np.linalg.norm(a, axis=1)
        )
        body = _WholeBodyIk(humanoid, placo_robot, phase, pelvis_reference)
        _, home = body.ik.reach(body.home, center, tolerance=1e-5, step_tolerance=1e-8)
        points = sample_in_polytope(a, b, vertices, n_points, rng)
        reached, max_error, max_tilt, failures = 0, 0.0, 0.0, []
        for point in points:
            error, q = body.ik.reach(
                home,
                point,
                step=0.01,
                iterations_per_step=3,
                final_iterations=100,
                tolerance=1e-5,
                step_tolerance=1e-8,
            )
            ok = (
                error < REACH_TOLERANCE
                and placo_robot.within_limits(q)
                and body.sole_error() < 1e-6
            )
            if ok:
                reached += 1
                max_error = max(max_error, error)
                max_tilt = max(max_tilt, _pelvis_tilt_deg(placo_robot))
            else:
                failures.append(point.tolist())
            bar.update(1)
        ground = min(c.position[2] for c in phase.contacts)
        results.append(
            PhaseSoundness(
                phase=k,
                kind=phase.kind,
                feet=tuple(phase.feet),
                tilted=any(c.normal[2] < 1 - 1e-9 for c in phase.contacts),
                n_points=len(points),
                n_reached=reached,
                max_error=max_error,
                max_pelvis_tilt_deg=max_tilt,
                volume=_hull_volume(vertices),
                height_range=(
                    float(vertices[:, 2].min() - ground),
                    float(vertices[:, 2].max() - ground),
                ),
                failures=failures,
            )
        )
    bar.close()
    return results


def paper_box_volume(nominal_com_height: float | None = None) -> float:
    """Volume of the paper's box (Sec. IV-A) [m^3], scaled like :func:`paper_box_regions`."""
    scale = 1.0 if nominal_com_height is None else nominal_com_height / PAPER_BOX_HEIGHT
    return float(np.prod(PAPER_BOX_SIZE * scale))
