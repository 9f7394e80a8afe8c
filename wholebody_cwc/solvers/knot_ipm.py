"""A primal-dual interior point written for the structure of the CWC program (backend ``knot-ipm``).

The planning QP of :mod:`wholebody_cwc.planning.problem` is *knot-banded*: variables come in blocks
of ``b`` a knot, every inequality row (eqs. 10, 14, 18) touches one knot, every equality row
(eq. 11) two consecutive knots, the boundary conditions pin single variables, and the cost is
separable by knot. General sparse solvers (PIQP, Clarabel) factor its KKT system with a generic
sparse LDL^T; this one uses the structure:

1. **Condensing.** With ``D = Z (S + δ_in Z)^-1`` (proximal, as PIQP), the Hessian
   ``H = P + G^T D G`` is block-diagonal, one ``b x b`` block a knot, and each block splits into
   independent *components* (for the box reduction: ``(ε, r_x, r_y, r̈, k̇_O)`` from the margin
   rows, ``r_z`` from the region rows, ``(s, u, ṙ, k_O)`` from the momentum rows). Each
   component is factored (Cholesky) with its *link* variables (those in eq. 11) last. The
   knots of a contact phase share their rows, so the sum over rows and every product with G
   is one matrix product a group of knots with one row template (BLAS).
2. **Schur complement on eq. 11.** Only ``M = (H^-1)_LL`` on the 15 link variables of a knot
   enters ``S = A H^-1 A^T``, which is block-tridiagonal with 9 x 9 blocks (one per interval):
   a block Cholesky over the horizon, linear in the number of knots; with the knots' factors,
   done ``CHUNK`` knots at a time to stay in cache.
3. **Mehrotra predictor-corrector** on ``min ½ x^T P x + c^T x, A x = b, G x + s = h, s >= 0``
   (variable bounds are rows of G; rows of G scaled to unit max-norm). Pinned variables
   (boundary conditions) are eliminated: their step is zero.

The per-knot work is compiled with numba (:mod:`wholebody_cwc.solvers.knot_ipm_kernels`, cached
on disk: ~10 s once per installation, then ~0.2 s a process in :func:`warm_up`). A QP without this
structure, or one the method does not solve within its iteration limit, is handed to PIQP
(``raw_status`` says so), so infeasible schedules keep PIQP's infeasibility certificate and the
planner's diagnosis. Measurements and design notes: docs/knot_ipm.md. Units: those of the QP
(the planner's SI units); the residual tolerances apply in them.
"""

from __future__ import annotations

import functools
import logging
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..exceptions import SolverError
from . import knot_ipm_kernels as kernels
from .base import QpBackend, QpProblem, QpSolution, finite_bound_entries
from .piqp_ import PiqpBackend

CHUNK = 128  # knots factored at a time (cache-sized on long horizons)


class KnotStructureError(SolverError):
    """The QP is not knot-banded (see :mod:`wholebody_cwc.solvers.knot_ipm`)."""


class KnotBandedQp:
    """The structure of a knot-banded QP, analysed once (numpy and two numba passes over G).

    Variables are permuted knot by knot and, inside a knot, component by component with each
    component's link variables last. Inequality rows are scaled to unit max-norm and grouped:
    consecutive knots whose rows of a component are identical (a contact phase) share one
    template (``groups``, ``V``; at most ``CHUNK`` knots a group), and a group's rows are stored
    row by row with its knots contiguous, so products with G and the condensation are matrix
    products a group. All arrays of the interior point (``H``, ``M``, ``Sd``, ``C``, the
    direction's buffers) are allocated here once.

    Args:
        problem: The QP (``problem.knot_block`` variables a knot).

    Raises:
        KnotStructureError: a row couples non-consecutive knots, the cost couples knots, or the
            problem has second-order cones.
    """

    def __init__(self, problem: QpProblem):
        """Permute variables knot by knot, split rows by component and link (see the class)."""
        b = problem.knot_block
        n = problem.n_variables
        if problem.soc is not None:
            raise KnotStructureError("knot-ipm solves QPs only (no second-order cones).")
        if not b or n % b or n // b < 2:
            raise KnotStructureError(
                f"{n} variables are not a whole number (>= 2) of knot blocks of {b}."
            )
        N = n // b
        self.n, self.b, self.N = n, b, N
        A = problem.A.tocsr()
        A.sum_duplicates()
        A.sort_indices()
        row_nnz = np.diff(A.indptr)
        if np.any(row_nnz == 0):
            raise KnotStructureError("the QP has an empty equality row.")
        # ---- pinned variables: equality rows with one entry
        single = np.flatnonzero(row_nnz == 1)
        fixed_var = A.indices[A.indptr[single]]
        fixed_val = problem.b[single] / A.data[A.indptr[single]]
        if len(np.unique(fixed_var)) != len(fixed_var):
            raise KnotStructureError("a variable is pinned by two equality rows.")
        # ---- link rows: between knots l and l + 1 (or within one knot)
        multi = np.flatnonzero(row_nnz > 1)
        Am = A[multi].tocoo()
        knot_of_entry = Am.col // b
        low = A.indices[A.indptr[multi]] // b  # columns are sorted in every row
        high = A.indices[A.indptr[multi + 1] - 1] // b
        if np.any(high - low > 1):
            raise KnotStructureError("an equality row couples non-consecutive knots.")
        link = np.minimum(low, N - 2)
        counts = np.bincount(link, minlength=N - 1)
        nE = int(counts.max()) if len(multi) else 1
        order = np.argsort(link, kind="stable")
        slot = np.empty(len(multi), dtype=int)
        slot[order] = np.arange(len(multi)) - np.repeat(np.cumsum(counts) - counts, counts)
        pad = np.ones((N - 1, nE), dtype=np.bool_)
        pad[link, slot] = False
        # ---- inequalities: rows of G and one row a finite bound, each touching one knot
        if b > 63:
            raise KnotStructureError(f"knot blocks of {b} variables (at most 63 supported).")
        G = problem.G.tocsr()
        G.sum_duplicates()
        bound_cols, bound_vals, bound_rhs = finite_bound_entries(problem)
        h = np.concatenate([problem.h, bound_rhs])
        row_knot, row_norm, row_mask, ok = kernels.row_structure(
            G.indptr, G.indices, G.data, G.shape[0], bound_cols, b,
        )
        if not ok:
            raise KnotStructureError("an inequality row touches two knots.")
        if np.any(row_knot < 0):
            raise KnotStructureError("the QP has an empty inequality row.")
        m = len(row_knot)
        P = problem.P.tocoo()
        if np.any(P.row // b != P.col // b):
            raise KnotStructureError("the cost couples two knots.")
        # ---- components of a knot block: variables linked by a row of G or an entry of P
        codes = np.unique((P.row % b) * b + P.col % b)
        pairs = [np.stack([codes // b, codes % b], axis=1)]
        for mask in np.unique(row_mask):
            members = np.array([i for i in range(b) if (int(mask) >> i) & 1])
            pairs.append(np.stack([np.full(len(members), members[0]), members], axis=1))
        edges = np.unique(np.concatenate(pairs), axis=0)
        graph = sp.csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), (b, b))
        n_components, labels = connected_components(graph, directed=False)
        is_link = np.zeros(b, dtype=bool)
        is_link[Am.col % b] = True
        perm, comp_s, comp_m, comp_e, comp_l, link_vars = [], [], [], [], [], []
        for comp in range(n_components):
            members = np.flatnonzero(labels == comp)
            comp_s.append(len(perm))
            perm += members[~is_link[members]].tolist()
            comp_m.append(len(perm))
            comp_l.append(len(link_vars))
            perm += members[is_link[members]].tolist()
            link_vars += members[is_link[members]].tolist()
            comp_e.append(len(perm))
        perm = np.array(perm)
        position = np.empty(b, dtype=int)
        position[perm] = np.arange(b)
        as_int = lambda v: np.asarray(v, dtype=np.int64)  # noqa: E731
        self.comp_s, self.comp_m, self.comp_e, self.comp_l = map(
            as_int, (comp_s, comp_m, comp_e, comp_l)
        )
        nL = len(link_vars)
        link_index = np.full(b, -1)
        link_index[link_vars] = np.arange(nL)
        self.link_pos = as_int(position[link_vars])
        # new column of every old column: knot-major, permuted inside the block
        self.new_col = (np.arange(n) // b) * b + position[np.arange(n) % b]
        col = self.new_col
        # ---- equality and cost matrices in the permuted order (for residuals)
        flat_row = link * nE + slot
        self.A = sp.csr_matrix(
            (Am.data, (flat_row[Am.row], col[Am.col])), ((N - 1) * nE, n)
        )
        self.AT = self.A.T.tocsr()
        self.bvec = np.zeros((N - 1) * nE)
        self.bvec[flat_row] = problem.b[multi]
        self.P = sp.csr_matrix((P.data, (col[P.row], col[P.col])), (n, n))
        self.c = np.empty(n)
        self.c[col] = problem.c
        # ---- E blocks of the Schur complement, sparse: (link, slot, term)
        minus = knot_of_entry == link[Am.row]
        e_row, e_slot = link[Am.row], slot[Am.row]
        n_terms = 1
        idx = {}
        for side, mask in (("m", minus), ("p", ~minus)):
            key = e_row[mask] * nE + e_slot[mask]
            order = np.argsort(key, kind="stable")
            key_sorted = key[order]
            first = np.searchsorted(key_sorted, key_sorted, side="left")
            term = np.empty(len(key), dtype=int)
            term[order] = np.arange(len(key)) - first
            idx[side] = (mask, term)
            if len(term):
                n_terms = max(n_terms, int(term.max()) + 1)
        self.fixed = np.zeros(n, dtype=bool)
        self.fixed[col[fixed_var]] = True
        self.fixed_col = col[fixed_var]
        self.fixed_val = fixed_val
        arrays = {}
        for side in ("m", "p"):
            mask, term = idx[side]
            rows_of, slots_of = e_row[mask], e_slot[mask]
            value = Am.data[mask].copy()
            value[np.isin(Am.col[mask], fixed_var)] = 0.0  # pinned: their step is zero
            local = link_index[Am.col[mask] % b]
            # the same (slot, term) -> link variable pattern on every link: values vary only
            e_idx = np.zeros((nE, n_terms), dtype=np.int64)
            seen = np.full((nE, n_terms), -1)
            seen[slots_of, term] = local
            if np.any(seen[slots_of, term] != local):
                raise KnotStructureError("the equality rows differ in pattern between links.")
            e_idx[seen >= 0] = seen[seen >= 0]
            e_val = np.zeros((nE, n_terms, N - 1))
            e_val[slots_of, term, rows_of] = value
            arrays[side] = (e_idx, e_val)
        self.em_idx, self.em_val = arrays["m"]
        self.ep_idx, self.ep_val = arrays["p"]
        self.pad = pad  # (links, nE): rows of A that are padding
        self.pad_t = np.ascontiguousarray(pad.T)
        self.fixed_knot = as_int(self.fixed_col // b)
        self.fixed_idx = as_int(self.fixed_col % b)
        # ---- rows per component and knot (unit max-norm), then grouped into row templates
        component_of = np.empty(b, dtype=np.int64)
        for comp in range(n_components):
            component_of[self.comp_s[comp] : self.comp_e[comp]] = comp
        sizes = self.comp_e - self.comp_s
        ptr, order, W = kernels.row_layout(
            G.indptr, G.indices, G.data, G.shape[0], bound_cols, bound_vals, b, N, row_knot,
            row_norm, as_int(position), component_of, self.comp_s, n_components, int(sizes.max()),
        )
        self.comp_n = as_int(sizes)
        # knots of a contact phase share their rows bit for bit: one template a group of knots
        self.groups, self.V, self.OG, self.pair_i, self.pair_j, new_slot = kernels.templates(
            ptr, W, self.comp_n, CHUNK
        )
        # groups by chunk of knots (the factorization works a chunk at a time)
        chunk_of = self.groups[:, 1] // CHUNK
        self.groups = self.groups[np.argsort(chunk_of, kind="stable")]
        n_chunks = (N + CHUNK - 1) // CHUNK
        self.chunk_groups = as_int(np.searchsorted(np.sort(chunk_of), np.arange(n_chunks + 1)))
        nk, nq = self.groups[:, 2], self.groups[:, 8]
        R = self.groups[:, 3]
        widest = np.maximum(np.maximum(nq, R), sizes[self.groups[:, 0]])
        self.work = np.empty(int(np.max(nk * widest)))  # per-group workspace of the kernels
        self.work2 = np.empty(int(np.max(nk * sizes[self.groups[:, 0]])))
        order[new_slot] = order.copy()  # row of every new slot
        self.row_order = order  # row i of the solver is row order[i] of [G; bound rows]
        self.row_norm = row_norm[order]  # max |coefficient| of every row: residuals in QP units
        self.h = h[order] / self.row_norm
        # cost entries in blocks
        self.p_knot = as_int(col[P.row] // b)
        self.p_i = as_int(col[P.row] % b)
        self.p_j = as_int(col[P.col] % b)
        lower_tri = self.p_i >= self.p_j
        self.p_knot, self.p_i, self.p_j = (v[lower_tri] for v in (self.p_knot, self.p_i, self.p_j))
        self.p_val = P.data[lower_tri]
        by_knot = np.argsort(self.p_knot, kind="stable")
        self.p_knot, self.p_i, self.p_j, self.p_val = (
            v[by_knot] for v in (self.p_knot, self.p_i, self.p_j, self.p_val)
        )
        self.chunk_cost = as_int(np.searchsorted(self.p_knot, np.arange(n_chunks + 1) * CHUNK))
        self.H = np.zeros((b, b, N))  # knot index last: kernels vectorize over knots
        # (H^-1)_LL of a chunk's knots and the knot before it (chunk-local: cache); entries
        # between components stay zero
        self.M = np.zeros((nL, nL, min(CHUNK, N) + 1))
        self.Sd = np.zeros((N - 1, nE, nE))
        self.C = np.zeros((N - 1, nE, nE))
        self._kkt_work = (np.empty((b, N)), np.empty((b, N)), np.empty((N - 1, nE)))
        # (dx, dy, G dx) of the interior point's current direction, and a refinement step
        self.step_buffers = (np.empty(n), np.empty((N - 1) * nE), np.empty(m))
        self.refinement_buffers = (np.empty(n), np.empty((N - 1) * nE))
        self.nE, self.m = nE, m
        # what refresh() needs to take new data into this structure
        self._single, self._single_coef = single, A.data[A.indptr[single]]
        self._multi, self._flat_row = multi, flat_row
        self._bound_cols = bound_cols
        self._p_nnz, self._lower_tri, self._by_knot = P.nnz, lower_tri, by_knot
        self._shapes = (A.shape, G.shape, G.nnz, A.nnz)

    def refresh(self, problem: QpProblem) -> None:
        """Take the data of ``problem`` (same structure) into this analysed structure.

        Only vectors and values change: the right-hand sides ``b`` (pinned values, boundary
        conditions) and ``h`` (e.g. margin floor, momentum reference), the bounds' values, ``c``
        and the values of ``P`` (same pattern). The analysis of ``__init__`` (permutation,
        components, row templates, buffers) is kept: a re-plan with new boundary data skips it.
        The matrices ``A`` and ``G`` must be those the structure was built from (their values
        are part of the templates; not checked entry by entry, only their shapes and counts).

        Raises:
            KnotStructureError: the problem's shapes, finite bounds or cost pattern differ.
        """
        A, G = problem.A, problem.G
        bound_cols, _, bound_rhs = finite_bound_entries(problem)
        P = problem.P.tocoo()
        if ((A.shape, G.shape, G.nnz, A.nnz) != self._shapes or P.nnz != self._p_nnz
                or not np.array_equal(bound_cols, self._bound_cols)):
            raise KnotStructureError(
                "refresh: the problem's structure (shapes, finite bounds or cost pattern) "
                "differs from the analysed one; build a new KnotBandedQp."
            )
        self.fixed_val = problem.b[self._single] / self._single_coef
        self.bvec[self._flat_row] = problem.b[self._multi]
        col = self.new_col
        self.c[col] = problem.c
        self.P = sp.csr_matrix((P.data, (col[P.row], col[P.col])), (self.n, self.n))
        self.p_val = P.data[self._lower_tri][self._by_knot]
        h = np.concatenate([problem.h, bound_rhs])
        self.h = h[self.row_order] / self.row_norm

    def original(self, x: np.ndarray) -> np.ndarray:
        """A vector in the problem's own variable order."""
        return x[self.new_col]

    def factor(self, d: np.ndarray, rho: float, delta: float, floor: float) -> float:
        """Condense with weights ``d`` (one per row of G) and factor the KKT system.

        Returns ``ρ max|(H^-1)_LL|``: at most 1 in exact arithmetic, larger (or inf) when rounding
        spoiled the factors.
        """
        largest = 0.0
        for q, lo in enumerate(range(0, self.N, CHUNK)):  # chunk by chunk (cache)
            largest = max(largest, kernels.factor_chunk(
                self.H, self.p_knot, self.p_i, self.p_j, self.p_val, d, self.comp_s, self.comp_n,
                self.groups, self.OG, self.pair_i, self.pair_j, self.work, self.fixed_knot,
                self.fixed_idx, self.chunk_groups[q], self.chunk_groups[q + 1],
                self.chunk_cost[q], self.chunk_cost[q + 1], self.comp_m, self.comp_e,
                self.comp_l, self.M, self.em_idx, self.em_val, self.ep_idx, self.ep_val, rho,
                delta, self.pad_t, self.Sd, self.C, floor, lo, min(lo + CHUNK, self.N),
            ))
            if largest == np.inf:
                break
        return largest

    def g_times(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``G x`` (permuted variables, scaled rows) from the row templates (into ``out``)."""
        out = np.empty(self.m) if out is None else out
        kernels.group_product(self.groups, self.V, self.comp_s, self.comp_n,
                              x.reshape(self.N, self.b), self.work, out)
        return out

    def _transposed(self, mode, z, y, sigma_mu, correction, out):
        out = np.empty(self.n) if out is None else out
        kernels.group_product_t(self.groups, self.V, self.comp_s, self.comp_n, mode, z, y,
                                sigma_mu, correction, self.work, self.work2,
                                out.reshape(self.N, self.b))
        return out

    def gt_times(self, z: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``G^T z`` from the row templates (into ``out``)."""
        return self._transposed(0, z, z, 0.0, z, out)

    def gt_times_sum(self, z: np.ndarray, y: np.ndarray, out: np.ndarray | None = None):
        """``G^T (z + y)`` without forming the sum (into ``out``)."""
        return self._transposed(1, z, y, 0.0, z, out)

    def gt_centering(self, dsdz: np.ndarray, scaled: np.ndarray, sigma_mu: float,
                     correction: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``G^T e``, Mehrotra's corrector ``e = (σμ - ds dz) / scaled`` added to correction."""
        return self._transposed(2, dsdz, scaled, sigma_mu, correction, out)

    def matrix(self) -> sp.csr_matrix:
        """``G`` assembled (permuted variables, scaled rows): for tests and inspection."""
        rows, cols, vals = [], [], []
        for c, k0, nk, R, row0, v0 in self.groups[:, :6]:
            nc, a = self.comp_n[c], self.comp_s[c]
            T = self.V[v0 : v0 + R * nc].reshape(R, nc)
            r, i = np.nonzero(T)
            k = np.arange(nk)
            rows.append((row0 + r * nk)[:, None] + k)
            cols.append(((k0 + k) * self.b)[None, :] + (a + i)[:, None])
            vals.append(np.repeat(T[r, i][:, None], nk, axis=1))
        flat = [np.concatenate([v.ravel() for v in x]) for x in (vals, rows, cols)]
        return sp.csr_matrix((flat[0], (flat[1], flat[2])), (self.m, self.n))

    def kkt(self, rx: np.ndarray, ry: np.ndarray, out=None) -> tuple[np.ndarray, np.ndarray]:
        """Solve the factored KKT system for right-hand sides ``rx`` (n,) and ``ry``.

        ``out = (dx, dy)`` receives the solution (new arrays by default).
        """
        dx, dy = (np.empty(self.n), np.empty(ry.shape[0])) if out is None else out
        kernels.kkt_solve(
            self.H, self.comp_s, self.comp_m, self.comp_e, self.link_pos, self.em_idx, self.em_val,
            self.ep_idx, self.ep_val, self.Sd, self.C, self.fixed.reshape(self.N, self.b),
            rx.reshape(self.N, self.b), ry.reshape(self.N - 1, self.nE),
            dx.reshape(self.N, self.b), dy.reshape(self.N - 1, self.nE), CHUNK, *self._kkt_work,
        )
        return dx, dy


def _refined_kkt(qp: KnotBandedQp, d: np.ndarray, rx: np.ndarray, ry: np.ndarray,
                 primal_target: float, dual_target: float | None, max_steps: int = 3):
    """KKT solve with iterative refinement against the unregularized system.

    Late in the iterations ``d`` spans ~25 orders of magnitude and the factored Schur complement
    loses digits; refinement restores ``A dx = ry`` to ``primal_target`` and, when
    ``dual_target`` is given, ``(P + G^T D G) dx + A^T dy = rx`` to it (a step costs a solve).

    Returns:
        ``(dx, dy, G dx)``.
    """
    dx, dy = qp.kkt(rx, ry, qp.step_buffers[:2])
    g_dx = qp.g_times(dx, qp.step_buffers[2])
    if dual_target is None and primal_target > 1e-6:
        return dx, dy, g_dx  # the solve's equality error (~1e-10) is far below the target
    for _ in range(max_steps):
        r2 = ry - qp.A @ dx
        refine = np.abs(r2).max(initial=0.0) > primal_target
        if dual_target is not None or refine:
            r1 = rx - (qp.P @ dx + qp.gt_times(d * g_dx) + qp.AT @ dy)
            r1[qp.fixed] = 0.0
            refine = refine or np.abs(r1).max() > dual_target
        if not refine:
            break
        ex, ey = qp.kkt(r1, r2, qp.refinement_buffers)
        dx += ex
        dy += ey
        g_dx = qp.g_times(dx, g_dx)
    return dx, dy, g_dx


def interior_point(qp: KnotBandedQp, tolerance: float = 1e-8, gap_tolerance: float = 1e-7,
                   max_iterations: int = 60, verbose: bool = False):
    """Mehrotra predictor-corrector on a :class:`KnotBandedQp`.

    Stops, as PIQP with ``eps_abs = tolerance`` and ``eps_rel = 1e-10``, when the equality and
    inequality residuals (in the QP's units) are below ``tolerance + 1e-10 max(|Ax|, |b|, |Gx|,
    |h|)``, the dual residual below ``tolerance + 1e-10 max(|Px|, |A^T y|, |G^T z|, |c|)`` (inf
    norms) and the complementarity ``s^T z`` below ``gap_tolerance * max(1, |objective|)``.

    Returns:
        ``(x in the problem's order or None, status, iterations)`` with status ``"solved"``,
        ``"max_iterations"`` or ``"failed"`` (non-finite iterate).
    """
    h, A, AT, b, P, c = qp.h, qp.A, qp.AT, qp.bvec, qp.P, qp.c
    G, GT = qp.g_times, qp.gt_times
    m = qp.m
    rho, delta, delta_in, floor = 1e-9, 1e-12, 1e-12, 1e-15
    x = np.zeros(qp.n)
    x[qp.fixed_col] = qp.fixed_val
    y = np.zeros(A.shape[0])
    # initial point: argmin ½ x'Px + c'x + ½ |G x - h|² s.t. A x = b, slacks shifted positive
    qp.factor(np.ones(m), rho, delta, floor)
    dx, dy = qp.kkt(-(P @ x + c + GT(G(x) - h)), -(A @ x - b))
    x += dx
    y += dy
    g_x = G(x)
    s = h - g_x
    z = -s
    s = s + max(-1.5 * s.min(), 0.0) + 1e-6
    z = z + max(-1.5 * z.min(), 0.0) + 1e-6
    sz = s @ z
    s, z = s + 0.5 * sz / z.sum(), z + 0.5 * sz / s.sum()
    rg, scaled, d, correction, dsdz = (np.empty(m) for _ in range(5))
    rd, rx, work_n = np.empty(qp.n), np.empty(qp.n), np.empty(qp.n)
    dual = np.inf
    b_size = float(np.abs(b).max(initial=0.0))
    # residuals and scalings of the first iteration (later ones come from take_step's pass)
    sz, worst, size = kernels.inequality_terms(s, z, g_x, h, qp.row_norm, delta_in, rg, scaled,
                                               d, correction)
    for iteration in range(max_iterations + 1):
        p_x = P @ x
        a_y = AT @ y
        a_x = A @ x
        rp = a_x - b
        objective = float(0.5 * x @ p_x + c @ x)
        primal = max(float(np.abs(rp).max(initial=0.0)), worst)
        # as PIQP (eps_rel = 1e-10): absolute tolerance plus a relative part
        primal_scale = 1.0 + 1e-10 / tolerance * max(
            size, float(np.abs(a_x).max(initial=0.0)), b_size
        )
        gap_limit = gap_tolerance * max(1.0, abs(objective))
        # the dual residual (one product with G^T) only once the other two are within 1000x:
        # before, the predictor's right-hand side needs only G^T (z + correction)
        near = primal <= 1e3 * tolerance * primal_scale and sz <= 1e3 * gap_limit
        exact_dual = near or dual < 1e3 * tolerance
        if exact_dual:
            dual, largest = kernels.dual_terms(p_x, c, a_y, GT(z, work_n), qp.fixed, rd)
            dual_scale = 1.0 + 1e-10 / tolerance * largest  # as PIQP: tolerance + relative part
        if verbose:
            print(f"{iteration:3d}  obj {objective: .9e}  primal {primal:.1e}  dual {dual:.1e}  "
                  f"s'z {sz:.1e}")
        if not np.isfinite(objective + primal + sz):
            return None, "failed", iteration
        if (near and primal <= tolerance * primal_scale and dual <= tolerance * dual_scale
                and sz <= gap_limit):
            return qp.original(x), "solved", iteration
        if iteration == max_iterations:
            break
        mu = sz / m
        # d = Z (S + δ_in Z)^-1: proximal regularization of the inequalities (as PIQP) keeps d
        # below 1 / δ_in; the step's residual δ_in dz vanishes with the step
        regularization = rho
        for _ in range(4):  # dynamic regularization: refactor while rounding spoils the factors
            if qp.factor(d, regularization, delta, floor) <= 10.0:
                break
            regularization *= 100.0
        primal_target = 0.5 * max(tolerance, primal)
        late = near and dual < 10.0 * tolerance * dual_scale
        dual_target = 0.5 * max(tolerance * dual_scale, dual) if late else None
        # predictor (affine scaling, rc = s z), then Mehrotra's corrector (rc = s z + ds dz - σμ)
        if exact_dual:  # rx = -rd - G^T correction
            np.add(GT(correction, rx), rd, out=rx)
        else:  # rx = -(Px + c + A^T y) - G^T (z + correction); pinned entries: ignored by kkt()
            qp.gt_times_sum(z, correction, rx)
            rx += p_x
            rx += c
            rx += a_y
        np.negative(rx, out=rx)
        np.negative(rp, out=rp)  # the equality right-hand side -(Ax - b)
        dx, dy, g_dx = _refined_kkt(qp, d, rx, rp, primal_target, None)
        step, gap = kernels.affine_step(s, z, rg, d, g_dx, correction, delta_in, dsdz)
        sigma = (gap / m / mu) ** 3
        rx -= qp.gt_centering(dsdz, scaled, sigma * mu, correction, work_n)
        dx, dy, g_dx = _refined_kkt(qp, d, rx, rp, primal_target, dual_target)
        step, sz, worst, size = kernels.take_step(s, z, g_x, rg, d, g_dx, correction, delta_in,
                                                  0.99, h, qp.row_norm, scaled, dsdz)
        if verbose:
            print(f"     step {step:.3f}  sigma {sigma:.2e}  regularization {regularization:.0e}")
        x += step * dx
        y += step * dy
    return qp.original(x), "max_iterations", max_iterations


def kernels_cached() -> bool | None:
    """Whether numba's on-disk cache holds the compiled kernels (None: cannot tell).

    Reads the cache index of one kernel through numba's (private) cache API: a stale or
    missing index means the next :func:`warm_up` compiles (~10 s).
    """
    try:
        return bool(kernels.factor_chunk._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - a numba without this API: no notice, nothing else
        return None


@functools.cache
def warm_up() -> float:
    """Load (or, the first time after installation, compile) the kernels; returns seconds.

    Solves a 3-knot QP once a process, so that the kernels' loading (~0.2 s; compilation ~10 s,
    cached on disk by numba) is not counted in the first plan's ``solve_time_s``, as importing
    PIQP or Clarabel is not. Before compiling it logs a one-line notice (logger
    ``wholebody_cwc.solvers.knot_ipm``, level WARNING: shown by default), so the pause is explained.
    """
    start = time.perf_counter()
    if kernels_cached() is False:
        logging.getLogger(__name__).warning(
            "compiling the knot-ipm solver's kernels once after installation (~10 s, cached on "
            "disk; later runs load them in ~0.2 s)"
        )
    n = 6
    A = sp.csc_matrix(([1.0, -1.0, 1.0, -1.0, 1.0], ([0, 0, 1, 1, 2], [2, 0, 4, 2, 1])), (3, n))
    G = sp.csc_matrix((np.ones(n), (np.arange(n), np.arange(n))), (n, n))
    qp = QpProblem(sp.diags(np.ones(n)).tocsc(), -np.ones(n), A, np.zeros(3), G, np.ones(n),
                   np.full(n, -1.0), np.full(n, np.inf), None, 2)
    interior_point(KnotBandedQp(qp))
    return time.perf_counter() - start


@functools.cache
def _blas_threads():
    """The controller (threadpoolctl) of the BLAS libraries loaded with the kernels (cached)."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


class KnotIpmBackend(QpBackend):
    """``knot-ipm``: the structure-exploiting interior point of this module, PIQP as fallback.

    Args:
        tolerance: Primal and (scaled) dual residual tolerance.
        max_iterations: Interior-point iterations before handing the QP to PIQP.
        verbose: Print one line an iteration.
        gap_tolerance: Complementarity ``s^T z`` relative to ``max(1, |objective|)``.
    """

    name = "knot-ipm"
    fallback = "piqp"

    def __init__(self, tolerance: float = 1e-8, max_iterations: int = 80, verbose: bool = False,
                 gap_tolerance: float = 1e-7):
        """Configure (see the class docstring) and load the compiled kernels (:func:`warm_up`)."""
        super().__init__(tolerance, max_iterations, verbose)
        self.gap_tolerance = gap_tolerance
        warm_up()

    def structure(self, problem: QpProblem) -> KnotBandedQp | None:
        """The analysed structure of ``problem`` to pass to :meth:`solve` (None: not banded).

        For repeated solves of one problem with new data (receding-horizon re-plans): analyse
        once, then ``solve(problem, structure=s)`` refreshes only its data
        (:meth:`KnotBandedQp.refresh`).
        """
        try:
            return KnotBandedQp(problem)
        except KnotStructureError:
            return None

    def solve(self, problem: QpProblem, initial_guess: np.ndarray | None = None,
              structure: KnotBandedQp | None = None, fallback: bool = True,
              max_iterations: int | None = None) -> QpSolution:
        """Solve; a non-knot-banded or unsolved QP goes to PIQP (``raw_status`` says why).

        ``structure``: the analysis of an earlier problem of the same structure
        (:meth:`structure`); its data are refreshed from ``problem`` instead of analysing anew.
        ``fallback=False``: no PIQP; an unsolved QP returns knot-ipm's own status (e.g.
        ``"max_iterations"``), for callers with a plan B of their own (a re-plan in a control
        loop goes to its relaxed problem at once). ``max_iterations``: this solve's limit
        (None: the backend's).
        """
        start = time.perf_counter()
        try:
            if structure is not None:
                structure.refresh(problem)
            else:
                structure = KnotBandedQp(problem)
        except KnotStructureError as error:
            reason = f"not knot-banded ({error})"
            iterations = 0
        else:
            # one BLAS thread: OpenBLAS threads the largest group products (a 128-knot phase:
            # m n k above its 262 144 threshold), then its worker spins on the other core for
            # the rest of the solve (user time twice the wall time) and wakes again each time
            with _blas_threads().limit(limits=1, user_api="blas"):
                x, status, iterations = interior_point(
                    structure, self.tolerance, self.gap_tolerance,
                    self.max_iterations if max_iterations is None else max_iterations,
                    self.verbose,
                )
            if status == "solved":
                return QpSolution(x, "solved", "knot-ipm: solved", iterations,
                                  time.perf_counter() - start, self.name)
            reason = f"knot-ipm: {status} after {iterations} iterations"
            if not fallback:
                return QpSolution(None, status, reason, iterations,
                                  time.perf_counter() - start, self.name)
        other = PiqpBackend(
            tolerance=self.tolerance, max_iterations=500, verbose=self.verbose
        ).solve(problem, initial_guess)
        return QpSolution(
            other.x, other.status, f"{reason}; {self.fallback}: {other.raw_status}",
            iterations + other.iterations, time.perf_counter() - start, self.name,
        )
