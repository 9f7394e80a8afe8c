"""Contact surfaces: a convex sole polygon at a pose, with Coulomb friction (Sec. II-A, Fig. 2)."""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..exceptions import GeometryError, InvalidInputError
from ..validation import finite_array

#: Valid friction-pyramid kinds (see :meth:`ContactSurface.friction_cone_edges`).
PYRAMID_KINDS = ("inner", "outer")
#: Largest friction coefficient accepted without ``allow_unusual=True``.
MAX_MU = 2.0


def _as_finite(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    return finite_array(name, value, shape)


def validate_convex_polygon(vertices: np.ndarray, name: str = "polygon") -> np.ndarray:
    """Check that ``vertices`` (2D) form a non-degenerate convex polygon; return them CCW.

    Args:
        vertices: (M, 2) polygon vertices [m], in order (either orientation).
        name: Name used in error messages.

    Returns:
        (M, 2) vertices, counter-clockwise.

    Raises:
        GeometryError: fewer than 3 vertices, repeated or collinear vertices, zero area, or a
            non-convex polygon.
    """
    vertices = np.asarray(vertices, dtype=float)
    if vertices.ndim != 2 or vertices.shape[1] != 2 or vertices.shape[0] < 3:
        raise GeometryError(
            f"{name} has shape {vertices.shape}; expected (M, 2) vertices with M >= 3, "
            "e.g. the 4 corners of a rectangle."
        )
    if not np.all(np.isfinite(vertices)):
        raise GeometryError(f"{name} vertices {vertices.tolist()} contain NaN or infinite values.")
    edges = np.roll(vertices, -1, axis=0) - vertices
    area = 0.5 * np.sum(
        vertices[:, 0] * np.roll(vertices[:, 1], -1) - np.roll(vertices[:, 0], -1) * vertices[:, 1]
    )
    scale = max(np.ptp(vertices[:, 0]), np.ptp(vertices[:, 1]), 1e-12)
    if abs(area) < 1e-8 * scale**2 or np.any(np.linalg.norm(edges, axis=1) < 1e-9 * scale):
        raise GeometryError(
            f"{name} {vertices.tolist()} is degenerate (zero area or repeated vertices); "
            "give a polygon with positive length and width [m]."
        )
    if area < 0:
        vertices = vertices[::-1].copy()
        edges = np.roll(vertices, -1, axis=0) - vertices
    cross = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
    if np.any(cross <= 1e-12 * scale**2):
        raise GeometryError(
            f"{name} {vertices.tolist()} is not strictly convex (a reflex or collinear vertex); "
            "give the vertices of a convex polygon in order, without collinear points."
        )
    return vertices


@dataclass(frozen=True)
class ContactSurface:
    """A planar contact patch (a sole on the ground) with Coulomb friction.

    The contact frame has its origin at ``position``; the columns of ``rotation`` are its tangent
    axes t_x, t_y and its normal n (pointing out of the ground, into the foot), in world frame.

    Attributes:
        name: Label, e.g. ``"left_sole_0"``.
        position: Origin of the contact frame in world [m], (3,).
        rotation: Contact-to-world rotation (3, 3); column 2 is the surface normal.
        vertices: Convex polygon in the contact plane, in the contact frame [m], (M, 2).
        mu: Coulomb friction coefficient (dimensionless), ``0 < mu <= MAX_MU`` (2: already
            more than rubber on dry concrete, ~1) unless ``allow_unusual``.
        allow_unusual: Accept ``mu > MAX_MU`` (research on very sticky contacts).
    """

    name: str
    position: np.ndarray
    rotation: np.ndarray
    vertices: np.ndarray
    mu: float
    allow_unusual: bool = field(default=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        """Validate and normalize the inputs."""
        position = _as_finite(f"ContactSurface {self.name!r} position", self.position, (3,))
        rotation = _as_finite(f"ContactSurface {self.name!r} rotation", self.rotation, (3, 3))
        if (
            not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6)
            or np.linalg.det(rotation) < 0
        ):
            raise InvalidInputError(
                f"ContactSurface {self.name!r} rotation {rotation.tolist()} is not a rotation "
                "matrix (orthonormal, det +1)."
            )
        if not isinstance(self.name, str):
            raise InvalidInputError(f"ContactSurface name = {self.name!r}; expected a str.")
        if isinstance(self.mu, bool) or not isinstance(self.mu, numbers.Real):
            raise InvalidInputError(
                f"ContactSurface {self.name!r} has friction coefficient mu = {self.mu!r} (a "
                f"{type(self.mu).__name__}); expected a number, e.g. 1.0."
            )
        mu = float(self.mu)
        if not np.isfinite(mu) or mu <= 0.0:
            raise InvalidInputError(
                f"ContactSurface {self.name!r} has friction coefficient mu = {self.mu}; expected a "
                "finite number > 0 (e.g. 1.0 on dry ground, 0.4 on the paper's tilted course)."
            )
        if mu > MAX_MU and not self.allow_unusual:
            raise InvalidInputError(
                f"ContactSurface {self.name!r} has friction coefficient mu = {mu}; expected "
                f"0 < mu <= {MAX_MU} (dry rubber on concrete is about 1). Pass "
                "allow_unusual=True for a deliberately unusual contact."
            )
        vertices = validate_convex_polygon(self.vertices, f"ContactSurface {self.name!r} polygon")
        for key, value in (
            ("position", position),
            ("rotation", rotation),
            ("vertices", vertices),
            ("mu", mu),
        ):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, key, value)

    @classmethod
    def rectangle(
        cls,
        name: str,
        position,
        rotation,
        length: float,
        width: float,
        mu: float,
        center=(0.0, 0.0),
        allow_unusual: bool = False,
    ) -> ContactSurface:
        """Rectangular contact of ``length`` (along t_x) by ``width`` (along t_y) [m].

        Args:
            name: Label.
            position: Contact-frame origin in world [m].
            rotation: Contact-to-world rotation (3, 3).
            length: Full size along the local x axis [m] (> 0).
            width: Full size along the local y axis [m] (> 0).
            mu: Friction coefficient (> 0).
            center: Rectangle centre in the contact frame [m] (2,).
            allow_unusual: Accept ``mu > MAX_MU``.
        """
        for label, value in (("length", length), ("width", width)):
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise GeometryError(
                    f"ContactSurface {name!r} rectangle {label} = {value!r}; expected a number "
                    "> 0 [m]."
                )
            if not np.isfinite(value) or value <= 0:
                raise GeometryError(
                    f"ContactSurface {name!r} rectangle {label} = {value} m; expected > 0."
                )
        cx, cy = np.asarray(center, dtype=float)
        hx, hy = 0.5 * length, 0.5 * width
        vertices = np.array(
            [[cx + hx, cy + hy], [cx - hx, cy + hy], [cx - hx, cy - hy], [cx + hx, cy - hy]]
        )
        return cls(
            name, np.asarray(position, float), np.asarray(rotation, float), vertices, mu,
            allow_unusual,
        )

    @property
    def normal(self) -> np.ndarray:
        """Unit surface normal in world (3,), pointing into the foot."""
        return self.rotation[:, 2]

    @property
    def is_tilted(self) -> bool:
        """Whether the surface normal is off the vertical (a stance there needs friction)."""
        return bool(self.normal[2] < 1.0 - 1e-9)

    @property
    def points(self) -> np.ndarray:
        """Polygon vertices in world [m], (M, 3): the contact points of eq. 1."""
        local = np.hstack([self.vertices, np.zeros((len(self.vertices), 1))])
        return self.position + local @ self.rotation.T

    @property
    def center(self) -> np.ndarray:
        """Centroid of the polygon vertices in world [m], (3,)."""
        return self.points.mean(axis=0)

    def friction_cone_edges(
        self, n_edges: int = 4, pyramid: Literal["inner", "outer"] = "inner"
    ) -> np.ndarray:
        """Edges e^j of the linearized friction cone (Fig. 2), unit vectors in world (n_edges, 3).

        The pyramid has ``n_edges`` edges ``n + mu' (cos θ_j t_x + sin θ_j t_y)`` with
        ``θ_j = 2π (j + 1/2) / n_edges``:

        * ``"inner"`` (default): ``mu' = mu``, the edges lie on the Coulomb cone, so the pyramid is
          *inside* it; every force of the pyramid is a physically valid friction force
          (conservative). With 4 edges this is the square pyramid ``|f_x|, |f_y| <= mu/√2 f_z``.
        * ``"outer"``: ``mu' = mu / cos(π / n_edges)``, the pyramid's faces are tangent to the
          Coulomb cone, which lies *inside* the pyramid (optimistic). With 4 edges:
          ``|f_x|, |f_y| <= mu f_z``.

        Args:
            n_edges: Number of edges n_e (>= 3).
            pyramid: ``"inner"`` or ``"outer"``.

        Returns:
            (n_edges, 3) unit edge directions in world.
        """
        if int(n_edges) != n_edges or n_edges < 3:
            raise InvalidInputError(f"n_edges = {n_edges}; expected an integer >= 3 (default 4).")
        if pyramid not in PYRAMID_KINDS:
            raise InvalidInputError(f"pyramid = {pyramid!r}; expected one of {PYRAMID_KINDS}.")
        n_edges = int(n_edges)
        mu = self.mu if pyramid == "inner" else self.mu / np.cos(np.pi / n_edges)
        theta = 2.0 * np.pi * (np.arange(n_edges) + 0.5) / n_edges
        local = np.stack([mu * np.cos(theta), mu * np.sin(theta), np.ones(n_edges)], axis=1)
        local /= np.linalg.norm(local, axis=1, keepdims=True)
        return local @ self.rotation.T

    def local_frame_key(self, origin: np.ndarray, decimals: int = 9) -> tuple:
        """Hashable description of this contact relative to ``origin`` [m] (for cone caching)."""
        return (
            tuple(np.round(self.points - origin, decimals).ravel()),
            tuple(np.round(self.rotation, decimals).ravel()),
            round(self.mu, decimals),
        )
