"""Contact forces of a centroidal wrench, and the ZMP of flat stances.

The force program of :mod:`wholebody_cwc.planning.evaluation` (all knots at once, Clarabel).
Forces [N], torques [N m], lengths [m]; weights in units of the robot's weight m|g|.
"""

from __future__ import annotations

import time

import numpy as np

from ..exceptions import SolverError

#: Objective weights of the force program (see :mod:`wholebody_cwc.planning.evaluation`).
#: L1 weights of the wrench residual (f_x, f_y, f_z per m|g|; τ_x, τ_y, τ_z about world axes
#: per m|g| x 1 m).
RESIDUAL_WEIGHTS = (100.0, 100.0, 100.0, 1.0, 1.0, 1000.0)
FRICTION_PENALTY = 10.0
FORCE_REGULARIZATION = 1e-5
FRICTION_ECONOMY = 1e-3
ECONOMY_OFFSET = 1e-3


# ---------------------------------------------------------------------- force program
def _point_data(phases):
    """Per phase: points (P,3), normals, tangents x/y, mu (P,), contact index (P,)."""
    out = []
    for ph in phases:
        pts, nrm, tx, ty, mu, idx = [], [], [], [], [], []
        for c_index, contact in enumerate(ph.contacts):
            m = len(contact.vertices)
            pts.append(contact.points)
            nrm.append(np.repeat(contact.rotation[None, :, 2], m, 0))
            tx.append(np.repeat(contact.rotation[None, :, 0], m, 0))
            ty.append(np.repeat(contact.rotation[None, :, 1], m, 0))
            mu.append(np.full(m, contact.mu))
            idx.append(np.full(m, c_index))
        out.append(tuple(np.concatenate(a) for a in (pts, nrm, tx, ty, mu, idx)))
    return out


def solve_forces(wrench, phase, phases, centres, weight, friction, n_edges, pyramid):
    """Point contact forces of every knot from one block-diagonal conic program (Clarabel).

    The program is the one in :mod:`wholebody_cwc.planning.evaluation`'s docstring; wrenches
    [N, N m] about the world origin, ``weight`` = m|g| [N].
    """
    import clarabel
    import scipy.sparse as sp

    n = len(phase)
    data = _point_data(phases)
    counts = np.array([len(d[0]) for d in data])[phase]  # points per knot
    total = int(counts.sum())
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    knot_of_point = np.repeat(np.arange(n), counts)
    local = np.arange(total) - first[knot_of_point]
    fields = [np.concatenate([d[a] for d in data]) for a in range(6)]
    offsets = np.concatenate([[0], np.cumsum([len(d[0]) for d in data])])
    gidx = offsets[phase[knot_of_point]] + local
    pts, nrm, tx, ty, mu, cidx = (f[gidx] for f in fields)
    centre = centres[phase]  # reference point c of every knot
    lever = pts - centre[knot_of_point]

    # one (knot, contact) pair per foot on the ground at a knot
    contacts_per_knot = np.array([len(p.contacts) for p in phases])[phase]
    pair_first = np.concatenate([[0], np.cumsum(contacts_per_knot)[:-1]])
    pair_of_point = pair_first[knot_of_point] + cidx
    n_pairs = int(contacts_per_knot.sum())

    n_f, n_sigma = 3 * total, total
    col_f = 3 * np.arange(total)[:, None] + np.arange(3)  # (P, 3)
    col_sigma = n_f + np.arange(total)
    col_u = n_f + n_sigma + np.arange(n_pairs)
    # wrench residual e = e_plus - e_minus (L1 penalty), 12 variables a knot
    col_plus = n_f + n_sigma + n_pairs + 12 * np.arange(n)[:, None] + np.arange(6)  # (N, 6)
    col_minus = col_plus + 6
    n_var = n_f + n_sigma + n_pairs + 12 * n

    # equality: Σ f - e_f = f/W, Σ (p - c) × f - e_τ = τ_c/W
    rows, cols, vals = [], [], []
    eq_row = 6 * knot_of_point[:, None] + np.arange(3)
    rows.append(eq_row.ravel())
    cols.append(col_f.ravel())
    vals.append(np.ones(3 * total))
    skew = np.zeros((total, 3, 3))
    skew[:, 0, 1], skew[:, 0, 2] = -lever[:, 2], lever[:, 1]
    skew[:, 1, 0], skew[:, 1, 2] = lever[:, 2], -lever[:, 0]
    skew[:, 2, 0], skew[:, 2, 1] = -lever[:, 1], lever[:, 0]
    rows.append(np.repeat(6 * knot_of_point[:, None] + 3 + np.arange(3), 3, axis=1).ravel())
    cols.append(np.tile(col_f, (1, 3)).ravel())
    vals.append(skew.reshape(total, 9).ravel())
    rows.extend([np.arange(6 * n), np.arange(6 * n)])
    cols.extend([col_plus.ravel(), col_minus.ravel()])
    vals.extend([-np.ones(6 * n), np.ones(6 * n)])
    n_eq = 6 * n
    torque_c = wrench[:, 3:] - np.cross(centre, wrench[:, :3])
    b_eq = (np.hstack([wrench[:, :3], torque_c]) / weight).ravel()

    # nonnegative rows: e_plus, e_minus >= 0, σ >= 0, n.f >= 0, then (pyramid)
    # μ' n.f - d.f_t + σ >= 0
    row = n_eq
    rows.append(row + np.arange(12 * n))
    cols.append(np.hstack([col_plus, col_minus]).ravel())
    vals.append(-np.ones(12 * n))
    row += 12 * n
    rows.append(row + np.arange(total))
    cols.append(col_sigma)
    vals.append(-np.ones(total))
    row += total
    rows.append(np.repeat(row + np.arange(total), 3))
    cols.append(col_f.ravel())
    vals.append(-nrm.ravel())
    row += total
    cones = []
    if friction == "pyramid":
        radius = mu * (np.cos(np.pi / n_edges) if pyramid == "inner" else 1.0)
        for j in range(int(n_edges)):
            phi = 2.0 * np.pi * (j + 1) / n_edges
            direction = np.cos(phi) * tx + np.sin(phi) * ty
            coefficient = -(radius[:, None] * nrm - direction)
            rows.append(np.repeat(row + np.arange(total), 3))
            cols.append(col_f.ravel())
            vals.append(coefficient.ravel())
            rows.append(row + np.arange(total))
            cols.append(col_sigma)
            vals.append(-np.ones(total))
            row += total
        cones.append(clarabel.NonnegativeConeT(row - n_eq))
    else:
        cones.append(clarabel.NonnegativeConeT(row - n_eq))
        # SOC rows per point: (μ n.f + σ, t_x.f, t_y.f)
        base = row + 3 * np.arange(total)
        rows.append(np.repeat(base, 3))
        cols.append(col_f.ravel())
        vals.append(-(mu[:, None] * nrm).ravel())
        rows.append(base)
        cols.append(col_sigma)
        vals.append(-np.ones(total))
        rows.append(np.repeat(base + 1, 3))
        cols.append(col_f.ravel())
        vals.append(-tx.ravel())
        rows.append(np.repeat(base + 2, 3))
        cols.append(col_f.ravel())
        vals.append(-ty.ravel())
        row += 3 * total
        cones.extend([clarabel.SecondOrderConeT(3)] * total)
    # friction economy, per foot: |F_t|^2 <= u (F_n + δ), i.e.
    # ||(2 F_t, F_n + δ - u)|| <= F_n + δ + u, with F = Σ_{j in the foot} f_j
    economy = row + 4 * np.arange(n_pairs)
    base = economy[pair_of_point]
    for offset, f_coefficient in ((0, -nrm), (1, -2.0 * tx), (2, -2.0 * ty), (3, -nrm)):
        rows.append(np.repeat(base + offset, 3))
        cols.append(col_f.ravel())
        vals.append(f_coefficient.ravel())
    rows.extend([economy, economy + 3])
    cols.extend([col_u, col_u])
    vals.extend([-np.ones(n_pairs), np.ones(n_pairs)])
    row += 4 * n_pairs
    cones.extend([clarabel.SecondOrderConeT(4)] * n_pairs)
    a_matrix = sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), (row, n_var)
    )
    b = np.zeros(row)
    b[:n_eq] = b_eq
    b[economy] = b[economy + 3] = ECONOMY_OFFSET
    p_diag = np.concatenate(
        [
            np.full(n_f, FORCE_REGULARIZATION),
            np.zeros(n_sigma + n_pairs + 12 * n),
        ]
    )
    q = np.zeros(n_var)
    q[col_sigma] = FRICTION_PENALTY
    q[col_u] = FRICTION_ECONOMY
    q[col_plus] = q[col_minus] = np.array(RESIDUAL_WEIGHTS)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-9
    settings.tol_feas = 1e-9
    settings.max_iter = 200
    start = time.perf_counter()
    solver = clarabel.DefaultSolver(
        sp.diags(p_diag, format="csc"),
        q,
        a_matrix,
        b,
        [clarabel.ZeroConeT(n_eq), *cones],
        settings,
    )
    solution = solver.solve()
    solve_time = time.perf_counter() - start
    status = str(solution.status)
    if "Solved" not in status:
        raise SolverError(
            f"the contact-force program (Clarabel) did not solve: status {status} after "
            f"{solution.iterations} iterations."
        )
    x = np.asarray(solution.x)
    f = x[:n_f].reshape(total, 3) * weight
    e = (x[col_plus] - x[col_minus]) * weight

    f_n = np.einsum("pi,pi->p", f, nrm)
    f_t = np.stack([np.einsum("pi,pi->p", f, tx), np.einsum("pi,pi->p", f, ty)], 1)
    tangential = np.linalg.norm(f_t, axis=1)
    if friction == "pyramid":
        radius = mu * (np.cos(np.pi / n_edges) if pyramid == "inner" else 1.0)
        phis = 2.0 * np.pi * (np.arange(n_edges) + 1) / n_edges
        support = f_t @ np.stack([np.cos(phis), np.sin(phis)])  # (P, n_e)
        excess = np.maximum(0.0, support.max(axis=1) - radius * f_n)
    else:
        excess = np.maximum(0.0, tangential - mu * f_n)
    excess = np.maximum(excess, np.maximum(0.0, -f_n))

    width = int(counts.max())

    def pad(values: np.ndarray, fill) -> np.ndarray:
        out = np.full((n, width) + values.shape[1:], fill, dtype=values.dtype)
        out[knot_of_point, local] = values
        return out

    n_contacts = max(len(p.contacts) for p in phases)
    contact_forces = np.full((n, n_contacts, 3), np.nan)
    for c in range(n_contacts):
        mask = cidx == c
        sums = np.zeros((n, 3))
        np.add.at(sums, knot_of_point[mask], f[mask])
        has = np.array([len(phases[k].contacts) > c for k in phase])
        contact_forces[has, c] = sums[has]
    points = (
        pad(f, np.nan),
        pad(pts, np.nan),
        pad(cidx.astype(int), -1),
        pad(mu, np.nan),
        pad(f_n, np.nan),
        pad(tangential, np.nan),
        pad(excess, np.nan),
    )
    return {
        "points": points,
        "contact_forces": contact_forces,
        "force_residual": np.linalg.norm(e[:, :3], axis=1),
        "torque_residual": np.linalg.norm(e[:, 3:], axis=1),
        "solver": {
            "name": "clarabel",
            "status": status,
            "iterations": int(solution.iterations),
            "solve_time_s": solve_time,
            "n_variables": int(n_var),
            "n_constraints": int(row),
        },
    }


# ---------------------------------------------------------------------- ZMP
def flat_zmp(wrench, phase, phases, coplanar_tolerance):
    """ZMP [m] of the knots with flat, coplanar stances (NaN elsewhere), with its polygon check."""
    from scipy.spatial import ConvexHull

    n = len(phase)
    zmp = np.full((n, 3), np.nan)
    distance = np.full(n, np.nan)
    defined = np.zeros(n, bool)
    for k, ph in enumerate(phases):
        knots = np.flatnonzero(phase == k)
        if len(knots) == 0:
            continue
        normals = np.array([c.normal for c in ph.contacts])
        points = np.vstack([c.points for c in ph.contacts])
        if (
            np.max(np.linalg.norm(normals - [0, 0, 1], axis=1)) > 1e-6
            or np.ptp(points[:, 2]) > coplanar_tolerance
        ):
            continue
        defined[knots] = True
        z0 = float(points[:, 2].mean())
        f, tau = wrench[knots, :3], wrench[knots, 3:]
        fz = f[:, 2]
        ok = fz > 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            px = (z0 * f[:, 0] - tau[:, 1]) / fz
            py = (tau[:, 0] + z0 * f[:, 1]) / fz
        p = np.stack([px, py], 1)
        hull = ConvexHull(points[:, :2])
        eq = hull.equations  # n.x + o <= 0 inside, |n| = 1
        inside_distance = np.min(-(p @ eq[:, :2].T + eq[:, 2]), axis=1)
        vertices = points[hull.vertices, :2]
        a, b = vertices, np.roll(vertices, -1, axis=0)
        ab = b - a
        s = np.clip(
            np.einsum("kej,ej->ke", p[:, None, :] - a[None], ab) / np.einsum("ej,ej->e", ab, ab),
            0.0,
            1.0,
        )
        closest = a[None] + s[..., None] * ab[None]
        outside_distance = np.min(np.linalg.norm(p[:, None, :] - closest, axis=2), axis=1)
        signed = np.where(inside_distance >= 0, inside_distance, -outside_distance)
        zmp[knots[ok]] = np.column_stack([p[ok], np.full(ok.sum(), z0)])
        distance[knots[ok]] = signed[ok]
    inside = defined & (np.nan_to_num(distance, nan=-1.0) > 0.0)
    return {"defined": defined, "zmp": zmp, "distance": distance, "inside": inside}

