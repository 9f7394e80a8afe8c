"""The per-foot kinematic CoM region (Sec. III-B, eq. 14).

CoM positions [m] reachable with one sole flat at the origin (or tilted about its ankle), in that
sole's frame, as produced by :mod:`wholebody_cwc.regions.exploration` and cached by
:mod:`wholebody_cwc.regions.cache`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.polytope import hull_volume


# ====================================================================== per-foot region
@dataclass(frozen=True)
class FootCoMRegion:
    """CoM positions reachable with one sole flat at the origin, in that sole's frame.

    The polytope is ``{s | A s <= b}`` with ``s`` the CoM in the sole frame (x forward, z up).
    A region explored for a tilted sole (``tilt`` not None) holds the CoM positions reachable with
    the sole turned by ``tilt`` about its ankle (the pelvis upright): it is expressed in the frame
    of the *flat* sole at the origin, so it is placed on a tilted contact like the flat one
    (:func:`~wholebody_cwc.regions.derived.upright_pose`).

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
        tilt: Rotation (3, 3) of the sole about its ankle during the exploration, in the
            sole's heading frame (None: flat).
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
    tilt: np.ndarray | None = None

    def contains(self, point, tolerance: float = 1e-9) -> bool:
        """Whether ``point`` (3,) in the sole frame [m] is inside the polytope."""
        return bool(np.all(self.A @ np.asarray(point, float) <= self.b + tolerance))

    @property
    def volume(self) -> float:
        """Volume [m^3]."""
        return hull_volume(self.vertices)

    @property
    def height_range(self) -> tuple[float, float]:
        """Lowest and highest CoM height above the sole [m]."""
        return float(self.vertices[:, 2].min()), float(self.vertices[:, 2].max())

    def summary(self) -> str:
        """One line: size, volume, height range and IK checks (for the CLI)."""
        low, high = self.height_range
        checked = self.stats.get("points_checked", 0)
        failed = self.stats.get("points_failed", 0)
        tilt = ""
        if self.tilt is not None:
            normal = np.asarray(self.tilt)[:, 2]
            tilt = f" tilted {np.degrees(np.arccos(np.clip(normal[2], -1, 1))):.1f} deg " + (
                f"(normal {np.round(normal, 3).tolist()})")
        return (
            f"{self.robot} {self.foot} sole{tilt}: {len(self.vertices)} vertices, "
            f"{len(self.b)} facets, {self.volume * 1e3:.2f} L, CoM height {low:.3f}-{high:.3f} m, "
            f"{checked} IK checks "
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
            **({} if self.tilt is None else {"tilt": np.asarray(self.tilt).tolist()}),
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
            tilt=None if data.get("tilt") is None else np.array(data["tilt"], float),
            **kwargs,
        )



