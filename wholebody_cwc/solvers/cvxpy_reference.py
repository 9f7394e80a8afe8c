"""The paper's problem rebuilt from a plan file alone and solved with cvxpy (reference model).

This is what a researcher would otherwise write: eqs. 10, 11, 14, 18 (literal, every vertex) and
23 as cvxpy expressions, built only from the plan file's recorded data (contact points and cone
edges, regions, weights, disturbance, boundary conditions). It serves two purposes: an independent
check of the package's QP assembly (tests) and the ``cvxpy-clarabel`` row of the benchmark.
cvxpy is an optional dependency (``pip install wholebody_cwc[bench]``).
"""

from __future__ import annotations

import time

import numpy as np

from ..exceptions import SolverError

SIGNS = np.array([[a, b, c] for a in (1, -1) for b in (1, -1) for c in (1, -1)], dtype=float)


def _facets(points: np.ndarray, edges: list[np.ndarray]) -> np.ndarray:
    """Unit facet normals of ConvexCone([e; p × e]) by cdd (eqs. 1-3), from raw arrays."""
    from ..contact.wrench_cone import facets_from_generators

    columns = [
        np.concatenate([e, np.cross(p, e)])
        for pts, es in zip(points, edges, strict=True)
        for p in pts
        for e in es
    ]
    return facets_from_generators(np.array(columns).T)


def build_reference(plan: dict):
    """Cvxpy problem of the plan file ``plan`` (a dict as written by ``CentroidalPlan.save``).

    Written independently of :mod:`wholebody_cwc.planning.problem`: eq. 23, or the robust
    objective in its literal max-min form (``cp.min`` of the margins instead of the planner's
    chained copies), from the plan file alone.

    Returns:
        ``(problem, variables)`` with variables ``r, rd, rdd, k_O, k_O_dot, eps, s`` (cvxpy).
    """
    try:
        import cvxpy as cp
    except ImportError as error:
        raise SolverError("cvxpy is not installed: pip install 'wholebody_cwc[bench]'.") from error

    t = np.array(plan["knots"]["t"])
    phase = np.array(plan["knots"]["phase"])
    n = len(t)
    dt = np.diff(t)[:, None]
    m = float(plan["mass"])
    g = np.array(plan["gravity"])
    q_inv = np.linalg.inv(np.array(plan["disturbance"]["Q_w"]))
    p_w = np.array(plan["disturbance"]["point"])
    r, rd, rdd = cp.Variable((n, 3)), cp.Variable((n, 3)), cp.Variable((n, 3))
    k, kd = cp.Variable((n, 3)), cp.Variable((n, 3))
    eps, s = cp.Variable(n), cp.Variable(n)
    cons = [
        rd[1:] - rd[:-1] == cp.multiply(dt, rdd[1:]),
        r[1:] - r[:-1] == cp.multiply(0.5 * dt, rd[:-1] + rd[1:]),
        k[1:] - k[:-1] == cp.multiply(dt, kd[1:]),
        eps >= float(plan.get("margin_lower_bound", 0.0)),
    ]
    boundary = plan["boundary"]
    for name, var, row in (
        ("initial_com", r, 0),
        ("initial_com_velocity", rd, 0),
        ("initial_com_acceleration", rdd, 0),
        ("initial_k_O", k, 0),
        ("initial_k_O_dot", kd, 0),
        ("final_com_velocity", rd, n - 1),
        ("final_k_O", k, n - 1),
        ("final_com", r, n - 1),
    ):
        if boundary.get(name) is not None:
            cons.append(var[row] == np.array(boundary[name]))
    # wrench = [m rdd - m g ; kd - r x m g];  r x (m g) = r @ skew(m g)^T... use cross matrix
    weight = m * g
    cross_weight = np.array(
        [[0, -weight[2], weight[1]], [weight[2], 0, -weight[0]], [-weight[1], weight[0], 0]]
    )
    force = m * rdd - np.tile(weight, (n, 1))
    torque = kd + r @ cross_weight.T  # (m g) × r = -(r × m g)
    regions = plan["com_region"]["per_phase"]
    # the momentum term bounds |k_G - k_ref|_1 (k_ref in the plan file, default 0): eq. 18 / 22
    # with k_O - k_ref in place of k_O
    reference = plan.get("momentum_reference")
    k_bound = k if reference is None else k - np.asarray(reference, float)
    linearization = plan.get("momentum_linearization")
    for index, data in enumerate(plan["phases"]):
        knots = np.flatnonzero(phase == index)
        if len(knots) == 0:
            continue
        points = [np.array(c["points"]) for c in data["contacts"]]
        edges = [np.array(c["edges"]) for c in data["contacts"]]
        facets = _facets(points, edges)
        # ā_k per knot (p_w may vary): group knots by p_w
        for point in np.unique(p_w[knots], axis=0):
            group = knots[np.all(np.isclose(p_w[knots], point), axis=1)]
            skew_p = np.array(
                [[0, -point[2], point[1]], [point[2], 0, -point[0]], [-point[1], point[0], 0]]
            )
            transform = np.block([[np.eye(3), np.zeros((3, 3))], [skew_p, np.eye(3)]])
            scale = np.sqrt(
                np.einsum("ki,ij,kj->k", facets, transform @ q_inv @ transform.T, facets)
            )
            abar = -facets / scale[:, None]
            lhs = force[group] @ abar[:, :3].T + torque[group] @ abar[:, 3:].T
            cons.append(cp.reshape(eps[group], (len(group), 1), order="C") <= lhs)
        region = regions[index]
        if plan["com_region"]["kind"] == "ellipsoid":
            # eq. 19: (r - c)^T Q (r - c) <= 1; eq. 22 for every α, with W^T W = Q^{-1}
            center, q_matrix = np.array(region["center"]), np.array(region["Q"])
            lower = np.linalg.cholesky(q_matrix)
            cons.append(cp.norm((r[knots] - np.tile(center, (len(knots), 1))) @ lower, axis=1) <= 1)
            w_matrix = np.linalg.cholesky(np.linalg.inv(q_matrix)).T
            for alpha in SIGNS:
                skew_a = np.array(
                    [[0, -alpha[2], alpha[1]], [alpha[2], 0, -alpha[0]], [-alpha[1], alpha[0], 0]]
                )
                lhs = (
                    s[knots]
                    - k_bound[knots] @ alpha
                    - m
                    * (
                        cp.hstack(
                            [
                                cp.reshape(
                                    rd[knots, 1] * center[2] - rd[knots, 2] * center[1],
                                    (len(knots), 1),
                                    order="C",
                                ),
                                cp.reshape(
                                    rd[knots, 2] * center[0] - rd[knots, 0] * center[2],
                                    (len(knots), 1),
                                    order="C",
                                ),
                                cp.reshape(
                                    rd[knots, 0] * center[1] - rd[knots, 1] * center[0],
                                    (len(knots), 1),
                                    order="C",
                                ),
                            ]
                        )
                        @ alpha
                    )
                )
                cons.append(cp.norm(m * rd[knots] @ (w_matrix @ skew_a).T, axis=1) <= lhs)
            continue
        a, b = np.array(region["A"]), np.array(region["b"])
        cons.append(r[knots] @ a.T <= np.tile(b, (len(knots), 1)))
        if linearization is not None:
            # k_G linearized at (r̄, ṙ̄): k_O - m (r̄ × ṙ + r × ṙ̄ - r̄ × ṙ̄), each α
            r_bar, rd_bar = (np.asarray(linearization[key], float)[knots] for key in ("r", "rd"))
            for alpha in SIGNS:
                lhs = (k_bound[knots] @ alpha
                       - m * cp.sum(cp.multiply(rd[knots], np.cross(alpha, r_bar)), axis=1)
                       - m * cp.sum(cp.multiply(r[knots], np.cross(rd_bar, alpha)), axis=1)
                       + m * np.cross(r_bar, rd_bar) @ alpha)
                cons.append(lhs <= s[knots])
            continue
        for vertex in np.array(region["vertices"]):
            # α.(k - m v × rd) = k.α - m rd.(α × v)
            bound = k_bound[knots] @ SIGNS.T - m * rd[knots] @ np.cross(SIGNS, vertex).T
            cons.append(bound <= cp.reshape(s[knots], (len(knots), 1), order="C"))
    w = plan["weights"]
    cost = (
        -w["margin"] * cp.sum(eps)
        + w["momentum"] * cp.sum(s)
        + w["com_acceleration"] * cp.sum_squares(rdd)
    )
    if plan.get("objective", "paper") == "robust":
        # the literal max-min form: -c_min N min_i ε_i (cvxpy's concave min), and the
        # regularization toward the centre of the stance soles at the recorded height
        centres = np.array([
            np.mean([np.mean(c["points"], axis=0) for c in data["contacts"]], axis=0)
            for data in plan["phases"]
        ])[phase]
        target = centres + np.array([0.0, 0.0, float(plan["com_target_height"])])
        # k̇_G linearized at the targets: k̇_O - m target × r̈
        cross = cp.hstack([
            cp.reshape(cp.multiply(target[:, a], rdd[:, b]) - cp.multiply(target[:, b], rdd[:, a]),
                       (n, 1), order="C")
            for a, b in ((1, 2), (2, 0), (0, 1))
        ])
        rate = kd - m * cross
        cost = (
            cost
            - w["worst_margin"] * n * cp.min(eps)
            + w["com_centering"] * cp.sum_squares(r[:, :2] - target[:, :2])
            + w["com_height"] * cp.sum_squares(r[:, 2] - target[:, 2])
            + w["com_jerk"] * cp.sum_squares(rdd[1:] - rdd[:-1])
            + w["momentum_rate_change"] * cp.sum_squares(rate[1:] - rate[:-1])
        )
    objective = cp.Minimize(cost)
    variables = {"r": r, "rd": rd, "rdd": rdd, "k_O": k, "k_O_dot": kd, "eps": eps, "s": s}
    return cp.Problem(objective, cons), variables


def solve_reference(plan: dict, solver: str = "CLARABEL") -> dict:
    """Build and solve the reference model; returns values, objective and times [s]."""
    start = time.perf_counter()
    problem, variables = build_reference(plan)
    built = time.perf_counter()
    problem.solve(solver=solver)
    done = time.perf_counter()
    return {
        "status": problem.status,
        "objective": problem.value,
        "values": {name: var.value for name, var in variables.items()},
        "build_time_s": built - start,
        "solve_time_s": done - built,
        "n_variables": sum(v.size for v in problem.variables()),
        "n_constraints": sum(c.size for c in problem.constraints),
    }
