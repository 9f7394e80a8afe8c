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
def condense(H, p_knot, p_i, p_j, p_val, rho, d, comp_s, comp_n, ptr, rows, VT, W, fixed_knot,
             fixed_idx):
    """``H[k] = P_k + ρ I + Σ_r d_r g_r g_r^T`` over the rows r of knot k, per component.

    ``VT`` (nc_max, rows) holds each row's coefficients on its component, rows grouped by
    component then knot (``ptr[c, k]`` .. ``ptr[c, k + 1]``); ``rows`` maps them to ``d``.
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
                W[nc, r] = np.sqrt(d[rows[p0 + r]])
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
def factor(H, comp_s, comp_m, comp_e, comp_l, M, Em_idx, Em_val, Ep_idx, Ep_val, rho, delta, pad,
           Sd, C, floor):
    """Factor every knot's Hessian, form ``M = (H^-1)_LL`` and factor the Schur complement.

    Returns ``ρ max|M|`` (at most 1 in exact arithmetic: ``H >= ρ I``) or ``inf`` when the Schur
    factor is not finite: larger values flag rounding trouble (then refactor with a larger ρ).
    """
    N = H.shape[0]
    nL = M.shape[1]
    n_links, nE, n_terms = Em_idx.shape
    X = np.zeros((nL, nL))
    for k in range(N):
        for i in range(nL):
            for j in range(nL):
                M[k, i, j] = 0.0
        for c in range(comp_s.shape[0]):
            s, m, e, lo = comp_s[c], comp_m[c], comp_e[c], comp_l[c]
            _cholesky(H[k], s, e, floor, rho)
            nl = e - m
            # X = L_LL^-1 (lower), then (H^-1)_LL = X^T X
            for j in range(nl):
                X[j, j] = 1.0 / H[k, m + j, m + j]
                for i in range(j + 1, nl):
                    v = 0.0
                    for t in range(j, i):
                        v -= H[k, m + i, m + t] * X[t, j]
                    X[i, j] = v / H[k, m + i, m + i]
            for i in range(nl):
                for j in range(i + 1):
                    v = 0.0
                    for t in range(i, nl):
                        v += X[t, i] * X[t, j]
                    M[k, lo + i, lo + j] = v
                    M[k, lo + j, lo + i] = v
    for link in range(n_links):
        for i in range(nE):
            for j in range(i + 1):
                v = 0.0
                for a in range(n_terms):
                    ia, va = Em_idx[link, i, a], Em_val[link, i, a]
                    ib, vb = Ep_idx[link, i, a], Ep_val[link, i, a]
                    for q in range(n_terms):
                        v += va * Em_val[link, j, q] * M[link, ia, Em_idx[link, j, q]]
                        v += vb * Ep_val[link, j, q] * M[link + 1, ib, Ep_idx[link, j, q]]
                Sd[link, i, j] = v
            Sd[link, i, i] += delta
        for i in range(nE):
            if pad[link, i]:
                for j in range(nE):
                    Sd[link, i, j] = 0.0
                    Sd[link, j, i] = 0.0
                Sd[link, i, i] = 1.0
        if link + 1 < n_links:  # T[link+1, link] = Em_{link+1} M_{link+1} Ep_l^T
            for i in range(nE):
                for j in range(nE):
                    v = 0.0
                    if not (pad[link + 1, i] or pad[link, j]):
                        for a in range(n_terms):
                            ia, va = Em_idx[link + 1, i, a], Em_val[link + 1, i, a]
                            for q in range(n_terms):
                                v += va * Ep_val[link, j, q] * M[link + 1, ia, Ep_idx[link, j, q]]
                    C[link + 1, i, j] = v
    # block-tridiagonal Cholesky: Sd[l] <- L_l, C[l] <- T[l, l-1] L_{l-1}^-T
    for link in range(n_links):
        if link > 0:
            for i in range(nE):
                for j in range(nE):
                    v = C[link, i, j]
                    for t in range(j):
                        v -= C[link, i, t] * Sd[link - 1, j, t]
                    C[link, i, j] = v / Sd[link - 1, j, j]
            for i in range(nE):
                for j in range(i + 1):
                    v = 0.0
                    for t in range(nE):
                        v += C[link, i, t] * C[link, j, t]
                    Sd[link, i, j] -= v
        _cholesky(Sd[link], 0, nE, floor, delta)
    largest = 0.0
    for k in range(N):
        for i in range(nL):
            largest = max(largest, M[k, i, i])
    for link in range(n_links):
        for i in range(nE):
            if not np.isfinite(Sd[link, i, i]):
                return np.inf
    return rho * largest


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
def kkt_solve(H, comp_s, comp_e, link_pos, Em_idx, Em_val, Ep_idx, Ep_val, Sd, C, rx, ry, dx, dy):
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
    for k in range(N):
        for i in range(b):
            dx[k, i] = rx[k, i]
    for link in range(n_links):
        for i in range(nE):
            y = dy[link, i]
            for a in range(n_terms):
                dx[link, link_pos[Em_idx[link, i, a]]] -= Em_val[link, i, a] * y
                dx[link + 1, link_pos[Ep_idx[link, i, a]]] -= Ep_val[link, i, a] * y
    _block_solve(H, comp_s, comp_e, dx)
