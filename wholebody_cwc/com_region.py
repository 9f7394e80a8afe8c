"""CoM admissible regions per phase: polytopes (eq. 14) and ellipsoids (eq. 19).

A polytope is ``{r | A r <= b}`` with its vertices (:class:`ComPolytope`, a QP), an ellipsoid
``{r | (r - c)^T Q (r - c) <= 1}`` (:class:`ComEllipsoid`, an SOCP). Regions are pluggable: a
list with one region per phase. The paper's experiments use an axis-aligned box (Sec. IV-A),
built by :func:`paper_box_regions`, or the ellipsoid with the same axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contact_schedule import ContactSchedule
from .exceptions import GeometryError, InvalidInputError

#: The paper's box (Sec. IV-A): 0.3 x 0.3 x 0.1 m, centred 0.8 m above the middle of the feet.
PAPER_BOX_SIZE = np.array([0.3, 0.3, 0.1])
PAPER_BOX_HEIGHT = 0.8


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
        the polytope; :func:`wholebody_cwc.kinematic_region.vertices_from_halfspaces` moves the
        origin inside and checks the volume against Qhull's halfspace intersection.

        Raises:
            GeometryError: the polytope is empty or unbounded.
        """
        from .kinematic_region import vertices_from_halfspaces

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


def paper_box_regions(
    schedule: ContactSchedule,
    nominal_com_height: float | None = None,
    size=None,
    height: float | None = None,
) -> list[ComPolytope]:
    """The paper's CoM box per phase (Sec. IV-A), scaled to the robot.

    The paper (Atlas) centres a 0.3 x 0.3 x 0.1 m box 0.8 m above the middle of the stance soles.
    For another robot we scale the whole box by ``s = nominal_com_height / 0.8``: it is centred at
    the robot's nominal CoM height above the middle of the stance soles (the mean of their
    centres) and measures ``s * (0.3, 0.3, 0.1)`` m (Talos, h = 0.877 m: 0.329 x 0.329 x 0.110 m).

    Args:
        schedule: The contact schedule.
        nominal_com_height: Robot CoM height above its soles in the nominal posture [m]; None keeps
            the paper's numbers unscaled.
        size: Override the full box size (3,) [m].
        height: Override the centre height above the soles [m].

    Returns:
        One :class:`ComPolytope` per phase.
    """
    scale = 1.0 if nominal_com_height is None else nominal_com_height / PAPER_BOX_HEIGHT
    if not np.isfinite(scale) or scale <= 0:
        raise InvalidInputError(f"nominal_com_height = {nominal_com_height} m; expected > 0.")
    size = PAPER_BOX_SIZE * scale if size is None else np.asarray(size, float)
    height = PAPER_BOX_HEIGHT * scale if height is None else float(height)
    return [
        ComPolytope.box(phase.support_center + [0.0, 0.0, height], size)
        for phase in schedule.phases
    ]


@dataclass(frozen=True)
class ComEllipsoid:
    """An ellipsoidal CoM region ``{r | (r - c)^T Q (r - c) <= 1}`` (eq. 19).

    Attributes:
        center: Centre c = r* [m] (3,).
        Q: (3, 3) symmetric positive definite [1/m^2]; semi-axis lengths are ``1/sqrt(eig(Q))``.
    """

    center: np.ndarray
    Q: np.ndarray

    def __post_init__(self) -> None:
        """Check shapes and positive definiteness."""
        center = np.asarray(self.center, float)
        q = np.asarray(self.Q, float)
        if (
            center.shape != (3,)
            or q.shape != (3, 3)
            or not np.all(np.isfinite(q))
            or not np.all(np.isfinite(center))
        ):
            raise InvalidInputError("ComEllipsoid needs a finite center (3,) and Q (3, 3).")
        if not np.allclose(q, q.T) or np.min(np.linalg.eigvalsh(0.5 * (q + q.T))) <= 0:
            raise GeometryError(
                f"ComEllipsoid Q = {q.tolist()} is not symmetric positive definite."
            )
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "Q", 0.5 * (q + q.T))

    @classmethod
    def inscribed_in_box(cls, box: ComPolytope) -> ComEllipsoid:
        """The ellipsoid with the box's half sizes as semi-axes (the paper's Sec. IV-A choice)."""
        if not box.is_box:
            raise InvalidInputError("inscribed_in_box needs an axis-aligned box ComPolytope.")
        return cls(box.box_center, np.diag(1.0 / box.box_half_sizes**2))

    @classmethod
    def inscribed_in_polytope(cls, polytope: ComPolytope) -> ComEllipsoid:
        """The largest-volume *axis-aligned* ellipsoid inside ``polytope``.

        Maximizes ``Σ log a_d`` over centre c and semi-axes a subject to
        ``|diag(a) A_k| + A_k c <= b_k`` for every facet k (the ellipsoid's support function in
        direction A_k); a small smooth convex program solved with SLSQP. For a box it returns the
        box-inscribed ellipsoid.
        """
        if polytope.is_box:
            return cls.inscribed_in_box(polytope)
        from scipy.optimize import minimize

        a_matrix, b = polytope.A, polytope.b
        start_center = polytope.vertices.mean(axis=0)
        slack = np.min((b - a_matrix @ start_center) / np.linalg.norm(a_matrix, axis=1))
        x0 = np.concatenate([start_center, np.full(3, max(slack, 1e-4) * 0.5)])

        def support(x):
            return b - a_matrix @ x[:3] - np.linalg.norm(a_matrix * x[3:], axis=1)

        result = minimize(
            lambda x: -np.sum(np.log(x[3:])),
            x0,
            method="SLSQP",
            constraints=[{"type": "ineq", "fun": support}],
            bounds=[(None, None)] * 3 + [(1e-6, None)] * 3,
            options={"ftol": 1e-12, "maxiter": 500},
        )
        x = result.x if result.success else x0
        scale = 1.0 if np.all(support(x) >= -1e-9) else 0.999
        return cls(x[:3], np.diag(1.0 / (scale * x[3:]) ** 2))

    @property
    def semi_axes(self) -> np.ndarray:
        """Semi-axis lengths [m] (ascending), ``1/sqrt(eig(Q))``."""
        return np.sort(1.0 / np.sqrt(np.linalg.eigvalsh(self.Q)))

    def contains(self, point, tolerance: float = 1e-9) -> bool:
        """Whether ``(p - c)^T Q (p - c) <= 1 + tolerance``."""
        d = np.asarray(point, float) - self.center
        return bool(d @ self.Q @ d <= 1.0 + tolerance)

    def boundary_points(self, n: int = 200, seed: int = 0) -> np.ndarray:
        """``n`` points on the boundary [m] (n, 3) (for tests and plots)."""
        rng = np.random.default_rng(seed)
        u = rng.normal(size=(n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        lower = np.linalg.cholesky(self.Q)  # Q = L L^T; r = c + L^{-T} u
        return self.center + np.linalg.solve(lower.T, u.T).T

    def bounding_box(self) -> ComPolytope:
        """The smallest axis-aligned box containing the ellipsoid."""
        half = np.sqrt(np.diag(np.linalg.inv(self.Q)))
        return ComPolytope.box(self.center, 2 * half)

    def to_dict(self) -> dict:
        """Plan-file form ``{center, Q}``."""
        return {"center": self.center.tolist(), "Q": self.Q.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> ComEllipsoid:
        """Inverse of :meth:`to_dict`."""
        return cls(np.array(data["center"], float), np.array(data["Q"], float))
