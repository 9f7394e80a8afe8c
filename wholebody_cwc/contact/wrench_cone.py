"""Contact Wrench Cone (CWC) and its margin (Sec. II, eqs. 1-3 and 5-8).

The CWC is the set of total contact wrenches ``w = (f, tau_O)`` (force [N], torque about the world
origin [N m], world frame) that the contacts can produce with every point force inside its
linearized friction cone. It is built from generators (eq. 1-2, V-representation) and converted
to facets (eq. 3, H-representation) with the double description method (pycddlib).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..exceptions import GeometryError, InvalidInputError
from ..geometry.spatial import wrench_transform
from .surface import ContactSurface


def cone_generators(
    contacts: Sequence[ContactSurface],
    n_edges: int = 4,
    pyramid: Literal["inner", "outer"] = "inner",
) -> np.ndarray:
    """Generators ``w_i^j = [e_i^j; p_i × e_i^j]`` of the CWC (eq. 1), one column each.

    Args:
        contacts: Active contact surfaces; every polygon vertex is a contact point p_i.
        n_edges: Friction-pyramid edges n_e per point.
        pyramid: ``"inner"`` or ``"outer"`` (see :meth:`ContactSurface.friction_cone_edges`).

    Returns:
        (6, sum_i M_i * n_e) generator wrenches [unit force, m × unit force].
    """
    if len(contacts) == 0:
        raise InvalidInputError("contacts is empty; a wrench cone needs at least one contact.")
    columns = []
    for contact in contacts:
        edges = contact.friction_cone_edges(n_edges, pyramid)  # (n_e, 3)
        points = contact.points  # (M, 3)
        forces = np.repeat(edges[None, :, :], len(points), axis=0).reshape(-1, 3)
        positions = np.repeat(points, len(edges), axis=0)
        columns.append(np.hstack([forces, np.cross(positions, forces)]))
    return np.vstack(columns).T


def facets_from_generators(generators: np.ndarray) -> np.ndarray:
    """H-representation ``{w | A w <= 0}`` of ``ConvexCone(generators)`` (eqs. 2-3).

    The double description method (pycddlib) gives the facets; equality constraints (generators
    spanning less than R^6) become two opposite inequalities; rows have unit length (Sec. II-A).
    pycddlib-standalone works in floating point only, and on nearly degenerate cones (two soles
    a fraction of a degree apart in yaw) it returns wrong answers without an error: 2 "facets"
    instead of 140 for soles 1e-6 rad apart, 171 instead of 172 at 0.01 rad (tested). So the
    answer is always cross-checked with Qhull's hull of a 5-D section of the cone
    (:func:`_facets_by_qhull`): every row of either method that all generators satisfy (a valid
    supporting half-space) is kept, duplicates removed. Extra valid rows change neither the cone
    (it is contained in each) nor the margin of eq. 8 (a ball inside the cone is inside every
    valid half-space), and a facet missed by one method is supplied by the other.

    Args:
        generators: (6, G) cone generators.

    Returns:
        (n_f, 6) unit normals a_k.

    Raises:
        GeometryError: neither method produced a valid facet (degenerate or non-pointed cone).
    """
    scale = np.linalg.norm(generators, axis=0)
    unit = generators / scale
    errors: list[str] = []
    rows = [_facets_by_cdd(unit, errors)]
    try:
        rows.append(_facets_by_qhull(unit, errors))
    except GeometryError as error:
        errors.append(str(error))
    candidates = np.vstack([r for r in rows if len(r)]) if any(len(r) for r in rows) else None
    if candidates is None:
        raise GeometryError(f"no facet found for the contact wrench cone: {'; '.join(errors)}")
    valid = candidates[np.max(candidates @ unit, axis=1) <= 1e-9]
    if len(valid) == 0:
        raise GeometryError(f"no valid facet found for the contact wrench cone: {errors}")
    return _unique_rows(valid)


def _unique_rows(rows: np.ndarray, decimals: int = 8) -> np.ndarray:
    """Rows without duplicates (unit rows compared at ``decimals`` decimals)."""
    _, index = np.unique(np.round(rows, decimals) + 0.0, axis=0, return_index=True)
    return rows[np.sort(index)]


def _facets_by_cdd(unit_generators: np.ndarray, errors: list[str]) -> np.ndarray:
    """Facet normals from cdd's double description (floating point), or (0, 6) on failure."""
    import cdd

    rows = np.hstack([np.zeros((unit_generators.shape[1], 1)), unit_generators.T])
    try:
        matrix = cdd.matrix_from_array(rows.tolist(), rep_type=cdd.RepType.GENERATOR)
        polyhedron = cdd.polyhedron_from_matrix(matrix)
    except RuntimeError as error:  # "Numerical inconsistency is found"
        errors.append(str(error).strip())
        return np.zeros((0, 6))
    inequalities = cdd.copy_inequalities(polyhedron)
    array = np.array(inequalities.array, dtype=float).reshape(-1, 7)
    # cdd rows [b, c] mean b + c.w >= 0; the cone has b = 0, so A = -c.
    normals = -array[:, 1:]
    linearity = sorted(inequalities.lin_set)
    if linearity:
        normals = np.vstack([normals, -normals[linearity]])
    norms = np.linalg.norm(normals, axis=1)
    return normals[norms > 1e-12] / norms[norms > 1e-12, None]


def _facets_by_qhull(unit_generators: np.ndarray, errors: list[str]) -> np.ndarray:
    """Facets of a pointed, full-dimensional cone from the convex hull of a 5-D section.

    With c a unit direction strictly inside the dual cone (c.g > 0 for every generator g), the
    section ``{y | c.y = 1}`` of the cone is the polytope conv(g / c.g). A hull facet
    ``n.z + d <= 0`` in the section's coordinates ``z = B^T y`` (B an orthonormal basis of c's
    complement) lifts to the cone facet ``(B n + d c).w <= 0``.
    """
    from scipy.optimize import linprog
    from scipy.spatial import ConvexHull, QhullError

    n = unit_generators.shape[1]
    # max t s.t. g_i.c >= t, -1 <= c <= 1: a direction c well inside the dual cone.
    result = linprog(
        np.r_[np.zeros(6), -1.0],
        A_ub=np.hstack([-unit_generators.T, np.ones((n, 1))]),
        b_ub=np.zeros(n),
        bounds=[(-1, 1)] * 6 + [(None, None)],
        method="highs",
    )
    if result.status != 0 or result.x[-1] <= 1e-9:
        raise GeometryError(
            "the contact wrench cone is not pointed (it contains a line), or cdd failed: "
            f"{'; '.join(dict.fromkeys(errors))}. Check that the contacts are not degenerate."
        )
    direction = result.x[:6] / np.linalg.norm(result.x[:6])
    basis = np.linalg.svd(np.eye(6) - np.outer(direction, direction))[0][:, :5]
    section = (unit_generators / (direction @ unit_generators)).T @ basis
    try:
        hull = ConvexHull(section)
    except QhullError as error:
        raise GeometryError(
            f"the contact wrench cone is degenerate (its generators span fewer than 6 "
            f"dimensions and cdd failed: {errors}): {error}"
        ) from error
    facets = hull.equations[:, :5] @ basis.T + hull.equations[:, 5:6] * direction
    facets /= np.linalg.norm(facets, axis=1, keepdims=True)
    return _unique_rows(facets)


@dataclass(frozen=True)
class ContactWrenchCone:
    """The CWC of a set of contacts, in both representations.

    Attributes:
        contacts: The contacts it was built from.
        n_edges: Friction-pyramid edges per contact point.
        pyramid: ``"inner"`` or ``"outer"`` friction pyramid.
        generators: (6, G) generator wrenches of eq. 1 (columns).
        facets: (n_f, 6) unit facet normals a_k of eq. 3: the cone is ``{w | facets @ w <= 0}``.
    """

    contacts: tuple[ContactSurface, ...]
    n_edges: int
    pyramid: str
    generators: np.ndarray
    facets: np.ndarray

    @classmethod
    def from_contacts(
        cls,
        contacts: Sequence[ContactSurface],
        n_edges: int = 4,
        pyramid: Literal["inner", "outer"] = "inner",
    ) -> ContactWrenchCone:
        """Build the CWC of ``contacts`` (eqs. 1-3) with the double description method."""
        generators = cone_generators(contacts, n_edges, pyramid)
        return cls(
            tuple(contacts), int(n_edges), pyramid, generators, facets_from_generators(generators)
        )

    @property
    def n_facets(self) -> int:
        """Number of facets n_f."""
        return len(self.facets)

    def translated(
        self, offset: np.ndarray, contacts: Sequence[ContactSurface]
    ) -> ContactWrenchCone:
        """The same cone for contacts moved by ``offset`` [m] (used by :class:`WrenchConeCache`).

        A wrench at the origin of moved contacts is ``T(d) w`` (eq. 6), so the generators map by
        ``T(d)`` and the facets by ``T(d)^{-T} = T(-d)^T``, renormalized.
        """
        transform = wrench_transform(offset)
        facets = self.facets @ wrench_transform(-np.asarray(offset, float))
        facets /= np.linalg.norm(facets, axis=1, keepdims=True)
        return ContactWrenchCone(
            tuple(contacts), self.n_edges, self.pyramid, transform @ self.generators, facets
        )

    def contains(self, wrench: np.ndarray, tolerance: float = 1e-9) -> bool:
        """Whether ``wrench`` (6,) [N, N m] lies in the cone, ``max_k a_k.w <= tolerance``."""
        return bool(np.max(self.facets @ np.asarray(wrench, float)) <= tolerance)

    def margin_vectors(self, disturbance_point, disturbance_norm=None) -> np.ndarray:
        """Vectors ``ā_k = -a_k / sqrt(a_k^T T(p_w) Q_w^{-1} T(p_w)^T a_k)`` of eq. 8.

        Args:
            disturbance_point: Point p_w where the disturbance wrench is applied [m], (3,).
            disturbance_norm: Q_w (6, 6) symmetric positive definite, the norm of the disturbance
                wrench (eq. 5); identity when None.

        Returns:
            (n_f, 6) margin vectors; ``ā_k . w`` is the margin [N or N m, in the norm Q_w] of
            wrench w with respect to facet k.
        """
        point = np.asarray(disturbance_point, float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise InvalidInputError(
                f"disturbance_point = {point.tolist()}; expected 3 finite coordinates [m]."
            )
        q_inverse = np.eye(6) if disturbance_norm is None else _inverse_spd(disturbance_norm)
        transform = wrench_transform(point)
        metric = transform @ q_inverse @ transform.T
        scale = np.sqrt(np.einsum("ki,ij,kj->k", self.facets, metric, self.facets))
        return -self.facets / scale[:, None]

    def margin(self, wrench, disturbance_point, disturbance_norm=None) -> float:
        """CWC margin ε of ``wrench`` (eq. 8): the largest disturbance the contacts still resist.

        Args:
            wrench: Contact wrench ``(f, tau_O)`` (6,) [N, N m], e.g.
                ``[m r̈ - m g; k̇_O - r × m g]`` (eq. 4).
            disturbance_point: p_w [m] (3,).
            disturbance_norm: Q_w (6, 6), identity when None.

        Returns:
            ε in the units of the Q_w-norm of a wrench; negative when the wrench is outside
            the cone.
        """
        vectors = self.margin_vectors(disturbance_point, disturbance_norm)
        return float(np.min(vectors @ np.asarray(wrench, float)))


def _inverse_spd(matrix) -> np.ndarray:
    matrix = np.asarray(matrix, float)
    if matrix.shape != (6, 6) or not np.all(np.isfinite(matrix)):
        raise InvalidInputError(f"Q_w has shape {matrix.shape}; expected a finite (6, 6) matrix.")
    if not np.allclose(matrix, matrix.T, atol=1e-12 * max(1.0, np.abs(matrix).max())):
        raise InvalidInputError("Q_w is not symmetric; expected a symmetric positive-definite 6x6.")
    try:
        factor = np.linalg.cholesky(matrix)
    except np.linalg.LinAlgError as error:
        raise InvalidInputError(
            "Q_w is not positive definite; expected a symmetric positive-definite 6x6 "
            "(e.g. np.eye(6), or diag(1, 1, 1, 1/l^2, 1/l^2, 1/l^2) to weigh torques by a "
            "length l)."
        ) from error
    inverse_factor = np.linalg.inv(factor)
    return inverse_factor.T @ inverse_factor


class WrenchConeCache:
    """Cache of CWCs by contact set, invariant to translations of the whole set.

    Gait phases repeat: every left single support of a straight flat walk has the same contact
    geometry up to a translation, so cdd runs once per distinct shape. The cache is an object the
    caller owns (no module-level state).
    """

    def __init__(self, n_edges: int = 4, pyramid: Literal["inner", "outer"] = "inner"):
        """Create an empty cache for cones with ``n_edges`` edges and the given pyramid kind."""
        self.n_edges = n_edges
        self.pyramid = pyramid
        self._cones: dict[tuple, ContactWrenchCone] = {}
        self.hits = 0
        self.misses = 0

    def __len__(self) -> int:
        """Number of distinct cones computed."""
        return len(self._cones)

    def get(self, contacts: Sequence[ContactSurface]) -> ContactWrenchCone:
        """Return the CWC of ``contacts``, computing it with cdd only for a new shape."""
        origin = contacts[0].points[0]
        key = tuple(contact.local_frame_key(origin) for contact in contacts)
        cone = self._cones.get(key)
        if cone is None:
            self.misses += 1
            cone = ContactWrenchCone.from_contacts(contacts, self.n_edges, self.pyramid)
            self._cones[key] = cone.translated(-origin, contacts)  # stored at origin 0
            return cone
        self.hits += 1
        return cone.translated(origin, contacts)
