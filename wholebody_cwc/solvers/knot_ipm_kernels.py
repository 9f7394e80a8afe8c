"""Compiled kernels of :mod:`wholebody_cwc.solvers.knot_ipm` (numba, cached on disk after use).

Each kernel works on per-knot dense blocks, knot index last so that loops over a block's
entries vectorize across knots: ``H`` (b, b, N) holds the condensed Hessian of every knot (lower
triangles of its components), then their Cholesky factors; ``M`` (nL, nL, CHUNK + 1) the
inverse of each knot's Hessian restricted to its link variables, for one chunk of knots and the
knot before it (chunk-local: only that chunk's Schur blocks read it); ``Sd`` / ``C`` (links,
nE, nE) the Cholesky factor of the block-tridiagonal Schur complement ``A H^-1 A^T + δ I`` on
the equality multipliers (one block of nE rows per link between consecutive knots). The rows of G
come as *groups* of knots sharing one row template (:func:`templates`). Loops over a range of
knots that does not start at 0 use unsigned indices: with signed ones numba keeps a
negative-index test in every access and LLVM does not vectorize them.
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
def condense(H, p_knot, p_i, p_j, p_val, rho, d, comp_s, comp_n, groups, OG, pair_i, pair_j,
             work, fixed_knot, fixed_idx, k_lo, k_hi, g_lo, g_hi, p_lo, p_hi):
    """``H[:, :, k] = P_k + ρ I + Σ_r d_r g_r g_r^T`` for knots ``k_lo .. k_hi``, per component.

    ``H`` is (b, b, N), knot index last. Rows come in groups of knots with one template
    (:func:`templates`, groups ``g_lo .. g_hi`` lie in the knot range), so the sum is one
    matrix product a group: ``OG_g (pairs x R)`` (the template's products ``g_ri g_rj``) times
    ``d_g (R x nk)``. Cost entries ``p_lo .. p_hi`` are those of the range. Fixed variables get
    an identity row and column.
    """
    lo, hi = np.uint64(k_lo), np.uint64(k_hi)  # unsigned: no wraparound, so loops vectorize
    for c in range(comp_s.shape[0]):  # only the components' lower triangles are ever read
        for i in range(comp_s[c], comp_s[c] + comp_n[c]):
            for j in range(comp_s[c], i):
                for k in range(lo, hi):
                    H[i, j, k] = 0.0
            for k in range(lo, hi):
                H[i, i, k] = rho
    for t in range(p_lo, p_hi):
        H[p_i[t], p_j[t], p_knot[t]] += p_val[t]
    for g in range(g_lo, g_hi):
        c, k0, nk, R, row0, _, o0, q0, nq = groups[g]
        if nq == 0:
            continue
        a = comp_s[c]
        T = work[: nq * nk].reshape(nq, nk)
        np.dot(OG[o0 : o0 + nq * R].reshape(nq, R), d[row0 : row0 + R * nk].reshape(R, nk), T)
        for q in range(nq):
            i, j = a + pair_i[q0 + q], a + pair_j[q0 + q]
            for k in range(nk):
                H[i, j, k0 + k] += T[q, k]
    for f in range(fixed_knot.shape[0]):
        k, i = fixed_knot[f], fixed_idx[f]
        if k < k_lo or k >= k_hi:
            continue
        for c in range(comp_s.shape[0]):
            if comp_s[c] <= i < comp_s[c] + comp_n[c]:
                for j in range(comp_s[c], comp_s[c] + comp_n[c]):
                    H[i, j, k] = 0.0
                    H[j, i, k] = 0.0
        H[i, i, k] = 1.0


@nb.njit(**_JIT)
def templates(ptr, W, comp_n, chunk):
    """Group consecutive knots whose rows of a component are identical (bit for bit).

    ``ptr`` and ``W`` are :func:`row_layout`'s (rows sorted by component, then knot): in the
    CWC program the knots of a contact phase share their rows. Groups end at multiples of
    ``chunk`` (the factorization's unit). Returns ``(groups, V, OG,
    pair_i, pair_j, new_slot)``. ``groups[g] = (component, k0, nk, R, row0, v0, o0, q0, nq)``:
    knots ``k0 .. k0 + nk`` share the ``R x nc`` template ``V[v0 : v0 + R nc]`` (row-major);
    row r of knot k moves to ``new_slot = row0 + r nk + (k - k0)`` (a group's rows are a
    matrix, knots contiguous); ``OG[o0 : o0 + nq R]`` (``nq x R``) holds ``V_ri V_rj`` for the
    group's ``nq`` non-zero pairs ``i >= j`` (``pair_i``, ``pair_j`` from ``q0``).
    """
    n_components, N = ptr.shape[0], ptr.shape[1] - 1
    first = np.zeros((n_components, N), dtype=np.bool_)
    n_groups = 0
    n_values = 0
    for c in range(n_components):
        nc = comp_n[c]
        k0 = 0
        for k in range(N):
            R = ptr[c, k + 1] - ptr[c, k]
            same = k % chunk != 0 and R == ptr[c, k0 + 1] - ptr[c, k0]
            if same:
                p, q = ptr[c, k0], ptr[c, k]
                for r in range(R):
                    for i in range(nc):
                        if W[p + r, i] != W[q + r, i]:
                            same = False
                            break
                    if not same:
                        break
            if not same:
                first[c, k] = True
                k0 = k
                n_groups += 1
                n_values += R * nc
    groups = np.zeros((n_groups, 9), dtype=np.int64)
    V = np.empty(n_values)
    g = -1
    v0 = 0
    n_pairs = 0
    for c in range(n_components):
        nc = comp_n[c]
        for k in range(N):
            if first[c, k]:
                g += 1
                R = ptr[c, k + 1] - ptr[c, k]
                groups[g, 0], groups[g, 1], groups[g, 3] = c, k, R
                groups[g, 4], groups[g, 5] = ptr[c, k], v0
                for r in range(R):
                    for i in range(nc):
                        V[v0 + r * nc + i] = W[ptr[c, k] + r, i]
                nq = 0
                for i in range(nc):
                    for j in range(i + 1):
                        for r in range(R):
                            if V[v0 + r * nc + i] * V[v0 + r * nc + j] != 0.0:
                                nq += 1
                                break
                groups[g, 7], groups[g, 8] = n_pairs, nq
                n_pairs += nq
                v0 += R * nc
            groups[g, 2] += 1
    pair_i = np.empty(n_pairs, dtype=np.int64)
    pair_j = np.empty(n_pairs, dtype=np.int64)
    o_size = 0
    for g in range(n_groups):
        groups[g, 6] = o_size
        o_size += groups[g, 8] * groups[g, 3]
    OG = np.empty(o_size)
    new_slot = np.empty(W.shape[0], dtype=np.int64)
    for g in range(n_groups):
        c, k0, nk, R, row0, v0, o0, q0, _ = groups[g]
        nc = comp_n[c]
        q = q0
        for i in range(nc):
            for j in range(i + 1):
                used = False
                for r in range(R):
                    if V[v0 + r * nc + i] * V[v0 + r * nc + j] != 0.0:
                        used = True
                        break
                if used:
                    pair_i[q], pair_j[q] = i, j
                    for r in range(R):
                        OG[o0 + (q - q0) * R + r] = V[v0 + r * nc + i] * V[v0 + r * nc + j]
                    q += 1
        for k in range(k0, k0 + nk):
            for r in range(R):
                new_slot[ptr[c, k] + r] = row0 + r * nk + (k - k0)
    return groups, V, OG, pair_i, pair_j, new_slot


@nb.njit(**_JIT)
def group_product(groups, V, comp_s, comp_n, x, work, out):
    """``out = G x`` from the templates, one matrix product a group (``x`` is (N, b))."""
    for g in range(groups.shape[0]):
        c, k0, nk, R, row0, v0 = groups[g, :6]
        a, nc = comp_s[c], comp_n[c]
        X = work[: nc * nk].reshape(nc, nk)
        for i in range(nc):
            for k in range(nk):
                X[i, k] = x[k0 + k, a + i]
        np.dot(V[v0 : v0 + R * nc].reshape(R, nc), X, out[row0 : row0 + R * nk].reshape(R, nk))


@nb.njit(**_JIT)
def group_product_t(groups, V, comp_s, comp_n, mode, z, y, sigma_mu, correction, work, work2,
                    out):
    """``out = G^T e`` from the templates (``out`` is (N, b), knot-major), one pass over the rows.

    ``mode`` 0: ``e = z``; 1: ``e = z + y`` (without forming it); 2: Mehrotra's corrector
    ``e = (σμ - ds dz) / scaled`` with ``z = ds dz``, ``y = scaled``, and ``correction += e``.
    ``e`` lives only in the per-group workspace.
    """
    out[:] = 0.0
    for g in range(groups.shape[0]):
        c, k0, nk, R, row0, v0 = groups[g, :6]
        a, nc = comp_s[c], comp_n[c]
        for q in range(R * nk):
            r = row0 + q
            if mode == 0:
                work[q] = z[r]
            elif mode == 1:
                work[q] = z[r] + y[r]
            else:
                e = (sigma_mu - z[r]) / y[r]
                correction[r] += e
                work[q] = e
        T = work2[: nk * nc].reshape(nk, nc)
        np.dot(work[: R * nk].reshape(R, nk).T, V[v0 : v0 + R * nc].reshape(R, nc), T)
        for k in range(nk):
            for i in range(nc):
                out[k0 + k, a + i] += T[k, i]


@nb.njit(**_JIT)
def factor_knots(H, comp_s, comp_m, comp_e, comp_l, M, rho, floor, k_lo, k_hi):
    """Cholesky of knots ``k_lo .. k_hi``' components (in place, vectorized over knots).

    ``M[:, :, k + 1 - k_lo] = (H^-1)_LL`` is the inverse of knot k's Hessian restricted to its
    link variables (``M`` is chunk-local: slot 0 holds the knot before the chunk); its entries
    between components are zero (set once, never written).
    A pivot below ``max(floor * its diagonal entry, ρ)`` (rounding: the blocks are regularized by
    ρ, so no exact pivot is smaller) is raised to it. Returns ``ρ max M_ii``: at most 1 in exact
    arithmetic (``H >= ρ I``), larger when rounding spoiled the factors.
    """
    k_lo, k_hi = np.uint64(k_lo), np.uint64(k_hi)  # unsigned: no wraparound, so loops vectorize
    one = np.uint64(1)
    inverse = np.empty(k_hi)
    acc = np.empty(k_hi)
    largest = 0.0
    for c in range(comp_s.shape[0]):
        s, m, e, lo = comp_s[c], comp_m[c], comp_e[c], comp_l[c]
        for j in range(s, e):
            for k in range(k_lo, k_hi):
                acc[k] = H[j, j, k]
            for t in range(s, j):
                for k in range(k_lo, k_hi):
                    acc[k] -= H[j, t, k] * H[j, t, k]
            for k in range(k_lo, k_hi):
                lowest = max(floor * abs(H[j, j, k]), rho)
                v = acc[k]
                if not v > lowest:  # also catches NaN
                    v = lowest
                root = np.sqrt(v)
                H[j, j, k] = root
                inverse[k] = 1.0 / root
            for i in range(j + 1, e):
                for t in range(s, j):
                    for k in range(k_lo, k_hi):
                        H[i, j, k] -= H[i, t, k] * H[j, t, k]
                for k in range(k_lo, k_hi):
                    H[i, j, k] *= inverse[k]
        nl = e - m
        X = np.empty((nl, nl, k_hi - k_lo))  # X = L_LL^-1 (lower), (H^-1)_LL = X^T X
        for i in range(nl):
            for k in range(k_lo, k_hi):
                inverse[k] = 1.0 / H[m + i, m + i, k]
            for j in range(i):
                for k in range(k_lo, k_hi):
                    acc[k] = 0.0
                for t in range(j, i):
                    for k in range(k_lo, k_hi):
                        acc[k] -= H[m + i, m + t, k] * X[t, j, k - k_lo]
                for k in range(k_lo, k_hi):
                    X[i, j, k - k_lo] = acc[k] * inverse[k]
            for k in range(k_lo, k_hi):
                X[i, i, k - k_lo] = inverse[k]
        for i in range(nl):
            for j in range(i + 1):
                for k in range(k_lo, k_hi):
                    acc[k] = 0.0
                for t in range(i, nl):
                    for k in range(k_lo, k_hi):
                        acc[k] += X[t, i, k - k_lo] * X[t, j, k - k_lo]
                for k in range(k_lo, k_hi):
                    M[lo + i, lo + j, k + one - k_lo] = acc[k]
                    M[lo + j, lo + i, k + one - k_lo] = acc[k]
            for k in range(k_lo, k_hi):
                largest = max(largest, M[lo + i, lo + i, k + one - k_lo])
    return rho * largest


@nb.njit(**_JIT)
def schur_blocks(M, base, em_idx, em_val, ep_idx, ep_val, delta, pad, Sd, C, lo, hi):
    """Blocks ``Sd[l] = T[l, l]`` (lower) and ``C[l] = T[l, l-1]`` for links ``lo .. hi``.

    ``M[:, :, k + 1 - base]`` is knot k's ``(H^-1)_LL`` (chunk-local, see :func:`factor_knots`).
    ``T = A H^-1 A^T + δ I``: ``T[l, l] = E-_l M_l E-_l^T + E+_l M_{l+1} E+_l^T`` and
    ``T[l, l-1] = E-_l M_l E+_{l-1}^T``;
    row i of every E- (E+) has ``n_terms`` entries on link variables ``em_idx[i]``
    (``ep_idx[i]``) with values ``em_val[i, :, l]``: the same pattern on every link, so the sums
    vectorize over links. ``Sd`` and ``C`` come out link-major for the sequential Cholesky.
    """
    nE, n_terms = em_idx.shape
    acc = np.empty(hi)
    one = np.uint64(1)
    first = np.uint64(max(lo, 1))
    lo, hi = np.uint64(lo), np.uint64(hi)  # unsigned: no wraparound, so loops vectorize
    base = np.uint64(base)
    two = np.uint64(2)
    for i in range(nE):
        for j in range(i + 1):
            for k in range(lo, hi):
                acc[k] = 0.0
            for a in range(n_terms):
                ia, ib = em_idx[i, a], ep_idx[i, a]
                for q in range(n_terms):
                    ja, jb = em_idx[j, q], ep_idx[j, q]
                    for k in range(lo, hi):
                        acc[k] += (em_val[i, a, k] * em_val[j, q, k] * M[ia, ja, k + one - base]
                                   + ep_val[i, a, k] * ep_val[j, q, k] * M[ib, jb, k + two - base])
            for k in range(lo, hi):
                Sd[k, i, j] = acc[k]
        for k in range(lo, hi):
            Sd[k, i, i] += delta
    for k in range(lo, hi):
        for i in range(nE):
            if pad[i, k]:
                for j in range(nE):
                    Sd[k, i, j] = 0.0
                    Sd[k, j, i] = 0.0
                Sd[k, i, i] = 1.0
    for i in range(nE):
        for j in range(nE):
            for k in range(first, hi):
                acc[k] = 0.0
            for a in range(n_terms):
                ia = em_idx[i, a]
                for q in range(n_terms):
                    jb = ep_idx[j, q]
                    for k in range(first, hi):
                        acc[k] += (em_val[i, a, k] * ep_val[j, q, k - one]
                                   * M[ia, jb, k + one - base])
            for k in range(first, hi):
                C[k, i, j] = 0.0 if (pad[i, k] or pad[j, k - one]) else acc[k]


@nb.njit(**_JIT)
def block_tridiagonal_cholesky(Sd, C, delta, floor, lo, hi):
    """In place for links ``lo .. hi``: ``Sd[l] <- L_l``, ``C[l] <- T[l, l-1] L_{l-1}^-T``.

    Links before ``lo`` must be factored already. Returns False if a factor is not finite.
    """
    nE = Sd.shape[1]
    for link in range(lo, hi):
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
def factor_chunk(H, p_knot, p_i, p_j, p_val, d, comp_s, comp_n, groups, OG, pair_i, pair_j, work,
                 fixed_knot, fixed_idx, g_lo, g_hi, p_lo, p_hi, comp_m, comp_e, comp_l, M,
                 em_idx, em_val, ep_idx, ep_val, rho, delta, pad, Sd, C, floor, lo, hi):
    """One chunk of the factorization: knots ``lo .. hi`` and the links before them.

    :func:`condense` (groups ``g_lo .. g_hi``, cost entries ``p_lo .. p_hi``), the knots'
    Cholesky factors and ``M = (H^-1)_LL`` (:func:`factor_knots`), then the Schur blocks of the
    links ``max(lo - 1, 0) .. hi - 1`` and their block Cholesky, whose earlier links must be
    factored already. Chunks keep a chunk's blocks in cache on long horizons. Returns
    ``ρ max M_ii`` over the chunk (at most 1 in exact arithmetic: ``H >= ρ I``) or ``inf`` when
    the Schur factor is not finite: larger values flag rounding trouble.
    """
    condense(H, p_knot, p_i, p_j, p_val, rho, d, comp_s, comp_n, groups, OG, pair_i, pair_j,
             work, fixed_knot, fixed_idx, lo, hi, g_lo, g_hi, p_lo, p_hi)
    if lo > 0:  # M is chunk-local: slot 0 takes the last knot of the chunk before
        M[:, :, 0] = M[:, :, M.shape[2] - 1]
    largest = factor_knots(H, comp_s, comp_m, comp_e, comp_l, M, rho, floor, lo, hi)
    first = max(lo - 1, 0)
    schur_blocks(M, lo, em_idx, em_val, ep_idx, ep_val, delta, pad, Sd, C, first, hi - 1)
    if not block_tridiagonal_cholesky(Sd, C, delta, floor, first, hi - 1):
        return np.inf
    return largest


@nb.njit(**_JIT)
def _block_solve(H, comp_s, comp_m, comp_e, v, from_link, chunk):
    """``v <- H^-1 v`` for every knot, vectorized over knots (``v`` is (b, N)).

    With ``from_link`` the right-hand side is zero on the non-link variables (before
    ``comp_m``), so the forward pass starts there. ``chunk`` knots at a time (cache).
    """
    N = H.shape[2]
    for start in range(0, N, chunk):
        lo, hi = np.uint64(start), np.uint64(min(start + chunk, N))  # unsigned: vectorizes
        for c in range(comp_s.shape[0]):
            s, e = comp_s[c], comp_e[c]
            first = comp_m[c] if from_link else s
            for i in range(first, e):
                for t in range(first, i):
                    for k in range(lo, hi):
                        v[i, k] -= H[i, t, k] * v[t, k]
                for k in range(lo, hi):
                    v[i, k] /= H[i, i, k]
            for i in range(e - 1, s - 1, -1):
                for k in range(lo, hi):
                    v[i, k] /= H[i, i, k]
                for t in range(s, i):
                    for k in range(lo, hi):
                        v[t, k] -= H[i, t, k] * v[i, k]


@nb.njit(**_JIT)
def kkt_solve(H, comp_s, comp_m, comp_e, link_pos, em_idx, em_val, ep_idx, ep_val, Sd, C, fixed,
              rx_in, ry, dx_out, dy, chunk, v, dx, t):
    """Solve ``[H A^T; A -δI] [dx; dy] = [rx; ry]`` with the factors of :func:`factor`.

    ``rx_in`` and ``dx_out`` are (N, b) (knot-major, the variables' order; zero steps on the
    ``fixed`` variables), ``ry`` and ``dy`` (links, nE). Internally knot index last: ``v``
    and ``dx`` (b, N) and ``t`` (links, nE) are workspace (allocated once a structure).
    """
    N, b = rx_in.shape
    n_links, nE = ry.shape
    n_terms = em_idx.shape[1]
    for k in range(N):
        for i in range(b):
            v[i, k] = 0.0 if fixed[k, i] else rx_in[k, i]
    _block_solve(H, comp_s, comp_m, comp_e, v, False, chunk)
    for i in range(nE):
        for link in range(n_links):
            t[link, i] = -ry[link, i]
        for a in range(n_terms):
            pm, pp = link_pos[em_idx[i, a]], link_pos[ep_idx[i, a]]
            for link in range(n_links):
                t[link, i] += (em_val[i, a, link] * v[pm, link]
                               + ep_val[i, a, link] * v[pp, link + 1])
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
    for i in range(b):
        for k in range(N):
            dx[i, k] = 0.0
    for i in range(nE):
        for a in range(n_terms):
            pm, pp = link_pos[em_idx[i, a]], link_pos[ep_idx[i, a]]
            for link in range(n_links):
                y = dy[link, i]
                dx[pm, link] -= em_val[i, a, link] * y
                dx[pp, link + 1] -= ep_val[i, a, link] * y
    _block_solve(H, comp_s, comp_m, comp_e, dx, True, chunk)
    for k in range(N):
        for i in range(b):
            dx_out[k, i] = dx[i, k] + v[i, k]


@nb.njit(**_JIT)
def row_structure(indptr, indices, data, n_rows, bound_cols, b):
    """Per row of ``[G; bound rows]`` (G in CSR): knot, max |coefficient|, local-column bitmask.

    Bound row t (``n_rows + t``) has one entry on column ``bound_cols[t]``. Returns
    ``(knot, largest, mask, ok)``; ``ok`` is False when a row touches two knots.
    """
    m = n_rows + bound_cols.shape[0]
    knot = np.full(m, -1, dtype=np.int64)
    largest = np.zeros(m)
    mask = np.zeros(m, dtype=np.int64)
    ok = True
    for r in range(n_rows):
        for p in range(indptr[r], indptr[r + 1]):
            v = data[p]
            if v == 0.0:
                continue
            j = indices[p]
            k = j // b
            if knot[r] < 0:
                knot[r] = k
            elif knot[r] != k:
                ok = False
            largest[r] = max(largest[r], abs(v))
            mask[r] |= np.int64(1) << np.int64(j % b)
    for t in range(bound_cols.shape[0]):
        j = bound_cols[t]
        knot[n_rows + t] = j // b
        largest[n_rows + t] = 1.0
        mask[n_rows + t] = np.int64(1) << np.int64(j % b)
    return knot, largest, mask, ok


@nb.njit(**_JIT)
def row_layout(indptr, indices, data, n_rows, bound_cols, bound_vals, b, N, knot, largest,
               position, component, comp_s, n_components, nc_max):
    """Rows sorted by (component, knot), scaled to unit max-norm, one coefficient row each.

    G comes in CSR. Returns ``(ptr (n_components, N + 1), order (sorted slot -> row),
    W (rows, nc_max))``: row q of component c has its coefficients on the component's
    variables in ``W[q]``; :func:`templates` groups them.
    """
    m = knot.shape[0]
    comp = np.full(m, -1, dtype=np.int64)
    for r in range(n_rows):
        for p in range(indptr[r], indptr[r + 1]):
            if data[p] != 0.0:
                comp[r] = component[position[indices[p] % b]]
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
    W = np.zeros((m, nc_max))
    for r in range(n_rows):
        q = slot[r]
        base = comp_s[comp[r]]
        for p in range(indptr[r], indptr[r + 1]):
            if data[p] != 0.0:
                W[q, position[indices[p] % b] - base] = data[p] / largest[r]
    for t in range(bound_cols.shape[0]):
        r = n_rows + t
        W[slot[r], position[bound_cols[t] % b] - comp_s[comp[r]]] = bound_vals[t]
    return ptr, order, W


# ---------------------------------------------------------------------------- interior point
@nb.njit(**_JIT)
def affine_step(s, z, rg, d, g_dx, correction, delta_in, dsdz):
    """Predictor (affine-scaling) direction in one pass over the rows.

    Stores ``ds dz`` (for the corrector) and returns ``(α, (s + α ds)^T (z + α dz))``, the step
    to the boundary and the complementarity after it, from the sums of ``s z``, ``s dz + z ds``
    and ``ds dz``.
    """
    step = 1.0
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for i in range(s.shape[0]):
        zi = d[i] * g_dx[i] + correction[i]
        si = -rg[i] - g_dx[i] + delta_in * zi
        if si < 0.0:
            step = min(step, -s[i] / si)
        if zi < 0.0:
            step = min(step, -z[i] / zi)
        p = si * zi
        dsdz[i] = p
        s0 += s[i] * z[i]
        s1 += s[i] * zi + z[i] * si
        s2 += p
    return step, s0 + step * s1 + step * step * s2


@nb.njit(**_JIT)
def inequality_terms(s, z, g_x, h, row_norm, delta_in, rg, scaled, d, correction):
    """One pass over the rows of G: residual, scaling and the predictor's correction.

    ``rg = Gx + s - h``, ``scaled = s + δ_in z``, ``d = z / scaled``, ``correction =
    (z rg - s z) / scaled``; returns ``(s^T z, max |rg|, max(|G x|, |h|))``, the last two in the
    QP's own row units (times ``row_norm``).
    """
    sz = 0.0
    worst = 0.0
    largest = 0.0
    for i in range(s.shape[0]):
        sz, worst, largest = _row_terms(i, s, z, g_x, h, row_norm, delta_in, rg, scaled, d,
                                        correction, sz, worst, largest)
    return sz, worst, largest


@nb.njit(**_JIT, inline="always")
def _row_terms(i, s, z, g_x, h, row_norm, delta_in, rg, scaled, d, correction, sz, worst,
               largest):
    r = g_x[i] + s[i] - h[i]
    rg[i] = r
    sz += s[i] * z[i]
    worst = max(worst, abs(r) * row_norm[i])
    largest = max(largest, abs(g_x[i]) * row_norm[i], abs(h[i]) * row_norm[i])
    sc = s[i] + delta_in * z[i]
    scaled[i] = sc
    d[i] = z[i] / sc
    correction[i] = (z[i] * r - s[i] * z[i]) / sc
    return sz, worst, largest


@nb.njit(**_JIT)
def take_step(s, z, g_x, rg, d, g_dx, correction, delta_in, fraction, h, row_norm, scaled,
              scratch):
    """Corrector step: ``fraction`` of the way to the boundary; update s, z, G x.

    The step to the boundary is :func:`affine_step`'s (``scratch`` receives its ``ds dz``).
    The update pass computes the next iteration's :func:`inequality_terms` (overwriting
    ``rg``, ``scaled``, ``d``, ``correction``). Returns ``(α, s^T z, max |rg|, max(|G x|,
    |h|))``.
    """
    boundary, _ = affine_step(s, z, rg, d, g_dx, correction, delta_in, scratch)
    step = min(1.0, fraction * boundary)
    sz = 0.0
    worst = 0.0
    largest = 0.0
    for i in range(s.shape[0]):
        zi = d[i] * g_dx[i] + correction[i]
        si = -rg[i] - g_dx[i] + delta_in * zi
        s[i] += step * si
        z[i] += step * zi
        g_x[i] += step * g_dx[i]
        sz, worst, largest = _row_terms(i, s, z, g_x, h, row_norm, delta_in, rg, scaled, d,
                                        correction, sz, worst, largest)
    return step, sz, worst, largest


@nb.njit(**_JIT)
def dual_terms(p_x, c, a_y, g_z, fixed, rd):
    """``rd = Px + c + A^T y + G^T z`` and, over the free variables, ``(max |rd|, max |term|)``."""
    worst = 0.0
    largest = 0.0
    for i in range(rd.shape[0]):
        r = p_x[i] + c[i] + a_y[i] + g_z[i]
        rd[i] = r
        if not fixed[i]:
            worst = max(worst, abs(r))
            largest = max(largest, abs(p_x[i]), abs(c[i]), abs(a_y[i]), abs(g_z[i]))
    return worst, largest
