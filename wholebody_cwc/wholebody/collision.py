"""Self-collision of a whole-body motion on the URDF's collision geometry (Pinocchio + coal).

:class:`SelfCollisionChecker` loads the robot's collision meshes
(``pinocchio.buildGeomFromUrdf(..., COLLISION)``), adds every pair of geometries on different
joints (``addAllCollisionPairs``) and leaves out the pairs that touch by design:

* with an SRDF (Talos): the pairs its ``disable_collisions`` entries name
  (``pinocchio.removeCollisionPairs``; adjacent links and pairs that never meet);
* without an SRDF (G1): the pairs of adjacent links (parent and child of one joint), as an
  SRDF's ``reason="Adjacent"`` entries do; whether they meet is the joint's range, and G1's
  nearly touching wrist meshes made these pairs 95 % of the check's time;
* then, for every robot: the pairs that collide at the nominal posture
  (``Humanoid.q_nominal``) or at the neutral configuration (``pinocchio.neutral``): neighbouring
  links whose meshes overlap at their joint. They are listed in
  :attr:`SelfCollisionChecker.ignored_pairs` (Talos: none after the SRDF; G1: the adjacent-link
  pairs its meshes make overlap, docs/whole_body.md).

:meth:`SelfCollisionChecker.check_motion` then reports every colliding pair with the sample times
at which it collides. Lengths [m], times [s].
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class CollidingPair:
    """A pair of collision geometries that intersect in some samples.

    Attributes:
        link_a: Frame (link) name of the first geometry.
        link_b: Frame (link) name of the second geometry.
        geometry_a: Collision-geometry name of the first.
        geometry_b: Collision-geometry name of the second.
        times: Sample times at which they intersect [s].
    """

    link_a: str
    link_b: str
    geometry_a: str
    geometry_b: str
    times: tuple

    @property
    def n_samples(self) -> int:
        """Number of colliding samples."""
        return len(self.times)


@dataclass(eq=False)
class SelfCollisionReport:
    """Self-collisions of a motion.

    Attributes:
        robot: Robot name.
        n_samples: Samples checked.
        n_pairs_checked: Collision pairs checked per sample.
        pairs: Colliding pairs, most colliding samples first.
        colliding_samples: Indices (into the motion) of samples with any collision.
        check_time_s: Wall time of the check [s] (meshes loaded before).
    """

    robot: str
    n_samples: int
    n_pairs_checked: int
    pairs: list = field(default_factory=list)
    colliding_samples: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    check_time_s: float = 0.0

    @property
    def collision_free(self) -> bool:
        """Whether no pair collides in any sample."""
        return not self.pairs

    def summary_line(self) -> str:
        """One line: number of colliding pairs and samples, the worst pair."""
        if not self.pairs:
            return (f"no self-collision ({self.n_pairs_checked} pairs, {self.n_samples} "
                    f"samples, {self.check_time_s:.2f} s)")
        worst = self.pairs[0]
        return (
            f"{len(self.pairs)} colliding pairs in {len(self.colliding_samples)} of "
            f"{self.n_samples} samples; worst {worst.link_a} / {worst.link_b} in "
            f"{worst.n_samples} samples from t = {worst.times[0]:.2f} s"
        )


class SelfCollisionChecker:
    """Self-collision checks of one humanoid's configurations (module docstring).

    Attributes:
        humanoid: The robot.
        geometry: Its collision :class:`pinocchio.GeometryModel` (pairs set up).
        ignored_pairs: ``(link_a, link_b)`` pairs left out because they collide at the nominal
            posture or the neutral configuration (after the SRDF's).
        adjacent_pairs: ``(link_a, link_b)`` adjacent-link pairs left out (robots without an
            SRDF only).
        n_srdf_disabled: Pairs the SRDF disabled.
        load_time_s: Time to load the meshes and set up the pairs [s].
    """

    def __init__(self, humanoid):
        """Load the collision meshes of ``humanoid`` and set up the checked pairs."""
        start = _time.perf_counter()
        self.humanoid = humanoid
        model = humanoid.model
        self.geometry = humanoid.load_geometry("collision")
        self.geometry.addAllCollisionPairs()
        n_all = len(self.geometry.collisionPairs)
        srdf = humanoid.description.srdf_path
        if srdf is not None:
            pin.removeCollisionPairs(model, self.geometry, str(srdf), False)
        self.n_srdf_disabled = n_all - len(self.geometry.collisionPairs)
        self._data = model.createData()
        adjacent = set()
        if srdf is None:
            objects = self.geometry.geometryObjects
            for k, pair in enumerate(self.geometry.collisionPairs):
                a, b = objects[pair.first].parentJoint, objects[pair.second].parentJoint
                if model.parents[a] == b or model.parents[b] == a:
                    adjacent.add(k)
        self.adjacent_pairs = sorted({self._links(k) for k in adjacent})
        ignored = set()
        for q in (humanoid.q_nominal, pin.neutral(model)):
            ignored |= set(self._colliding_indices(q))
        self.ignored_pairs = sorted({self._links(k) for k in ignored})
        for k in sorted(ignored | adjacent, reverse=True):
            pair = self.geometry.collisionPairs[k]
            self.geometry.removeCollisionPair(pair)
        self._geometry_data = pin.GeometryData(self.geometry)
        # bounding spheres (local AABB centre and radius) to skip pairs far apart (exact: a
        # pair whose spheres do not meet cannot collide)
        centres, radii = [], []
        for item in self.geometry.geometryObjects:
            item.geometry.computeLocalAABB()
            centres.append(np.array(item.geometry.aabb_center, float))
            radii.append(float(item.geometry.aabb_radius))
        self._centres, self._radii = np.array(centres), np.array(radii)
        pairs = self.geometry.collisionPairs
        self._first = np.array([p.first for p in pairs], int)
        self._second = np.array([p.second for p in pairs], int)
        self.load_time_s = _time.perf_counter() - start

    @property
    def n_pairs(self) -> int:
        """Number of pairs checked per configuration."""
        return len(self.geometry.collisionPairs)

    def _links(self, k: int) -> tuple[str, str]:
        pair = self.geometry.collisionPairs[k]
        frames = self.humanoid.model.frames
        objects = self.geometry.geometryObjects
        return (frames[objects[pair.first].parentFrame].name,
                frames[objects[pair.second].parentFrame].name)

    def _colliding_indices(self, q, geometry_data=None) -> list[int]:
        data = geometry_data or pin.GeometryData(self.geometry)
        pin.computeCollisions(self.humanoid.model, self._data, self.geometry, data,
                              np.asarray(q, float), False)
        return [k for k, result in enumerate(data.collisionResults) if result.isCollision()]

    def _colliding_pruned(self, q) -> list[int]:
        """Indices of colliding pairs, testing only pairs whose bounding spheres meet."""
        model, data, geometry_data = self.humanoid.model, self._data, self._geometry_data
        pin.updateGeometryPlacements(model, data, self.geometry, geometry_data,
                                     np.asarray(q, float))
        placements = geometry_data.oMg
        centres = np.array([placements[i].act(c) for i, c in enumerate(self._centres)])
        gap = np.linalg.norm(centres[self._first] - centres[self._second], axis=1)
        near = np.flatnonzero(gap <= self._radii[self._first] + self._radii[self._second])
        return [int(k) for k in near
                if pin.computeCollision(self.geometry, geometry_data, int(k))]

    def colliding_pairs(self, q) -> list[tuple[str, str]]:
        """``(link_a, link_b)`` of every checked pair that intersects at configuration ``q``."""
        return [self._links(k) for k in self._colliding_pruned(q)]

    def check_motion(self, motion, stride: int = 1) -> SelfCollisionReport:
        """Check every ``stride``-th sample of ``motion`` (and its last one).

        Returns:
            The :class:`SelfCollisionReport`.
        """
        start = _time.perf_counter()
        stride = max(1, int(stride))
        samples = list(range(0, motion.n_samples, stride))
        if samples[-1] != motion.n_samples - 1:
            samples.append(motion.n_samples - 1)
        hits: dict[int, list[float]] = {}
        colliding = []
        for j in samples:
            found = self._colliding_pruned(motion.q[j])
            if found:
                colliding.append(j)
            for k in found:
                hits.setdefault(k, []).append(float(motion.t[j]))
        objects = self.geometry.geometryObjects
        pairs = []
        for k, times in hits.items():
            pair = self.geometry.collisionPairs[k]
            link_a, link_b = self._links(k)
            pairs.append(CollidingPair(link_a, link_b, objects[pair.first].name,
                                       objects[pair.second].name, tuple(times)))
        pairs.sort(key=lambda p: (-p.n_samples, p.times[0]))
        return SelfCollisionReport(
            robot=self.humanoid.name, n_samples=len(samples), n_pairs_checked=self.n_pairs,
            pairs=pairs, colliding_samples=np.array(colliding, int),
            check_time_s=_time.perf_counter() - start,
        )
