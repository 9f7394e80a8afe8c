"""A posteriori soundness of CoM regions by whole-body IK.

Every joint free, the soles fixed at their footholds: random CoM points [m] of each phase's
region are tried and those reached within 1 mm inside the joint limits are counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contact.schedule import ContactSchedule
from ..exceptions import InvalidInputError
from ..geometry.polytope import chebyshev_radius, hull_volume, sample_in_polytope
from ..robot.humanoid import Humanoid
from .exploration import REACH_TOLERANCE
from .ik import PlacoRobot, WholeBodyIk, pelvis_tilt_deg
from .polytope import ComPolytope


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
    placo_robot = PlacoRobot(humanoid)
    rng = np.random.default_rng(seed)
    results = []
    bar = tqdm(total=n_points * len(phases), desc="soundness", unit="pt", disable=not progress)
    for k in phases:
        phase, region = schedule.phases[k], regions[k]
        a, b = np.asarray(region.A), np.asarray(region.b)
        vertices = np.asarray(region.vertices)
        _, center = chebyshev_radius(
            a / np.linalg.norm(a, axis=1, keepdims=True), b / np.linalg.norm(a, axis=1)
        )
        body = WholeBodyIk(humanoid, placo_robot, phase, pelvis_reference)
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
                max_tilt = max(max_tilt, pelvis_tilt_deg(placo_robot))
            else:
                failures.append(point.tolist())
            bar.update(1)
        ground = min(c.position[2] for c in phase.contacts)
        results.append(
            PhaseSoundness(
                phase=k,
                kind=phase.kind,
                feet=tuple(phase.feet),
                tilted=any(c.is_tilted for c in phase.contacts),
                n_points=len(points),
                n_reached=reached,
                max_error=max_error,
                max_pelvis_tilt_deg=max_tilt,
                volume=hull_volume(vertices),
                height_range=(
                    float(vertices[:, 2].min() - ground),
                    float(vertices[:, 2].max() - ground),
                ),
                failures=failures,
            )
        )
    bar.close()
    return results


