"""Compiled kernels of :mod:`wholebody_cwc.knot_ipm` (numba, cached on disk after first use).

Each kernel works on per-knot dense blocks: ``H`` (N, b, b) holds the condensed Hessian of every
knot (lower triangles of its components), then their Cholesky factors; ``M`` (N, nL, nL) the
inverse of each knot's Hessian restricted to its link variables; ``Sd`` / ``C`` the Cholesky
factor of the block-tridiagonal Schur complement ``A H^-1 A^T + δ I`` on the equality multipliers
(one block of nE rows per link between consecutive knots).
"""

import numba as nb
import numpy as np

_JIT = {"cache": True, "fastmath": True, "error_model": "numpy", "nogil": True}


@nb.njit(**_JIT)
def _cholesky(H, s, e, floor, absolute):
    """In-place lower Cholesky of ``H[s:e, s:e]``.

    A pivot below ``max(floor * its diagonal entry, absolute)`` (rounding: the block is
    regularized by ``absolute``, so no exact pivot is smaller) is raised to it.
    """
    for j in range(s, e):
        diagonal = H[j, j]
        v = diagonal
        for k in range(s, j):
            v -= H[j, k] * H[j, k]
        lowest = max(floor * abs(diagonal), absolute)
        if not v > lowest:  # also catches NaN
            v = lowest
        d = np.sqrt(v)
        H[j, j] = d
        inverse = 1.0 / d
        for i in range(j + 1, e):
            w = H[i, j]
            for k in range(s, j):
                w -= H[i, k] * H[j, k]
            H[i, j] = w * inverse


@nb.njit(**_JIT)
def condense(H, p_knot, p_i, p_j, p_val, rho, d, comp_s, comp_n, ptr, VT, W, fixed_knot, fixed_idx):
    """``H[k] = P_k + ρ I + Σ_r d_r g_r g_r^T`` over the rows r of knot k, per component.

    ``VT`` (nc_max, rows) holds each row's coefficients on its component, rows grouped by
    component then knot (``ptr[c, k]`` .. ``ptr[c, k + 1]``), ``d`` in the same order.
    Fixed variables get an identity row and column.
    """
    N, b = H.shape[0], H.shape[1]
    for k in range(N):
        for i in range(b):
            for j in range(b):
                H[k, i, j] = 0.0
            H[k, i, i] = rho
    for t in range(p_knot.shape[0]):
        H[p_knot[t], p_i[t], p_j[t]] += p_val[t]
    for c in range(comp_s.shape[0]):
        a, nc = comp_s[c], comp_n[c]
        for k in range(N):
            p0 = ptr[c, k]
            R = ptr[c, k + 1] - p0
            for r in range(R):
                W[nc, r] = np.sqrt(d[p0 + r])
            for i in range(nc):
                for r in range(R):
                    W[i, r] = VT[i, p0 + r] * W[nc, r]
            for i in range(nc):
                for j in range(i + 1):
                    v = 0.0
                    for r in range(R):
                        v += W[i, r] * W[j, r]
                    H[k, a + i, a + j] += v
    for f in range(fixed_knot.shape[0]):
        k, i = fixed_knot[f], fixed_idx[f]
        for j in range(b):
            H[k, i, j] = 0.0
            H[k, j, i] = 0.0
        H[k, i, i] = 1.0


@nb.njit(**_JIT)
def factor_knots(H, comp_s, comp_m, comp_e, comp_l, M, rho, floor):
    """Cholesky of every component of every knot; ``M[k] = (H_k^-1)_LL`` on the link variables.

    Returns ``ρ max_k max_i M[k, i, i]``: at most 1 in exact arithmetic (``H >= ρ I``).
    """
    N = H.shape[0]
    nL = M.shape[1]
    X = np.zeros((nL, nL))
    largest = 0.0
    for k in range(N):
        Hk = H[k]
        Mk = M[k]
        for i in range(nL):
            for j in range(nL):
                Mk[i, j] = 0.0
        for c in range(comp_s.shape[0]):
            s, m, e, lo = comp_s[c], comp_m[c], comp_e[c], comp_l[c]
            _cholesky(Hk, s, e, floor, rho)
            nl = e - m
            # X = L_LL^-1 (lower, row by row), then (H^-1)_LL = X^T X
            for i in range(nl):
                pivot = 1.0 / Hk[m + i, m + i]
                for j in range(i):
                    v = 0.0
                    for t in range(j, i):
                        v -= Hk[m + i, m + t] * X[t, j]
                    X[i, j] = v * pivot
                X[i, i] = pivot
            for i in range(nl):
                for j in range(i + 1):
                    v = 0.0
                    for t in range(i, nl):
                        v += X[t, i] * X[t, j]
                    Mk[lo + i, lo + j] = v
                    Mk[lo + j, lo + i] = v
                largest = max(largest, Mk[lo + i, lo + i])
    return rho * largest


@nb.njit(**_JIT)
def schur_blocks(M, Em_idx, Em_val, Ep_idx, Ep_val, delta, pad, Sd, C):
    """Blocks of ``T = A H^-1 A^T + δ I``: diagonal ``Sd[l]`` (lower), ``C[l] = T[l, l-1]``.

    ``T[l, l] = E-_l M_l E-_l^T + E+_l M_{l+1} E+_l^T`` and ``T[l+1, l] = E-_{l+1} M_{l+1} E+_l^T``
    with every row of E holding ``n_terms`` (index, value) pairs on the link variables.
    """
    n_links, nE, n_terms = Em_idx.shape
    for link in range(n_links):
        Ml, Mn = M[link], M[link + 1]
        mi, mv = Em_idx[link], Em_val[link]
        pi, pv = Ep_idx[link], Ep_val[link]
        S = Sd[link]
        for i in range(nE):
            for j in range(i + 1):
                v = 0.0
                for a in range(n_terms):
                    rm = Ml[mi[i, a]]
                    rp = Mn[pi[i, a]]
                    va, vb = mv[i, a], pv[i, a]
                    for q in range(n_terms):
                        v += va * mv[j, q] * rm[mi[j, q]] + vb * pv[j, q] * rp[pi[j, q]]
                S[i, j] = v
            S[i, i] += delta
        for i in range(nE):
            if pad[link, i]:
                for j in range(nE):
                    S[i, j] = 0.0
                    S[j, i] = 0.0
                S[i, i] = 1.0
        if link + 1 < n_links:  # T[l+1, l] = E-_{l+1} M_{l+1} E+_l^T
            ni, nv = Em_idx[link + 1], Em_val[link + 1]
            B = C[link + 1]
            for i in range(nE):
                for j in range(nE):
                    v = 0.0
                    if not (pad[link + 1, i] or pad[link, j]):
                        for a in range(n_terms):
                            rn = Mn[ni[i, a]]
                            va = nv[i, a]
                            for q in range(n_terms):
                                v += va * pv[j, q] * rn[pi[j, q]]
                    B[i, j] = v


@nb.njit(**_JIT)
def block_tridiagonal_cholesky(Sd, C, delta, floor):
    """In place: ``Sd[l] <- L_l``, ``C[l] <- T[l, l-1] L_{l-1}^-T``; False if not finite."""
    n_links, nE = Sd.shape[0], Sd.shape[1]
    for link in range(n_links):
        S, B = Sd[link], C[link]
        if link > 0:
            P = Sd[link - 1]
            for i in range(nE):
                for j in range(nE):
                    v = B[i, j]
                    for t in range(j):
                        v -= B[i, t] * P[j, t]
                    B[i, j] = v / P[j, j]
            for i in range(nE):
                for j in range(i + 1):
                    v = 0.0
                    for t in range(nE):
                        v += B[i, t] * B[j, t]
                    S[i, j] -= v
        _cholesky(S, 0, nE, floor, delta)
        if not np.isfinite(S[nE - 1, nE - 1]):
            return False
    return True


@nb.njit(**_JIT)
def factor(H, comp_s, comp_m, comp_e, comp_l, M, Em_idx, Em_val, Ep_idx, Ep_val, rho, delta, pad,
           Sd, C, floor):
    """Factor every knot's Hessian, form ``M = (H^-1)_LL`` and factor the Schur complement.

    Returns ``ρ max|M|`` (at most 1 in exact arithmetic: ``H >= ρ I``) or ``inf`` when the Schur
    factor is not finite: larger values flag rounding trouble (then refactor with a larger ρ).
    """
    largest = factor_knots(H, comp_s, comp_m, comp_e, comp_l, M, rho, floor)
    schur_blocks(M, Em_idx, Em_val, Ep_idx, Ep_val, delta, pad, Sd, C)
    if not block_tridiagonal_cholesky(Sd, C, delta, floor):
        return np.inf
    return largest


@nb.njit(**_JIT)
def _block_solve(H, comp_s, comp_e, v):
    """``v <- H^-1 v`` for every knot (components are independent; rows of L read contiguously)."""
    for k in range(H.shape[0]):
        L = H[k]
        x = v[k]
        for c in range(comp_s.shape[0]):
            s, e = comp_s[c], comp_e[c]
            for i in range(s, e):
                w = x[i]
                for t in range(s, i):
                    w -= L[i, t] * x[t]
                x[i] = w / L[i, i]
            for i in range(e - 1, s - 1, -1):
                x[i] /= L[i, i]
                w = x[i]
                for t in range(s, i):
                    x[t] -= L[i, t] * w


@nb.njit(**_JIT)
def _block_solve_from(H, comp_s, comp_m, comp_e, v):
    """As :func:`_block_solve` for a right-hand side that is zero before ``comp_m`` (non-link)."""
    for k in range(H.shape[0]):
        L = H[k]
        x = v[k]
        for c in range(comp_s.shape[0]):
            s, m, e = comp_s[c], comp_m[c], comp_e[c]
            for i in range(m, e):
                w = x[i]
                for t in range(m, i):
                    w -= L[i, t] * x[t]
                x[i] = w / L[i, i]
            for i in range(e - 1, s - 1, -1):
                x[i] /= L[i, i]
                w = x[i]
                for t in range(s, i):
                    x[t] -= L[i, t] * w


@nb.njit(**_JIT)
def step_length(s, ds, z, dz):
    """Largest step in (0, 1] keeping ``s + step ds >= 0`` and ``z + step dz >= 0``."""
    step = 1.0
    for i in range(s.shape[0]):
        if ds[i] < 0.0:
            step = min(step, -s[i] / ds[i])
        if dz[i] < 0.0:
            step = min(step, -z[i] / dz[i])
    return step


@nb.njit(**_JIT)
def kkt_solve(H, comp_s, comp_m, comp_e, link_pos, Em_idx, Em_val, Ep_idx, Ep_val, Sd, C, rx, ry,
              dx, dy):
    """Solve ``[H A^T; A -δI] [dx; dy] = [rx; ry]`` with the factors of :func:`factor`."""
    N, b = H.shape[0], H.shape[1]
    n_links, nE, n_terms = Em_idx.shape
    v = rx.copy()
    _block_solve(H, comp_s, comp_e, v)
    t = np.empty((n_links, nE))
    for link in range(n_links):
        for i in range(nE):
            w = -ry[link, i]
            for a in range(n_terms):
                w += Em_val[link, i, a] * v[link, link_pos[Em_idx[link, i, a]]]
                w += Ep_val[link, i, a] * v[link + 1, link_pos[Ep_idx[link, i, a]]]
            t[link, i] = w
    for link in range(n_links):
        for i in range(nE):
            w = t[link, i]
            if link > 0:
                for j in range(nE):
                    w -= C[link, i, j] * t[link - 1, j]
            for j in range(i):
                w -= Sd[link, i, j] * t[link, j]
            t[link, i] = w / Sd[link, i, i]
    for link in range(n_links - 1, -1, -1):
        for i in range(nE - 1, -1, -1):
            w = t[link, i]
            if link + 1 < n_links:
                for j in range(nE):
                    w -= C[link + 1, j, i] * dy[link + 1, j]
            for j in range(i + 1, nE):
                w -= Sd[link, j, i] * dy[link, j]
            dy[link, i] = w / Sd[link, i, i]
    # dx = H^-1 rx - H^-1 A^T dy; A^T dy lives on the link variables only
    for k in range(N):
        for i in range(b):
            dx[k, i] = 0.0
    for link in range(n_links):
        for i in range(nE):
            y = dy[link, i]
            for a in range(n_terms):
                dx[link, link_pos[Em_idx[link, i, a]]] -= Em_val[link, i, a] * y
                dx[link + 1, link_pos[Ep_idx[link, i, a]]] -= Ep_val[link, i, a] * y
    _block_solve_from(H, comp_s, comp_m, comp_e, dx)
    for k in range(N):
        for i in range(b):
            dx[k, i] += v[k, i]


# ---------------------------------------------------------------------------- structure (setup)
@nb.njit(**_JIT)
def row_structure(indptr, indices, data, n_rows, bound_cols, b):
    """Per row of ``[G; bound rows]`` (G in CSC): knot, max |coefficient|, local-column bitmask.

    Bound row t (``n_rows + t``) has one entry on column ``bound_cols[t]``. Returns
    ``(knot, largest, mask, ok)``; ``ok`` is False when a row touches two knots.
    """
    m = n_rows + bound_cols.shape[0]
    knot = np.full(m, -1, dtype=np.int64)
    largest = np.zeros(m)
    mask = np.zeros(m, dtype=np.int64)
    ok = True
    for j in range(indptr.shape[0] - 1):
        k = j // b
        bit = np.int64(1) << np.int64(j % b)
        for p in range(indptr[j], indptr[j + 1]):
            v = data[p]
            if v == 0.0:
                continue
            r = indices[p]
            if knot[r] < 0:
                knot[r] = k
            elif knot[r] != k:
                ok = False
            largest[r] = max(largest[r], abs(v))
            mask[r] |= bit
    for t in range(bound_cols.shape[0]):
        j = bound_cols[t]
        knot[n_rows + t] = j // b
        largest[n_rows + t] = 1.0
        mask[n_rows + t] = np.int64(1) << np.int64(j % b)
    return knot, largest, mask, ok


@nb.njit(**_JIT)
def row_layout(indptr, indices, data, n_rows, bound_cols, bound_vals, b, knot, largest,
               position, component, comp_s, n_components, nc_max):
    """Rows sorted by (component, knot), scaled to unit max-norm, coefficients column-major.

    Returns ``(ptr (n_components, N + 1), order (sorted slot -> row), VT (nc_max, rows))``.
    """
    m = knot.shape[0]
    N = (indptr.shape[0] - 1) // b
    comp = np.full(m, -1, dtype=np.int64)
    for j in range(indptr.shape[0] - 1):
        c = component[position[j % b]]
        for p in range(indptr[j], indptr[j + 1]):
            if data[p] != 0.0:
                comp[indices[p]] = c
    for t in range(bound_cols.shape[0]):
        comp[n_rows + t] = component[position[bound_cols[t] % b]]
    counts = np.zeros(n_components * N + 1, dtype=np.int64)
    for r in range(m):
        counts[comp[r] * N + knot[r] + 1] += 1
    for g in range(n_components * N):
        counts[g + 1] += counts[g]
    ptr = np.empty((n_components, N + 1), dtype=np.int64)
    for c in range(n_components):
        for k in range(N + 1):
            ptr[c, k] = counts[c * N + k]
    fill = counts[:-1].copy()
    slot = np.empty(m, dtype=np.int64)
    order = np.empty(m, dtype=np.int64)
    for r in range(m):
        g = comp[r] * N + knot[r]
        slot[r] = fill[g]
        order[fill[g]] = r
        fill[g] += 1
    VT = np.zeros((nc_max, m))
    for j in range(indptr.shape[0] - 1):
        i = position[j % b]
        for p in range(indptr[j], indptr[j + 1]):
            r = indices[p]
            if data[p] != 0.0:
                VT[i - comp_s[comp[r]], slot[r]] = data[p] / largest[r]
    for t in range(bound_cols.shape[0]):
        r = n_rows + t
        i = position[bound_cols[t] % b]
        VT[i - comp_s[comp[r]], slot[r]] = bound_vals[t]
    return ptr, order, VT


@nb.njit(**_JIT)
def csr_from_layout(VT, ptr, comp_s, comp_n, b):
    """G in CSR (rows in layout order, columns in the permuted order), zeros dropped."""
    m = VT.shape[1]
    N = ptr.shape[1] - 1
    indptr = np.zeros(m + 1, dtype=np.int64)
    for c in range(comp_s.shape[0]):
        for k in range(N):
            for p in range(ptr[c, k], ptr[c, k + 1]):
                for i in range(comp_n[c]):
                    if VT[i, p] != 0.0:
                        indptr[p + 1] += 1
    for p in range(m):
        indptr[p + 1] += indptr[p]
    indices = np.empty(indptr[m], dtype=np.int64)
    data = np.empty(indptr[m])
    for c in range(comp_s.shape[0]):
        for k in range(N):
            for p in range(ptr[c, k], ptr[c, k + 1]):
                q = indptr[p]
                for i in range(comp_n[c]):
                    if VT[i, p] != 0.0:
                        indices[q] = k * b + comp_s[c] + i
                        data[q] = VT[i, p]
                        q += 1
    return indptr, indices, data
