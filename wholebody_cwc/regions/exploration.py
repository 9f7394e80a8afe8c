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

import numpy as np
import pinocchio as pin

from ..exceptions import GeometryError, InvalidInputError
from ..geometry.polytope import cdd_facets, hull_volume, sample_in_polytope, unique_points
from ..robot.humanoid import FEET, Humanoid
from .foot_region import FootCoMRegion
from .ik import ComIk, PlacoRobot, chain_joints

#: Default number of random interior points checked by IK per foot.
DEFAULT_N_SAMPLES = 300
#: Default erosion of each per-foot polytope [m] (facets moved inward).
DEFAULT_MARGIN = 0.005

#: CoM accuracy that counts as "reached" [m].
REACH_TOLERANCE = 1e-3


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




def _sole_at_origin(humanoid: Humanoid, foot: str) -> np.ndarray:
    """The nominal configuration moved rigidly so that ``foot``'s sole frame is the world frame."""
    q = humanoid.q_nominal.copy()
    sole = humanoid.sole_pose(q, foot)
    q[:7] = pin.SE3ToXYZQUAT(sole.inverse() * pin.XYZQUATToSE3(q[:7]))
    return q


def tilted_sole_pose(humanoid: Humanoid, foot: str, tilt) -> pin.SE3:
    """The sole pose rotated by ``tilt`` (3x3) about its ankle from the flat sole at the origin.

    The ankle (the sole frame's parent joint) stays where it is with the sole flat at the origin,
    so a region explored with this sole pose is placed on a tilted contact like the flat one
    (:func:`~wholebody_cwc.regions.derived.upright_pose`).
    """
    tilt = np.asarray(tilt, float)
    frame = humanoid.model.frames[humanoid.frame_id(humanoid.sole_frame(foot))]
    ankle = np.array(frame.placement.inverse().translation)  # ankle in the sole frame
    return pin.SE3(tilt, ankle - tilt @ ankle)


class _FootExplorer:
    """IK with one sole fixed (flat or tilted about its ankle), pelvis upright, stance leg free."""

    def __init__(
        self,
        humanoid: Humanoid,
        foot: str,
        placo_robot: PlacoRobot | None = None,
        tilt: np.ndarray | None = None,
    ):
        self.pr = placo_robot or PlacoRobot(humanoid)
        self.q0 = _sole_at_origin(humanoid, foot)
        self.pr.set_q(self.q0)
        self.ik = ComIk(self.pr)
        solver = self.ik.solver
        free = set(chain_joints(humanoid.model, humanoid.frame_id(humanoid.sole_frame(foot))))
        for name in list(humanoid.model.names)[2:]:
            if name not in free:
                solver.mask_dof(name)
        link, _ = self.pr.sole_link[foot]
        sole_task = solver.add_frame_task(link, self.pr.link_target(foot, pin.SE3.Identity()))
        sole_task.configure("sole", "hard", 1.0)
        pelvis = self.pr.robot.get_T_world_frame(self.pr.root_body)[:3, :3]
        solver.add_orientation_task(self.pr.root_body, pelvis).configure("pelvis", "hard", 1.0)
        solver.add_regularization_task(1e-6)
        if tilt is not None:
            # turn the sole about its ankle in small steps (the hard sole task follows), the
            # CoM held where it is
            target = tilted_sole_pose(humanoid, foot, tilt)
            log = pin.log3(np.asarray(tilt, float))
            n = max(1, int(np.ceil(np.linalg.norm(log) / np.radians(1.0))))
            hold = self.pr.com()
            for k in range(1, n + 1):
                step = tilted_sole_pose(humanoid, foot, pin.exp3((k / n) * log))
                sole_task.T_world_frame = self.pr.link_target(foot, step)
                self.ik.iterate(hold, 5, 0.0)
            goal = self.pr.link_target(foot, target)
            sole_task.T_world_frame = goal
            self.ik.iterate(hold, 50, 0.0)
            reached = pin.SE3(self.pr.robot.get_T_world_frame(link))
            error = float(np.max(np.abs(pin.log6(pin.SE3(goal).inverse() * reached))))
            if error > 1e-6 or not self.pr.within_limits(self.pr.q):
                angle = np.degrees(np.linalg.norm(log))
                raise GeometryError(
                    f"{humanoid.name} {foot} sole: the ankle cannot take a tilt of "
                    f"{angle:.1f} deg with the pelvis upright (the sole stays {error:.2g} "
                    "m/rad off its pose)"
                )
            self.q0 = self.pr.q
        self.center = self.pr.com()
        self.anchor_points: list[np.ndarray] = [self.center]
        self.anchor_q: list[np.ndarray] = [self.q0.copy()]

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
    placo_robot: PlacoRobot,
    progress: bool,
    max_rounds: int = 40,
    tilt: np.ndarray | None = None,
) -> FootCoMRegion:
    from scipy.spatial import ConvexHull
    from tqdm import tqdm

    explorer = _FootExplorer(humanoid, foot, placo_robot, tilt)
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
        if tilt is not None:
            angle = np.degrees(np.arccos(np.clip(np.asarray(tilt)[2, 2], -1.0, 1.0)))
            raise GeometryError(
                f"{humanoid.name} {foot} sole tilted {angle:.1f} deg: with the pelvis upright "
                "the CoM can hardly move from where it is (ray lengths "
                f"{np.round(lengths, 3).tolist()} m): the ankle has no range left"
            )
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
    a_hull, b_hull = cdd_facets(center + radii[:, None] * directions)
    slack = b_hull - margin - a_hull @ center
    if np.any(slack <= 0):
        raise GeometryError(
            f"{humanoid.name} {foot} sole: a margin of {margin} m erodes the nominal CoM away; "
            "use a smaller margin."
        )
    along = directions @ a_hull.T  # (n_rays, n_facets)
    eroded = np.min(np.where(along > 1e-12, slack / np.maximum(along, 1e-12), np.inf), axis=1)
    vertices = unique_points(center + eroded[:, None] * directions)
    vertices = vertices[np.sort(ConvexHull(vertices).vertices)]  # drop non-extreme ray points
    a_final, b_final = cdd_facets(vertices)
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
            "volume_ray_hull_m3": hull_volume(center + lengths[:, None] * directions),
            "volume_shrunk_m3": hull_volume(center + radii[:, None] * directions),
            "volume_m3": hull_volume(vertices),
            "failed_points": failed_points,
        },
        tilt=None if tilt is None else np.asarray(tilt, float).copy(),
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
    placo_robot = PlacoRobot(humanoid)
    return {
        foot: _generate_one_foot(
            humanoid, foot, int(seed), int(n_samples), float(margin), placo_robot, progress
        )
        for foot in FEET
    }


#: Random interior points checked by IK for a tilted sole's polytope (:func:`tilted_foot_region`),
#: as many as for the flat ones: with 100, G1's polytopes on 3 deg rolled blocks kept 10-30 %
#: more volume than the flat ones and whole-body IK missed 10 % of a single support's points at
#: its outer edge (ankle and hip roll at their limits); with 300 it reaches every point.
TILTED_N_SAMPLES = DEFAULT_N_SAMPLES


def tilted_foot_region(
    humanoid: Humanoid,
    foot: str,
    tilt,
    seed: int = 0,
    n_samples: int = TILTED_N_SAMPLES,
    margin: float = DEFAULT_MARGIN,
    placo_robot: PlacoRobot | None = None,
) -> FootCoMRegion:
    """The per-foot CoM polytope of a sole tilted by ``tilt`` about its ankle (about a second).

    As :func:`generate_foot_regions` (26 IK rays, hull shrunk until the check points are reached,
    erosion by ``margin``), but with the sole turned by ``tilt`` about its ankle from the flat
    sole at the origin (:func:`tilted_sole_pose`) and the pelvis upright: the ankle takes the
    tilt and has that much less range left. The result is expressed in the flat sole's frame and
    placed on the tilted contact by :func:`~wholebody_cwc.regions.derived.upright_pose`.

    Args:
        humanoid: The robot.
        foot: ``"left"`` or ``"right"``.
        tilt: (3, 3) rotation of the sole in its heading frame (``R_yaw^T R``, see
            :func:`~wholebody_cwc.regions.derived.sole_tilt`).
        seed: Seed of the random check points.
        n_samples: Random interior points checked by IK.
        margin: Inward offset of every facet after shrinking [m].
        placo_robot: A PlaCo robot of ``humanoid`` to reuse (built if None).

    Raises:
        GeometryError: the nominal CoM is out of reach with the sole at that tilt.
    """
    if foot not in FEET:
        raise InvalidInputError(f"foot = {foot!r}; expected one of {', '.join(FEET)}.")
    tilt = np.asarray(tilt, float)
    if tilt.shape != (3, 3) or not np.allclose(tilt @ tilt.T, np.eye(3), atol=1e-9):
        raise InvalidInputError(f"tilt = {tilt.tolist()}; expected a 3x3 rotation matrix.")
    placo_robot = placo_robot or PlacoRobot(humanoid)
    return _generate_one_foot(
        humanoid, foot, int(seed), int(n_samples), float(margin), placo_robot, False, tilt=tilt
    )
