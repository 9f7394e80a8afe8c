"""Per-phase CoM regions at planning time (Sec. III-B, eq. 14), no sampling.

The stance soles' per-foot polytopes placed at the soles' poses (tilted soles included) and
intersected (cdd H → V), pruned to at most ``max_vertices`` vertices (a subset's hull lies inside
the intersection, so pruning only removes admissible points). Empty or degenerate intersections
raise :class:`GeometryError` naming the phase. Lengths [m].
"""

from __future__ import annotations

import numpy as np

from ..contact.schedule import ContactSchedule
from ..exceptions import GeometryError, InvalidInputError
from ..geometry.polytope import cdd_facets, cdd_vertices, chebyshev_radius, prune_vertices
from ..robot.humanoid import Humanoid
from .cache import load_foot_regions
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



