"""The contact wrench cone and its margin against independent derivations (eqs. 1-8)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, Delaunay

from wholebody_cwc import (
    ContactSurface,
    ContactWrenchCone,
    GeometryError,
    InvalidInputError,
    WrenchConeCache,
    wrench_transform,
)
from wholebody_cwc.geometry.spatial import rotation_about_axis


def caron_cwc(X: float, Y: float, mu: float) -> np.ndarray:
    """Closed-form 16-row CWC of a rectangle (Caron, Pham, Nakamura, ICRA 2015), F w <= 0."""
    s = -(X + Y) * mu
    return np.array(
        [
            [-1, 0, -mu, 0, 0, 0],
            [1, 0, -mu, 0, 0, 0],
            [0, -1, -mu, 0, 0, 0],
            [0, 1, -mu, 0, 0, 0],
            [0, 0, -Y, -1, 0, 0],
            [0, 0, -Y, 1, 0, 0],
            [0, 0, -X, 0, -1, 0],
            [0, 0, -X, 0, 1, 0],
            [-Y, -X, s, mu, mu, -1],
            [-Y, X, s, mu, -mu, -1],
            [Y, -X, s, -mu, mu, -1],
            [Y, X, s, -mu, -mu, -1],
            [Y, X, s, mu, mu, 1],
            [Y, -X, s, mu, -mu, 1],
            [-Y, X, s, -mu, mu, 1],
            [-Y, -X, s, -mu, -mu, 1],
        ],
        dtype=float,
    )


def same_rows_up_to_scale(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> bool:
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    if a.shape != b.shape:
        return False
    distance = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return bool(np.all(distance.min(axis=1) < tol) and np.all(distance.min(axis=0) < tol))


def flat(name, x, y, length=0.2, width=0.1, mu=1.0, yaw=0.0):
    return ContactSurface.rectangle(
        name, [x, y, 0.0], rotation_about_axis([0, 0, 1], yaw), length, width, mu,
        allow_unusual=mu > 2,  # mu = 30: friction out of the way (the ZMP criterion)
    )


@pytest.mark.parametrize("pyramid", ["inner", "outer"])
@pytest.mark.parametrize(("length", "width", "mu_pyramid"), [(0.2, 0.1, 0.7), (0.25, 0.13, 0.3)])
def test_single_rectangle_matches_closed_form(pyramid, length, width, mu_pyramid):
    # Our inner 4-edge pyramid is |f_x|, |f_y| <= mu/sqrt(2) f_z; the outer one is
    # |f_x|, |f_y| <= mu f_z.
    mu = mu_pyramid * np.sqrt(2.0) if pyramid == "inner" else mu_pyramid
    contact = ContactSurface.rectangle("foot", np.zeros(3), np.eye(3), length, width, mu)
    cone = ContactWrenchCone.from_contacts([contact], n_edges=4, pyramid=pyramid)
    assert cone.n_facets == 16
    assert same_rows_up_to_scale(cone.facets, caron_cwc(length / 2, width / 2, mu_pyramid))


def test_closed_form_with_flipped_yaw_rows_is_rejected():
    # The comparison must catch the sign error a public controller made in the yaw rows.
    contact = ContactSurface.rectangle("foot", np.zeros(3), np.eye(3), 0.2, 0.1, 0.5 * np.sqrt(2))
    cone = ContactWrenchCone.from_contacts([contact])
    wrong = caron_cwc(0.1, 0.05, 0.5)
    wrong[8:, 5] *= -1
    assert not same_rows_up_to_scale(cone.facets, wrong)
    assert np.max(wrong @ cone.generators) > 1e-6  # real cone rays violate the wrong rows


def assert_generators_inside_and_facets_tight(cone: ContactWrenchCone):
    products = cone.facets @ cone.generators
    assert np.max(products) <= 1e-9
    norms = np.linalg.norm(cone.generators, axis=0)
    for k in range(cone.n_facets):
        tight = cone.generators[:, np.abs(products[k]) <= 1e-9 * norms]
        assert np.linalg.matrix_rank(tight, tol=1e-8) == 5, f"facet {k} is not a facet"
    np.testing.assert_allclose(np.linalg.norm(cone.facets, axis=1), 1.0, atol=1e-12)


def test_single_foot_generators_inside_and_tight():
    contact = ContactSurface.rectangle("foot", [0.3, -0.1, 0.0], np.eye(3), 0.21, 0.13, 0.8)
    assert_generators_inside_and_facets_tight(ContactWrenchCone.from_contacts([contact]))


def tilted_blocks():
    left = ContactSurface.rectangle(
        "left", [0.0, 0.1, 0.1], rotation_about_axis([1, 0, 0], np.radians(15)), 0.21, 0.13, 0.4
    )
    right = ContactSurface.rectangle(
        "right", [0.3, -0.1, 0.2], rotation_about_axis([0, 1, 0], np.radians(-15)), 0.21, 0.13, 0.4
    )
    return left, right


def test_tilted_non_coplanar_contacts():
    left, right = tilted_blocks()
    cone = ContactWrenchCone.from_contacts([left, right])
    assert_generators_inside_and_facets_tight(cone)
    assert np.linalg.matrix_rank(cone.facets) == 6  # pointed: no line inside the cone
    # The cone is pointed: some direction is strictly negative on every generator.
    res = linprog(
        np.zeros(6),
        A_ub=cone.generators.T,
        b_ub=-np.ones(cone.generators.shape[1]),
        bounds=[(None, None)] * 6,
        method="highs",
    )
    assert res.status == 0
    # Margin consistent: the barycentre of the generators is strictly inside.
    inside = cone.generators.mean(axis=1)
    point = 0.5 * (left.center + right.center)
    assert cone.margin(inside, point) > 0
    assert cone.margin(-inside, point) < 0
    assert 100 <= cone.n_facets <= 200


def test_non_coplanar_cone_is_larger_than_its_parts():
    left, right = tilted_blocks()
    both = ContactWrenchCone.from_contacts([left, right])
    for single in (left, right):
        part = ContactWrenchCone.from_contacts([single])
        assert np.max(both.facets @ part.generators) <= 1e-9


def nnls_in_cone(generators, wrench) -> float:
    """Relative residual of the best non-negative combination of the generators."""
    from scipy.optimize import nnls

    _, residual = nnls(generators, wrench, maxiter=5000)
    return residual / max(1.0, np.linalg.norm(wrench))


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-0.3, 0.3),
    y=st.floats(0.12, 0.3),
    yaw1=st.floats(-0.5, 0.5),
    yaw2=st.floats(-0.5, 0.5),
    zmp=st.tuples(st.floats(-0.6, 0.6), st.floats(-0.5, 0.5)),
    fz=st.floats(1.0, 1000.0),
    tangential=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
    yaw_torque=st.floats(-0.01, 0.01),
)
def test_flat_ground_cwc_equals_zmp_criterion(x, y, yaw1, yaw2, zmp, fz, tangential, yaw_torque):
    """Hirukawa et al.: with large friction, w is in the CWC iff f_z > 0 and the ZMP is inside."""
    left = flat("left", x, y, yaw=yaw1, mu=30.0)
    right = flat("right", -x, -y, yaw=yaw2, mu=30.0)
    cone = ContactWrenchCone.from_contacts([left, right])
    corners = np.vstack([left.points, right.points])[:, :2]
    hull = ConvexHull(corners)
    # Stay 2 mm away from the polygon boundary (the criterion is sharp there).
    distance = np.max(hull.equations[:, :2] @ np.asarray(zmp) + hull.equations[:, 2])
    if abs(distance) < 2e-3:
        return
    inside_polygon = distance < 0
    assert inside_polygon == bool(Delaunay(corners).find_simplex(np.asarray(zmp)) >= 0)
    fx, fy = tangential[0] * fz, tangential[1] * fz
    # Torque about the origin of a force f applied at the ZMP (on z = 0) plus a yaw torque.
    torque = np.cross([zmp[0], zmp[1], 0.0], [fx, fy, fz]) + [0.0, 0.0, yaw_torque * fz]
    wrench = np.concatenate([[fx, fy, fz], torque])
    assert cone.contains(wrench, tolerance=1e-9 * fz) == inside_polygon
    assert not cone.contains(-wrench, tolerance=-1e-9 * fz)  # f_z < 0 is never in the cone


def ray_exit(cone: ContactWrenchCone, wrench, direction) -> float:
    """Largest t with wrench + t * direction in ConvexCone(generators): an LP on the generators."""
    n = cone.generators.shape[1]
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    a_eq = np.hstack([cone.generators, -direction[:, None]])
    res = linprog(
        cost, A_eq=a_eq, b_eq=wrench, bounds=[(0, None)] * n + [(None, None)], method="highs"
    )
    assert res.status == 0
    return res.x[-1]


def random_spd(rng, n=6):
    m = rng.normal(size=(n, n))
    return m @ m.T + 0.5 * np.eye(n)


@pytest.mark.parametrize("seed", range(8))
def test_margin_equals_independent_lp(seed):
    rng = np.random.default_rng(seed)
    left, right = tilted_blocks() if seed % 2 else (flat("l", 0, 0.1), flat("r", 0.2, -0.1))
    cone = ContactWrenchCone.from_contacts([left, right])
    wrench = cone.generators @ rng.uniform(0, 10, cone.generators.shape[1])
    point = rng.uniform(-0.2, 0.2, 3) + [0.1, 0, 0.3]
    q_w = random_spd(rng) if seed >= 4 else None
    epsilon = cone.margin(wrench, point, q_w)
    assert epsilon > 0
    q_inv = np.eye(6) if q_w is None else np.linalg.inv(q_w)
    chol = np.linalg.cholesky(q_inv)  # disturbances w_d = chol @ u with |u| <= eps
    transform = wrench_transform(point)
    # 1) the worst facet's direction leaves the cone exactly at eps (LP on the generators)
    k = int(np.argmin(cone.margin_vectors(point, q_w) @ wrench))
    a = cone.facets[k]
    u_star = chol.T @ transform.T @ a
    u_star /= np.linalg.norm(u_star)
    direction = transform @ chol @ u_star
    np.testing.assert_allclose(ray_exit(cone, wrench, direction), epsilon, rtol=1e-6)
    # 2) no other direction of the ellipsoid leaves earlier: the ellipsoid is inside the cone
    for _ in range(40):
        u = rng.normal(size=6)
        u /= np.linalg.norm(u)
        assert ray_exit(cone, wrench, transform @ chol @ u) >= epsilon * (1 - 1e-6)
    # 3) bisection on the worst direction: just outside is not representable (NNLS)
    assert nnls_in_cone(cone.generators, wrench + 0.999 * epsilon * direction) < 1e-9
    assert nnls_in_cone(cone.generators, wrench + 1.01 * epsilon * direction) > 1e-6


def test_margin_is_negative_outside():
    cone = ContactWrenchCone.from_contacts([flat("l", 0, 0.1), flat("r", 0, -0.1)])
    outside = np.array([0, 0, 100.0, 50.0, 0, 0])  # ZMP at y = 0.5 m, far outside
    assert not cone.contains(outside)
    assert cone.margin(outside, np.zeros(3)) < 0


def test_cache_translates_exactly():
    cache = WrenchConeCache()
    base = [flat("l", 0, 0.1), flat("r", 0.25, -0.1)]
    moved = [flat("l", 1.5, 0.3), flat("r", 1.75, 0.1)]
    first, second = cache.get(base), cache.get(moved)
    assert (cache.misses, cache.hits, len(cache)) == (1, 1, 1)
    direct = ContactWrenchCone.from_contacts(moved)
    assert same_rows_up_to_scale(second.facets, direct.facets, tol=1e-9)
    np.testing.assert_allclose(second.generators, direct.generators, atol=1e-12)
    assert same_rows_up_to_scale(first.facets, ContactWrenchCone.from_contacts(base).facets)


@pytest.mark.parametrize("mu", [0.0, -0.3, float("nan"), float("inf")])
def test_bad_friction_raises(mu):
    with pytest.raises(InvalidInputError, match="mu"):
        ContactSurface.rectangle("foot", np.zeros(3), np.eye(3), 0.2, 0.1, mu)


@pytest.mark.parametrize(
    "vertices",
    [
        [[0, 0], [1, 0], [2, 0]],  # collinear
        [[0, 0], [1, 0]],  # too few
        [[0, 0], [1, 0], [0.2, 0.2], [0, 1]],  # non-convex
        [[0, 0], [0, 0], [1, 0], [0, 1]],  # repeated
    ],
)
def test_bad_polygon_raises(vertices):
    with pytest.raises(GeometryError, match="polygon"):
        ContactSurface("foot", np.zeros(3), np.eye(3), np.array(vertices, float), 1.0)


def test_nan_pose_raises():
    with pytest.raises(InvalidInputError, match="NaN"):
        ContactSurface.rectangle("foot", [0, np.nan, 0], np.eye(3), 0.2, 0.1, 1.0)
    with pytest.raises(InvalidInputError, match="rotation"):
        ContactSurface.rectangle("foot", [0, 0, 0], 2 * np.eye(3), 0.2, 0.1, 1.0)


def test_bad_pyramid_and_q_w():
    contact = flat("l", 0, 0)
    with pytest.raises(InvalidInputError, match="inner"):
        contact.friction_cone_edges(4, "middle")
    cone = ContactWrenchCone.from_contacts([contact])
    with pytest.raises(InvalidInputError, match="positive"):
        cone.margin_vectors(np.zeros(3), -np.eye(6))


def test_edges_inner_and_outer_bracket_the_coulomb_cone():
    contact = flat("l", 0, 0, mu=0.6)
    for n_edges in (4, 6, 8):
        inner = contact.friction_cone_edges(n_edges, "inner")
        outer = contact.friction_cone_edges(n_edges, "outer")
        ratio_inner = np.linalg.norm(inner[:, :2], axis=1) / inner[:, 2]
        ratio_outer = np.linalg.norm(outer[:, :2], axis=1) / outer[:, 2]
        np.testing.assert_allclose(ratio_inner, 0.6)  # on the Coulomb cone
        # outer faces tangent to the Coulomb cone: face midpoints at mu
        mid = 0.5 * (outer[0] / outer[0, 2] + outer[1] / outer[1, 2])
        np.testing.assert_allclose(np.linalg.norm(mid[:2]), 0.6)
        assert np.all(ratio_outer > 0.6)


def test_qhull_fallback_agrees_with_cdd():
    from wholebody_cwc.contact.wrench_cone import _facets_by_qhull

    for contacts in (tilted_blocks(), (flat("l", 0, 0.1), flat("r", 0.2, -0.1, yaw=0.3))):
        cone = ContactWrenchCone.from_contacts(list(contacts))
        unit = cone.generators / np.linalg.norm(cone.generators, axis=0)
        assert same_rows_up_to_scale(_facets_by_qhull(unit, []), cone.facets, tol=1e-7)


def test_nearly_parallel_soles_still_give_a_valid_cone():
    # cdd's floating point fails here; the Qhull fallback must return a correct cone.
    left = flat("l", 0.25, 0.1875, mu=30.0, yaw=0.005859375)
    right = flat("r", -0.25, -0.1875, mu=30.0, yaw=0.0078125)
    cone = ContactWrenchCone.from_contacts([left, right])
    assert_generators_inside_and_facets_tight(cone)


@pytest.mark.parametrize("yaw", [1e-8, 1e-6, 1e-4, 1e-2])
def test_nearly_parallel_soles_zmp_criterion(yaw):
    """cdd's floating point alone returns 2-171 wrong facets here; the cross-check fixes it."""
    left, right = flat("l", 0.1, 0.1, mu=1.0), flat("r", 0.0, -0.1, mu=1.0, yaw=yaw)
    cone = ContactWrenchCone.from_contacts([left, right])
    assert np.max(cone.facets @ cone.generators) <= 1e-9
    corners = np.vstack([left.points, right.points])[:, :2]
    hull = ConvexHull(corners)
    rng = np.random.default_rng(3)
    for zmp in rng.uniform([-0.3, -0.3], [0.4, 0.3], size=(200, 2)):
        distance = np.max(hull.equations[:, :2] @ zmp + hull.equations[:, 2])
        if abs(distance) < 2e-3:
            continue
        wrench = np.concatenate([[0, 0, 100.0], np.cross([*zmp, 0.0], [0, 0, 100.0])])
        assert cone.contains(wrench, tolerance=1e-7) == (distance < 0)
