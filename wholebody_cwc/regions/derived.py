"""Per-phase CoM regions at planning time (Sec. III-B, eq. 14).

The stance soles' per-foot polytopes placed at the soles' poses and intersected (cdd H → V),
pruned to at most ``max_vertices`` vertices (a subset's hull lies inside the intersection, so
pruning only removes admissible points). A tilted sole's polytope is the one explored with the
sole at that tilt (the ankle takes the tilt): read from the robot's cache for the built-in
courses' tilts, explored by IK once per foot and tilt otherwise. Empty or degenerate
intersections raise :class:`GeometryError` naming the phase. Lengths [m].
"""

from __future__ import annotations

import numpy as np

from ..contact.schedule import ContactSchedule
from ..exceptions import GeometryError, InvalidInputError
from ..geometry.polytope import cdd_facets, cdd_vertices, chebyshev_radius, prune_vertices
from ..robot.humanoid import FEET, Humanoid
from .cache import load_foot_regions, load_tilted_foot_regions
from .foot_region import FootCoMRegion
from .polytope import ComPolytope

#: Default maximum number of vertices of a per-phase region (literal eq. 18 rows: 8 per vertex).
DEFAULT_MAX_VERTICES = 20

# ====================================================================== per-phase regions
def intersect_placed(
    placements,
    max_vertices: int | None = DEFAULT_MAX_VERTICES,
    min_radius: float = 1e-3,
    extra: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intersection of per-foot polytopes placed at sole poses: ``(A, b, vertices)``.

    Args:
        placements: Iterable of ``(FootCoMRegion, position, rotation)`` or
            ``(FootCoMRegion, position, rotation, erosion)``, erosion [m] moving every facet of
            that polytope inward (its rows are unit vectors).
        max_vertices: Prune to at most this many vertices (None: keep all).
        min_radius: Intersections whose largest inner ball is smaller than this [m] count as
            empty (a CoM region thinner than 2 mm is useless to the planner).
        extra: Further halfspaces ``(A, b)`` to intersect with (a global bound).

    Raises:
        GeometryError: the intersection is empty or thinner than ``2 min_radius``.
    """
    rows = []
    for region, position, rotation, *erosion in placements:
        a, b = region.placed(position, rotation)
        if erosion and erosion[0]:
            b = b - erosion[0] * np.linalg.norm(a, axis=1)
        rows.append((a, b))
    if extra is not None:
        rows.append((np.asarray(extra[0], float), np.asarray(extra[1], float)))
    a = np.vstack([r[0] for r in rows])
    b = np.concatenate([r[1] for r in rows])
    radius, _ = chebyshev_radius(a, b)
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
    vertices = cdd_vertices(a, b)
    if max_vertices is not None and len(vertices) > max_vertices:
        vertices = prune_vertices(vertices, max_vertices)
    a_out, b_out = cdd_facets(vertices)
    return a_out, b_out, vertices


#: How a per-foot polytope is placed on a sole (see :func:`derived_regions`).
PLACEMENTS = ("upright", "pose")
#: Erosion of an upright-placed polytope per radian of its sole's tilt [m/rad] (the ankle that
#: takes the tilt has less range left at the polytope's edges). 0 by default: with the flat
#: polytopes (``tilted="flat"``) 0.05-0.1 m/rad raised Talos's worst tilted double support from
#: 87.5 % to only 90 % reached by whole-body IK, and 0.1 m/rad leaves its tilted course's 0.45 s
#: double supports no feasible transition; the polytopes explored at the tilt need none.
TILT_EROSION = 0.0
#: Where a tilted sole's polytope comes from (see :func:`derived_regions`).
TILTED_SOURCES = ("explore", "flat")
#: Two tilts closer than this (largest entry of the rotation difference) share a polytope.
TILT_MATCH_TOLERANCE = 1e-6


def heading_rotation(rotation) -> np.ndarray:
    """The yaw-only rotation (3, 3) with a sole's heading (its x axis projected on the ground)."""
    rotation = np.asarray(rotation, float)
    heading = np.arctan2(rotation[1, 0], rotation[0, 0])
    if abs(rotation[2, 0]) > 1.0 - 1e-9:  # the sole's x axis vertical: use its y axis
        heading = np.arctan2(-rotation[0, 1], rotation[1, 1])
    c, s = np.cos(heading), np.sin(heading)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def sole_tilt(rotation) -> np.ndarray | None:
    """A sole's rotation in its heading frame, ``R_yaw^T R`` (3, 3); None for a horizontal sole."""
    rotation = np.asarray(rotation, float)
    if np.all(np.abs(rotation[:2, 2]) <= 1e-12):
        return None
    return heading_rotation(rotation).T @ rotation


def schedule_tilts(schedule: ContactSchedule) -> list[tuple[str, np.ndarray]]:
    """The distinct ``(foot, tilt)`` of a schedule's tilted stance soles (:func:`sole_tilt`)."""
    out: list[tuple[str, np.ndarray]] = []
    for phase in schedule.phases:
        for foot, contact in zip(phase.feet, phase.contacts, strict=True):
            tilt = sole_tilt(contact.rotation)
            if tilt is not None and not any(
                f == foot and np.max(np.abs(t - tilt)) <= TILT_MATCH_TOLERANCE for f, t in out
            ):
                out.append((foot, tilt))
    return out


def ankle_offsets(humanoid: Humanoid) -> dict[str, np.ndarray]:
    """The ankle (the sole frame's parent joint) in each sole's frame [m] (3,) per foot."""
    out = {}
    for foot in FEET:
        frame = humanoid.model.frames[humanoid.frame_id(humanoid.sole_frame(foot))]
        out[foot] = np.array(frame.placement.inverse().translation)
    return out


def upright_pose(position, rotation, ankle) -> tuple[np.ndarray, np.ndarray]:
    """The pose at which to place a flat-sole polytope for a (possibly tilted) sole.

    The per-foot polytopes were explored with the sole flat and the pelvis upright. On a tilted
    face the pelvis stays upright and the ankle takes the tilt, so the polytope keeps its world
    orientation up to the sole's heading (yaw) and moves with the ankle: returns
    ``(p + R a - R_yaw a, R_yaw)`` with ``a`` the ankle in the sole frame [m]. A horizontal sole
    (normal within 1e-12 of vertical) keeps its own pose.
    """
    position, rotation = np.asarray(position, float), np.asarray(rotation, float)
    if np.all(np.abs(rotation[:2, 2]) <= 1e-12):
        return position, rotation
    yaw = heading_rotation(rotation)
    return position + rotation @ ankle - yaw @ ankle, yaw


def derived_regions(
    schedule: ContactSchedule,
    humanoid: Humanoid | str,
    foot_regions: dict[str, FootCoMRegion] | None = None,
    max_vertices: int | None = DEFAULT_MAX_VERTICES,
    height_band: tuple[float, float] | None = None,
    placement: str = "upright",
    tilt_erosion: float = TILT_EROSION,
    tilted: str = "explore",
    tilted_regions: list[FootCoMRegion] | None = None,
) -> list[ComPolytope]:
    """Kinematic CoM region of every phase: the intersection of its stance soles' polytopes.

    Each stance sole's polytope is placed on the contact and the placed polytopes are
    intersected (cdd, H → V). ``placement="upright"`` (default) keeps the pelvis upright on
    tilted faces: the polytope keeps its world orientation up to the sole's heading and moves
    with the ankle (:func:`upright_pose`; the ankle takes the tilt). ``"pose"`` rotates the flat
    sole's polytope with the sole (``ContactSurface.rotation``), as if the whole robot tilted
    with the face: on Talos's tilted course that leaves the 0.45 s double supports between
    15 deg blocks no feasible CoM transition. Horizontal soles give the same regions either way.

    With ``"upright"``, a tilted sole's polytope is by default (``tilted="explore"``) the one
    explored with the sole turned by its tilt about the ankle and the pelvis upright
    (:func:`~wholebody_cwc.regions.exploration.tilted_foot_region`): the ankle that takes the
    tilt has that much less range, which the flat sole's polytope ignores (with it, whole-body
    IK reached only 87.5 % of the points of Talos's worst tilted phase, the misses at the ankle
    roll or pitch limit; 100 % on every phase with the explored ones). Tilts found in the
    robot's cache (the built-in courses', written by ``wholebody-cwc regions``) cost nothing;
    each other distinct ``(foot, tilt)`` is explored once per call (about a second).
    ``tilted="flat"`` uses the flat sole's polytope (no IK; the behaviour before 2026-12-17).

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
        placement: ``"upright"`` or ``"pose"`` (above).
        tilt_erosion: With ``"upright"``, every facet of a tilted sole's polytope moves inward
            by this much per radian of the sole's tilt [m/rad] (0.1 m/rad is 2.6 cm on a 15 deg
            face; default 0).
        tilted: ``"explore"`` or ``"flat"``: where a tilted sole's polytope comes from (above).
        tilted_regions: Polytopes explored at given tilts (``FootCoMRegion.tilt`` set) to look
            tilted soles up in before exploring; None: the robot's cache
            (:func:`~wholebody_cwc.regions.cache.load_tilted_foot_regions`) if ``foot_regions``
            is None, else none. Explored polytopes are appended to a list given here, so a
            caller can share them between calls.

    Returns:
        One :class:`ComPolytope` per phase (``ContactSchedule.phases`` order).

    Raises:
        GeometryError: a phase's region is empty (the message names the phase and its soles).
    """
    if placement not in PLACEMENTS:
        raise InvalidInputError(
            f"placement = {placement!r}; expected one of {', '.join(PLACEMENTS)}."
        )
    if tilted not in TILTED_SOURCES:
        raise InvalidInputError(
            f"tilted = {tilted!r}; expected one of {', '.join(TILTED_SOURCES)}."
        )
    if isinstance(humanoid, str):
        humanoid = Humanoid.from_name(humanoid)
    regions = foot_regions if foot_regions is not None else load_foot_regions(humanoid)
    if tilted_regions is None:
        tilted_regions = load_tilted_foot_regions(humanoid) if foot_regions is None else []
    ankles = ankle_offsets(humanoid)
    placo_robot = []  # built on the first exploration

    def polytope(foot, contact, k) -> FootCoMRegion:
        """The polytope of ``foot`` on ``contact`` (explored at its tilt if needed)."""
        tilt = sole_tilt(contact.rotation)
        if placement == "pose" or tilted == "flat" or tilt is None:
            return regions[foot]
        for region in tilted_regions:
            if region.foot == foot and region.tilt is not None and (
                np.max(np.abs(np.asarray(region.tilt) - tilt)) <= TILT_MATCH_TOLERANCE
            ):
                return region
        from .exploration import tilted_foot_region
        from .ik import PlacoRobot

        if not placo_robot:
            placo_robot.append(PlacoRobot(humanoid))
        try:
            region = tilted_foot_region(humanoid, foot, tilt, placo_robot=placo_robot[0])
        except GeometryError as error:
            raise GeometryError(
                f"phase {k} ({schedule.phases[k].describe()}): {foot} sole on {contact.name!r} "
                f"(normal {np.round(contact.normal, 3).tolist()}): no kinematic CoM region at "
                f"that tilt: {error}. Make the surface flatter."
            ) from error
        tilted_regions.append(region)
        return region

    def pose(foot, contact):
        if placement == "pose":
            return np.asarray(contact.position, float), np.asarray(contact.rotation, float)
        return upright_pose(contact.position, contact.rotation, ankles[foot])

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
        poses = [pose(foot, c) for foot, c in zip(phase.feet, phase.contacts, strict=True)]
        polytopes = [
            polytope(foot, c, k) for foot, c in zip(phase.feet, phase.contacts, strict=True)
        ]
        key = tuple(
            (
                foot,
                id(region),
                tuple(np.round(position - origin, 12)),
                tuple(np.round(rotation, 12).ravel()),
            )
            for foot, region, (position, rotation) in zip(
                phase.feet, polytopes, poses, strict=True
            )
        )
        if key not in cache:
            placements = [
                (region, position - origin, rotation,
                 tilt_erosion * float(np.arccos(np.clip(c.normal[2], -1.0, 1.0)))
                 if placement == "upright" else 0.0)
                for region, (position, rotation), c in zip(
                    polytopes, poses, phase.contacts, strict=True
                )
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



