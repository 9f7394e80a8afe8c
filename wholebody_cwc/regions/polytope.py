"""Polytopic CoM admissible region ``{r | A r <= b}`` with its vertices (eq. 14).

The QP case of the planner. Regions are pluggable: a list with one region per phase. Lengths [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import GeometryError, InvalidInputError
from ..geometry.polytope import hull_volume


def polytope_volume(region: ComPolytope) -> float:
    """Volume of a :class:`ComPolytope` [m^3] (hull of its vertices)."""
    return hull_volume(np.asarray(region.vertices))




@dataclass(frozen=True)
class ComPolytope:
    """A convex polytope of CoM positions, in both representations.

    Attributes:
        A: (n_r, 3) facet normals.
        b: (n_r,) offsets [m]: the region is ``A r <= b``.
        vertices: (n_v, 3) vertices [m] (used by the literal form of eq. 18).
        box_center: Centre [m] when the region is an axis-aligned box, else None.
        box_half_sizes: Half sizes [m] when the region is an axis-aligned box, else None.
    """

    A: np.ndarray
    b: np.ndarray
    vertices: np.ndarray
    box_center: np.ndarray | None = None
    box_half_sizes: np.ndarray | None = None

    @classmethod
    def box(cls, center, size) -> ComPolytope:
        """Axis-aligned box of full ``size`` (3,) [m] centred at ``center`` (3,) [m]."""
        center = np.asarray(center, float)
        half = 0.5 * np.asarray(size, float)
        if center.shape != (3,) or half.shape != (3,) or not np.all(np.isfinite(center)):
            raise InvalidInputError(f"box center {center} / size {size}: expected finite (3,).")
        if np.any(half <= 0):
            raise GeometryError(f"box size {np.asarray(size).tolist()} m; expected all > 0.")
        a = np.vstack([np.eye(3), -np.eye(3)])
        b = np.concatenate([center + half, half - center])
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return cls(a, b, center + signs * half, center, half)

    @classmethod
    def from_halfspaces(cls, a, b) -> ComPolytope:
        """Polytope ``{r | a r <= b}``; vertices by cdd (H → V), cross-checked with Qhull.

        cdd's floating-point pivoting can drop degenerate vertices when the origin is far from
        the polytope; :func:`wholebody_cwc.geometry.polytope.vertices_from_halfspaces` moves the
        origin inside and checks the volume against Qhull's halfspace intersection.

        Raises:
            GeometryError: the polytope is empty or unbounded.
        """
        from ..geometry.polytope import vertices_from_halfspaces

        a = np.asarray(a, float)
        b = np.asarray(b, float)
        vertices = vertices_from_halfspaces(a, b)
        if len(vertices) == 0:
            raise GeometryError("the CoM region {r | A r <= b} is empty.")
        return cls(a, b, vertices)

    def contains(self, point, tolerance: float = 1e-9) -> bool:
        """Whether ``point`` (3,) [m] satisfies ``A r <= b + tolerance``."""
        return bool(np.all(self.A @ np.asarray(point, float) <= self.b + tolerance))

    @property
    def is_box(self) -> bool:
        """Whether the polytope is an axis-aligned box (enables the reduced form of eq. 18)."""
        return self.box_center is not None

    def to_dict(self) -> dict:
        """Plan-file form ``{A, b, vertices}`` (plus ``box_center``/``box_half_sizes`` if a box)."""
        out = {"A": self.A.tolist(), "b": self.b.tolist(), "vertices": self.vertices.tolist()}
        if self.is_box:
            out["box_center"] = self.box_center.tolist()
            out["box_half_sizes"] = self.box_half_sizes.tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict) -> ComPolytope:
        """Inverse of :meth:`to_dict`."""
        box_center = data.get("box_center")
        half = data.get("box_half_sizes")
        return cls(
            np.array(data["A"], float),
            np.array(data["b"], float),
            np.array(data["vertices"], float),
            None if box_center is None else np.array(box_center, float),
            None if half is None else np.array(half, float),
        )


