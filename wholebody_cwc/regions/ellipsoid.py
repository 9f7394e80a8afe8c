"""Ellipsoidal CoM admissible region ``{r | (r - c)^T Q (r - c) <= 1}`` (eq. 19).

The SOCP case of the planner. Lengths [m], Q in [1/m^2].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import GeometryError, InvalidInputError
from .polytope import ComPolytope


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

