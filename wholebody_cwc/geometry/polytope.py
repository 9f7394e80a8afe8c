"""Convex polytopes in both descriptions, shared by the CoM regions and the planner.

Vertices ↔ half-spaces (cdd's double description, Qhull as fallback), vertex pruning, hull
volumes, the Chebyshev radius and uniform sampling. Units are those of the points (the CoM
regions use [m], volumes [m^3]).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import GeometryError, InvalidInputError


# ====================================================================== polytope helpers
def cdd_vertices(a: np.ndarray, b: np.ndarray, interior: np.ndarray | None = None) -> np.ndarray:
    """Vertices of ``{x | a x <= b}`` (cdd H → V); empty (0, 3) array if empty.

    cdd's floating-point pivoting can drop degenerate vertices (several facets through one
    vertex) when the origin is far from the polytope, so the problem is solved with the origin
    moved to ``interior`` (default: the Chebyshev centre), and the result is checked against
    qhull's halfspace intersection (volume); on a mismatch qhull's vertices are used.

    Raises:
        GeometryError: the polyhedron is unbounded.
    """
    import cdd

    a = np.asarray(a, float)
    b = np.asarray(b, float)
    if interior is None:
        radius, interior = chebyshev_radius(a, b)
        if interior is None or radius <= 0:
            interior = np.zeros(a.shape[1])
    shifted = b - a @ interior
    matrix = cdd.matrix_from_array(
        np.hstack([shifted[:, None], -a]).tolist(), rep_type=cdd.RepType.INEQUALITY
    )
    try:
        generators = np.array(cdd.copy_generators(cdd.polyhedron_from_matrix(matrix)).array)
    except RuntimeError:  # cdd's float arithmetic: "Numerical inconsistency is found"
        return _qhull_vertices(a, shifted, interior)
    if generators.size == 0:
        return np.zeros((0, a.shape[1]))
    if np.any(np.abs(generators[:, 0]) < 0.5):
        raise GeometryError("the polyhedron {x | A x <= b} is unbounded (it has rays).")
    vertices = unique_points(generators[:, 1:] / generators[:, :1] + interior)
    if np.all(shifted > 1e-9) and len(vertices) >= 4:
        from scipy.spatial import HalfspaceIntersection

        try:
            qhull = HalfspaceIntersection(np.hstack([a, -shifted[:, None]]), np.zeros(a.shape[1]))
            reference = unique_points(qhull.intersections + interior, 1e-7)
        except Exception:  # qhull failure: keep cdd's answer
            return vertices
        volume, expected = hull_volume(vertices), hull_volume(reference)
        if abs(volume - expected) > 1e-6 * max(expected, 1e-12):
            return reference
    return vertices


def cdd_facets(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Irredundant facets ``(A, b)`` (unit rows) of the hull of ``vertices`` (cdd V → H).

    Raises:
        GeometryError: the hull is not full-dimensional.
    """
    import cdd

    vertices = np.asarray(vertices, float)
    matrix = cdd.matrix_from_array(
        np.hstack([np.ones((len(vertices), 1)), vertices]).tolist(),
        rep_type=cdd.RepType.GENERATOR,
    )
    inequalities = cdd.copy_inequalities(cdd.polyhedron_from_matrix(matrix))
    if inequalities.lin_set:
        raise GeometryError(
            f"the hull of {len(vertices)} points is flat (not full-dimensional); a CoM region "
            "needs volume."
        )
    rows = np.array(inequalities.array)
    a, b = -rows[:, 1:], rows[:, 0]
    norms = np.linalg.norm(a, axis=1)
    keep = norms > 1e-12
    return a[keep] / norms[keep, None], b[keep] / norms[keep]


def _qhull_vertices(a: np.ndarray, shifted: np.ndarray, interior: np.ndarray) -> np.ndarray:
    """Vertices by Qhull's halfspace intersection around ``interior`` ((0, n) if not inside)."""
    from scipy.spatial import HalfspaceIntersection

    if not np.all(shifted > 1e-12):
        return np.zeros((0, a.shape[1]))
    qhull = HalfspaceIntersection(np.hstack([a, -shifted[:, None]]), np.zeros(a.shape[1]))
    return unique_points(qhull.intersections + interior, 1e-7)


def vertices_from_halfspaces(a, b) -> np.ndarray:
    """Vertices of the bounded polyhedron ``{x | a x <= b}``; (0, n) if empty.

    cdd H → V made robust to degenerate vertices (origin moved inside, qhull cross-check; see
    :func:`cdd_vertices`).
    """
    return cdd_vertices(np.asarray(a, float), np.asarray(b, float))


def halfspaces_from_vertices(vertices) -> tuple[np.ndarray, np.ndarray]:
    """Irredundant facets ``(A, b)`` with unit rows of the hull of ``vertices`` (cdd V → H)."""
    return cdd_facets(np.asarray(vertices, float))


def unique_points(points: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    """Points without duplicates (max-norm distance <= ``tolerance``), first occurrence kept."""
    out: list[np.ndarray] = []
    for p in points:
        if not any(np.max(np.abs(p - q)) <= tolerance for q in out):
            out.append(p)
    return np.array(out).reshape(-1, points.shape[1])


def hull_volume(points: np.ndarray) -> float:
    """Volume of the convex hull of ``points`` (0 for flat point sets) [units^3]."""
    from scipy.spatial import ConvexHull

    try:
        return float(ConvexHull(points).volume)
    except Exception:  # qhull raises on flat point sets
        return 0.0


def chebyshev_radius(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray | None]:
    """Chebyshev ball of ``{x | a x <= b}`` (rows of ``a`` unit): ``(radius, centre)``.

    The radius is negative when the polyhedron is empty (the least violation), ``-inf`` if the
    LP fails.
    """
    from scipy.optimize import linprog

    n = a.shape[1]
    result = linprog(
        np.r_[np.zeros(n), -1.0],
        A_ub=np.hstack([a, np.ones((len(a), 1))]),
        b_ub=b,
        bounds=[(None, None)] * n + [(None, 10.0)],
        method="highs",
    )
    if result.status != 0:
        return -np.inf, None
    return float(result.x[-1]), result.x[:n]


def prune_vertices(vertices: np.ndarray, max_vertices: int) -> np.ndarray:
    """Drop vertices greedily (least hull volume lost first) until at most ``max_vertices`` remain.

    Each round evaluates the volume lost by removing each vertex alone and removes up to a third
    of the excess at once (the cheapest ones), so large vertex sets prune in a few rounds.

    The hull of a subset of the vertices lies inside the original hull, so the result is an
    inner (conservative) approximation.
    """
    vertices = np.asarray(vertices, float)
    if int(max_vertices) != max_vertices or max_vertices < 4:
        raise InvalidInputError(f"max_vertices = {max_vertices}; expected an integer >= 4.")
    while len(vertices) > max_vertices:
        remaining = [hull_volume(np.delete(vertices, k, axis=0)) for k in range(len(vertices))]
        # drop up to a third of the excess per round, the vertices whose removal costs least
        count = max(1, (len(vertices) - max_vertices) // 3)
        vertices = np.delete(vertices, np.argsort(remaining)[::-1][:count], axis=0)
    return vertices


def sample_in_polytope(
    a: np.ndarray, b: np.ndarray, vertices: np.ndarray, n: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` uniform random points of ``{x | a x <= b}`` (rejection from the vertices' box)."""
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    out = np.zeros((0, vertices.shape[1]))
    while len(out) < n:
        candidates = rng.uniform(low, high, size=(max(64, 4 * n), vertices.shape[1]))
        inside = np.all(candidates @ a.T <= b + 1e-12, axis=1)
        out = np.vstack([out, candidates[inside]])
    return out[:n]



