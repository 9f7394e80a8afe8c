"""The paper's convex program (Sec. III) assembled as one sparse QP, vectorized.

Decision variables at every knot i (17 a knot, as the paper counts them)::

    r[i] (3) [m], ṙ[i] (3) [m/s], r̈[i] (3) [m/s^2], k_O[i] (3) [kg m^2/s],
    k̇_O[i] (3) [N m], ε[i] (1) [wrench norm], s[i] (1) [kg m^2/s]

plus, with the exact box reduction of eq. 18 (axis-aligned box regions), 6 auxiliary variables a
knot ``u[i] >= |ṙ_y ± ṙ_z|, |ṙ_z ± ṙ_x|, |ṙ_x ± ṙ_y|`` [m/s].

Constraints:

* time integration, eq. 11 (backward Euler on r̈ and k̇_O, midpoint on ṙ), 9 rows an interval;
* CWC margin, eq. 10, one row per facet of the knot's cone;
* the CoM region, eq. 14;
* the |k_G|_1 bound, eq. 18: literal (8 sign vectors x n_v vertices) or, for a box, the exact
  reduction with 12 + 8 rows (see :meth:`CwcProblem._momentum_rows_box`); with a momentum
  reference k_ref[i] (:meth:`CwcProblem.set_momentum_reference`, default 0) it bounds
  ``|k_G[i] - k_ref[i]|_1`` instead: k_O is replaced by ``k_O - k_ref`` in those rows, which
  only moves their right-hand side (eq. 18's vertex argument is unchanged);
* the CWC criterion, eq. 4, as ``ε[i] >= margin_lower_bound`` (default 0): without it a negative
  margin (a wrench outside the cone: sliding or tipping) would be allowed;
* boundary conditions (see :class:`BoundaryConditions`).

Objective, eq. 23: ``Σ_i -c_ε ε[i] + c_s s[i] + c_r̈ |r̈[i]|²`` (``objective="paper"``), or
the robust objective (``objective="robust"``, :class:`CwcWeights`), which adds 1 to 7
auxiliary variables a knot (z; j with ``c_j > 0``; j_k with ``c_k > 0``), all knot-banded (so
the knot-structured backend keeps its linear cost):

* ``z[i]`` [wrench norm], one copy a knot of the walk's smallest margin ε_min: ``z[i] <= ε[i]``
  (one row a knot) and ``z[i+1] = z[i]`` (one equality an interval) make every copy the same
  ε_min without a dense column; the cost ``-c_min z[i]`` at every knot is ``-c_min N ε_min``;
* ``j[i]`` [m/s^2] = ``r̈[i] - r̈[i-1]`` (3 equalities an interval; ``j[0] = 0`` at the
  optimum), penalized by ``c_j |j|²``: the difference of consecutive knots without cost terms
  between knots; likewise ``j_k[i]`` [N m] = ``g[i] - g[i-1]``, ``g = k̇_O - m r̄ × r̈`` (k̇_G
  linearized at the CoM targets r̄), with ``c_k |j_k|²``, only
  when ``c_k > 0`` (0 by default: 3 more link variables for knot-ipm; `walk` uses 0.1 so that
  the whole body can follow the plan's k̇ at the touchdowns, docs/whole_body.md);
* the CoM's distance to the centre of the stance soles (x, y) and to the nominal height above
  them: diagonal ``c_c``, ``c_h`` on r plus a linear term (constants dropped from the objective).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..contact.schedule import ContactSchedule
from ..contact.wrench_cone import ContactWrenchCone
from ..exceptions import InvalidInputError
from ..geometry.spatial import GRAVITY, skew
from ..regions.ellipsoid import ComEllipsoid
from ..regions.polytope import ComPolytope
from ..solvers.base import QpProblem
from .weights import OBJECTIVES, CwcWeights

#: Offsets of the paper's 17 variables inside a knot block.
R, RD, RDD, K, KD, EPS, S = 0, 3, 6, 9, 12, 15, 16
PAPER_VARIABLES_PER_KNOT = 17
#: The 8 sign vectors α of eq. 13.
SIGNS = np.array([[a, b, c] for a in (1, -1) for b in (1, -1) for c in (1, -1)], dtype=float)


def _stacked_rows(counts: np.ndarray, group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of every knot taken from per-group blocks of rows stacked in group order.

    Knot i gets the ``counts[group[i]]`` rows of its group ``group[i]`` (e.g. a phase's facets).
    Returns ``(knot of every row, index of every row in the stack)``, knot-major.
    """
    per_knot = counts[group]
    knots = np.repeat(np.arange(len(group)), per_knot)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    local = np.arange(len(knots)) - np.repeat(np.cumsum(per_knot) - per_knot, per_knot)
    return knots, starts[group[knots]] + local


def _tiled_csr(
    group: np.ndarray, counts: np.ndarray, values: np.ndarray, offsets: np.ndarray,
    block: int, n_columns: int, rhs: np.ndarray,
) -> tuple[sp.csr_matrix, np.ndarray]:
    """Rows of every knot from per-group row blocks, tiled over runs of knots (knot-major).

    Knot i gets the ``counts[group[i]]`` rows of group ``group[i]`` (stacked in group order in
    ``values`` (rows, width) with column ``knot * block + offsets``, offsets (width,) or
    (rows, width)); zeros are dropped once per group. One broadcast a run of consecutive knots
    of the same group (e.g. a contact phase), no per-entry index arithmetic.

    Returns ``(matrix, right-hand side of every row)``.
    """
    offsets = np.broadcast_to(offsets, values.shape)
    first_row = np.concatenate([[0], np.cumsum(counts)])
    change = np.flatnonzero(np.diff(group)) + 1
    runs = list(zip(np.concatenate([[0], change]), np.concatenate([change, [len(group)]]),
                    strict=True))
    patterns = {}
    for j in np.unique(group):
        rows = slice(first_row[j], first_row[j + 1])
        nonzero = values[rows] != 0.0
        patterns[j] = (values[rows][nonzero], offsets[rows][nonzero].astype(np.int32),
                       nonzero.sum(axis=1), rhs[rows])
    n_rows = int(counts[group].sum())
    nnz = sum((k1 - k0) * len(patterns[group[k0]][0]) for k0, k1 in runs)
    data, indices = np.empty(nnz), np.empty(nnz, dtype=np.int32)
    row_nnz, right = np.empty(n_rows, dtype=np.int32), np.empty(n_rows)
    entry = row = 0
    for k0, k1 in runs:  # written in place, knot-major: no temporaries of the matrix's size
        d, c, w, r = patterns[group[k0]]
        nk = k1 - k0
        data[entry : entry + nk * len(d)].reshape(nk, len(d))[:] = d
        block_columns = indices[entry : entry + nk * len(d)].reshape(nk, len(d))
        np.add(c, (block * np.arange(k0, k1, dtype=np.int32))[:, None], out=block_columns)
        row_nnz[row : row + nk * len(w)].reshape(nk, len(w))[:] = w
        right[row : row + nk * len(r)].reshape(nk, len(r))[:] = r
        entry += nk * len(d)
        row += nk * len(w)
    indptr = np.zeros(n_rows + 1, dtype=np.int32)
    np.cumsum(row_nnz, out=indptr[1:])
    matrix = sp.csr_matrix((data, indices, indptr), (n_rows, n_columns))
    return matrix, right


def _stacked_csr(blocks: list, n_columns: int) -> sp.csr_matrix:
    """Row blocks stacked into one CSR matrix without explicit zeros.

    One concatenation instead of ``sp.vstack`` + ``eliminate_zeros`` (the blocks mostly come
    without zeros from :func:`_tiled_csr`; e.g. friction facets have no torque part).
    """
    blocks = [sp.csr_matrix(block) for block in blocks]
    data = np.concatenate([block.data for block in blocks])
    indices = np.concatenate([block.indices for block in blocks])
    row_nnz = np.concatenate([np.diff(block.indptr) for block in blocks])
    keep = data != 0.0
    if not keep.all():
        row_of_entry = np.repeat(np.arange(len(row_nnz)), row_nnz)
        row_nnz = np.bincount(row_of_entry[keep], minlength=len(row_nnz))
        data, indices = data[keep], indices[keep]
    indptr = np.concatenate([[0], np.cumsum(row_nnz)])
    return sp.csr_matrix((data, indices, indptr), (len(row_nnz), n_columns))


def extreme_vertices(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(v, α)`` pairs of eq. 18 that can attain ``max_v α.(v × ṙ)`` for some ṙ.

    For each sign vector α (:data:`SIGNS`) the vertices on the convex hull of their projection
    onto the plane orthogonal to α (α and -α share it); all vertices where that projection is
    degenerate (fewer than 3 points or collinear). Rows ordered α-major.
    """
    vertices = np.asarray(vertices, dtype=float)
    out_v, out_a = [], []
    for alpha in SIGNS:
        keep = np.arange(len(vertices))
        if len(vertices) > 3:
            from scipy.spatial import ConvexHull, QhullError

            axis = alpha / np.linalg.norm(alpha)
            u = np.cross(axis, [1.0, 0.0, 0.0])
            u /= np.linalg.norm(u)
            plane = np.column_stack([vertices @ u, vertices @ np.cross(axis, u)])
            try:
                keep = np.sort(ConvexHull(plane).vertices)
            except QhullError:  # degenerate projection: keep every vertex
                pass
        out_v.append(vertices[keep])
        out_a.append(np.tile(alpha, (len(keep), 1)))
    return np.vstack(out_v), np.vstack(out_a)


@dataclass(frozen=True)
class BoundaryConditions:
    """Initial and final conditions of the plan (SI units, world frame).

    Eq. 11 leaves r̈[0] and k̇_O[0] in no integration constraint: left free, the optimizer spends
    them on a huge acceleration that inflates ε[0]. They are pinned by default (start at rest:
    zero acceleration and zero rate of angular momentum). ``None`` leaves a quantity free.

    Attributes:
        initial_com: r[0] [m] (3,).
        initial_com_velocity: ṙ[0] [m/s].
        initial_com_acceleration: r̈[0] [m/s^2] or None (free).
        initial_k_O: k_O[0] [kg m^2/s].
        initial_k_O_dot: k̇_O[0] [N m] or None (free).
        final_com_velocity: ṙ[N-1] [m/s] (end at rest).
        final_k_O: k_O[N-1] [kg m^2/s] (end at rest).
        final_com: r[N-1] [m] or None (free).
    """

    initial_com: np.ndarray
    initial_com_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    initial_com_acceleration: np.ndarray | None = field(default_factory=lambda: np.zeros(3))
    initial_k_O: np.ndarray = field(default_factory=lambda: np.zeros(3))
    initial_k_O_dot: np.ndarray | None = field(default_factory=lambda: np.zeros(3))
    final_com_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    final_k_O: np.ndarray = field(default_factory=lambda: np.zeros(3))
    final_com: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Convert to float arrays and check shapes and finiteness."""
        for name, _, _ in BOUNDARY_QUANTITIES:
            value = getattr(self, name)
            if value is None:
                continue
            array = np.asarray(value, dtype=float)
            if array.shape != (3,) or not np.all(np.isfinite(array)):
                raise InvalidInputError(
                    f"BoundaryConditions.{name} = {np.asarray(value).tolist()}; expected 3 finite "
                    "numbers (SI units)."
                )
            object.__setattr__(self, name, array)

    def pinned(self) -> list[tuple[str, int, int]]:
        """``(name, knot (0 or -1), variable offset)`` of every pinned (not None) quantity."""
        return [q for q in BOUNDARY_QUANTITIES if getattr(self, q[0]) is not None]

    def to_dict(self) -> dict:
        """Plan-file form (``None`` → ``null``: left free)."""
        return {
            name: None if getattr(self, name) is None else getattr(self, name).tolist()
            for name, _, _ in BOUNDARY_QUANTITIES
        }


#: Every boundary quantity: (field of BoundaryConditions, knot (0 or -1), variable offset).
BOUNDARY_QUANTITIES = (
    ("initial_com", 0, R),
    ("initial_com_velocity", 0, RD),
    ("initial_com_acceleration", 0, RDD),
    ("initial_k_O", 0, K),
    ("initial_k_O_dot", 0, KD),
    ("final_com_velocity", -1, RD),
    ("final_k_O", -1, K),
    ("final_com", -1, R),
)


class CwcProblem:
    """Assembles the CWC planning QP once; data (boundary, weights) can change without rebuild.

    Args:
        schedule: Knots and phases.
        mass: Robot mass m [kg].
        cones: One :class:`ContactWrenchCone` per phase.
        regions: One :class:`ComPolytope` per phase.
        disturbance_points: p_w per knot [m] (N, 3).
        disturbance_norm: Q_w (6, 6).
        boundary: Boundary conditions.
        weights: Objective weights (eq. 23).
        momentum_bound: ``"auto"`` (box reduction when every region is a box), ``"box"`` or
            ``"vertices"`` (literal eq. 18).
        margin_lower_bound: ε_min: every knot must have ``ε >= ε_min`` (eq. 4 when 0).
        gravity: g [m/s^2] (3,).
        relax: Soften the margin lower bound and the CoM region with penalized slacks (one
            ``σ_ε[i] >= 0`` [wrench norm] and one ``σ_r[i] >= 0`` [m] a knot).
        relax_penalty: Penalty on the slacks [1/N and 1/m], large.
        objective: ``"robust"`` (default: worst margin first, regularized; module docstring)
            or ``"paper"`` (eq. 23 exactly, the paper's variables and rows only).
        nominal_com_height: h [m], the CoM height above the stance soles that the robust
            objective prefers; None: the initial CoM's height above the first phase's soles.
    """

    def __init__(
        self,
        schedule: ContactSchedule,
        mass: float,
        cones: Sequence[ContactWrenchCone],
        regions: Sequence[ComPolytope],
        disturbance_points: np.ndarray,
        disturbance_norm: np.ndarray,
        boundary: BoundaryConditions,
        weights: CwcWeights,
        momentum_bound: str = "auto",
        margin_lower_bound: float = 0.0,
        gravity: np.ndarray = GRAVITY,
        relax: bool = False,
        relax_penalty: float = 1e4,
        objective: str = "robust",
        nominal_com_height: float | None = None,
        momentum_linearization: tuple[np.ndarray, np.ndarray] | None = None,
    ):
        """Assemble the sparse matrices (see the class docstring for the arguments)."""
        n = schedule.n_knots
        if objective not in OBJECTIVES:
            raise InvalidInputError(
                f"objective = {objective!r}; expected one of {', '.join(OBJECTIVES)} "
                "('paper' is eq. 23 exactly)."
            )
        if nominal_com_height is not None and not (
            np.isfinite(nominal_com_height) and nominal_com_height > 0
        ):
            raise InvalidInputError(
                f"nominal_com_height = {nominal_com_height} m; expected a height > 0 of the CoM "
                "above the soles (e.g. Humanoid.nominal_com_height), or None."
            )
        if len(cones) != len(schedule.phases) or len(regions) != len(schedule.phases):
            raise InvalidInputError(
                f"{len(cones)} cones and {len(regions)} regions for {len(schedule.phases)} "
                "phases; expected one of each per phase."
            )
        points = np.asarray(disturbance_points, float)
        if points.shape != (n, 3) or not np.all(np.isfinite(points)):
            raise InvalidInputError(
                f"disturbance points have shape {points.shape}; expected ({n}, 3)."
            )
        if not np.isfinite(mass) or mass <= 0:
            raise InvalidInputError(f"mass = {mass} kg; expected > 0.")
        if momentum_bound not in ("auto", "box", "vertices"):
            raise InvalidInputError(
                f"momentum_bound = {momentum_bound!r}; expected 'auto', 'box' or 'vertices'."
            )
        ellipsoids = [isinstance(region, ComEllipsoid) for region in regions]
        if any(ellipsoids) and not all(ellipsoids):
            raise InvalidInputError(
                "CoM regions mix ellipsoids and polytopes; use one kind for the whole schedule."
            )
        self.ellipsoid = bool(ellipsoids) and all(ellipsoids)
        all_boxes = not self.ellipsoid and all(region.is_box for region in regions)
        if momentum_bound == "box" and not all_boxes:  # ellipsoids: eq. 22, always
            raise InvalidInputError("momentum_bound='box' needs axis-aligned box CoM regions.")
        self.reduced = all_boxes if momentum_bound == "auto" else momentum_bound == "box"
        self.linearization = None
        if momentum_linearization is not None:
            if self.ellipsoid:
                raise InvalidInputError(
                    "momentum_linearization needs polytope CoM regions (the ellipsoid bound, "
                    "eq. 22, has its own auxiliaries); use a polytope region."
                )
            about = [np.asarray(x, dtype=float) for x in momentum_linearization]
            if len(about) != 2 or any(
                x.shape != (n, 3) or not np.all(np.isfinite(x)) for x in about
            ):
                raise InvalidInputError(
                    "momentum_linearization must be (r̄, ṙ̄), two finite (N, 3) arrays [m, m/s] "
                    f"with N = {n} knots (e.g. a previous plan's r and rd)."
                )
            self.linearization = (about[0].copy(), about[1].copy())
            self.reduced = False
        self.schedule = schedule
        self.mass = float(mass)
        self.gravity = np.asarray(gravity, float)
        self.cones = list(cones)
        self.regions = list(regions)
        self.disturbance_points = points
        self.disturbance_norm = np.asarray(disturbance_norm, float)
        self.margin_lower_bound = float(margin_lower_bound)
        self.relax = relax
        self.relax_penalty = relax_penalty
        self.objective = objective
        self.robust = objective == "robust"
        self.nominal_com_height = None if nominal_com_height is None else float(nominal_com_height)
        aux = 6 if self.reduced else (4 if self.ellipsoid else 0)
        offset = PAPER_VARIABLES_PER_KNOT + aux
        # z (1), j (3), and j_k (3) only with a momentum_rate_change weight: see the module
        # docstring (each auxiliary in an equality is a link variable of knot-ipm's Schur
        # complement, whose cost grows with their cube)
        self._with_jerk = self.robust and weights.com_jerk > 0
        self._with_kd_change = self.robust and weights.momentum_rate_change > 0
        if self.robust:
            self._z = offset
            offset += 1
        if self._with_jerk:
            self._jerk = offset
            offset += 3
        if self._with_kd_change:
            self._kd_change = offset
            offset += 3
        self._eps_slack = offset
        self._region_slack = offset + 1
        self.block = offset + (2 if relax else 0)
        self.n_knots = n
        self.n_variables = n * self.block
        self._support = np.array([p.support_center for p in schedule.phases])[
            schedule.phase_of_knot]
        self._build_structure({name for name, _, _ in boundary.pinned()}, boundary)
        self.update(boundary=boundary, weights=weights)

    # ------------------------------------------------------------------ indices
    def index(self, offset: int, knots=None) -> np.ndarray:
        """Variable indices of ``offset`` (e.g. ``EPS``) at ``knots`` (all by default)."""
        knots = np.arange(self.n_knots) if knots is None else np.asarray(knots)
        return knots * self.block + offset

    def indices3(self, offset: int) -> np.ndarray:
        """(N, 3) indices of a 3-vector variable (``R``, ``RD``, ``RDD``, ``K``, ``KD``)."""
        return self.index(offset)[:, None] + np.arange(3)

    @property
    def n_paper_variables(self) -> int:
        """The paper's variable count, 17 N."""
        return PAPER_VARIABLES_PER_KNOT * self.n_knots

    @property
    def n_auxiliary_variables(self) -> int:
        """Auxiliary variables of the exact reformulation (and relaxation slacks)."""
        return self.n_variables - self.n_paper_variables

    # ------------------------------------------------------------------ assembly
    def _build_structure(self, pinned: set[str], boundary: BoundaryConditions) -> None:
        """Assemble A, b, G, h (the boundary rows of the ``pinned`` quantities only)."""
        equality = self._integration_rows()
        if self.robust:
            equality = _stacked_csr([equality, self._robust_link_rows(boundary)],
                                    self.n_variables)
        # boundary rows (one entry each; values filled by update()), then A in CSC
        self._boundary_slices = []
        row = equality.shape[0]
        columns = []
        for name, knot, offset in BOUNDARY_QUANTITIES:
            if name in pinned:
                columns.append(self.index(offset, [knot % self.n_knots])[0] + np.arange(3))
                self._boundary_slices.append((name, slice(row, row + 3)))
                row += 3
        columns = np.concatenate(columns).astype(np.int32) if columns else np.zeros(0, np.int32)
        after = equality.indptr[-1] + 1 + np.arange(len(columns))  # one entry a boundary row
        self.A = sp.csr_matrix(
            (
                np.concatenate([equality.data, np.ones(len(columns))]),
                np.concatenate([equality.indices, columns]),
                np.concatenate([equality.indptr, after]),
            ),
            (row, self.n_variables),
        ).tocsc()
        self.b = np.zeros(self.A.shape[0])

        blocks = {"margin": self._margin_rows()}
        if self.ellipsoid:
            self.soc = self._ellipsoid_cones()
            blocks["momentum_bound"] = self._ellipsoid_rows
        else:
            self.soc = None
            blocks["com_region"] = self._region_rows()
            if self.linearization is not None:
                blocks["momentum_bound"] = self._momentum_rows_linearized()
            elif self.reduced:
                blocks["momentum_bound"] = self._momentum_rows_box()
            else:
                blocks["momentum_bound"] = self._momentum_rows_vertices()
        if self.relax:
            blocks["margin_floor"] = self._margin_floor_rows()
        if self.robust:
            blocks["worst_margin"] = self._worst_margin_rows()
        # CSR: the rows are built row-wise; backends that want CSC convert (PIQP, Clarabel)
        self.G = _stacked_csr([blk[0] for blk in blocks.values()], self.n_variables)
        self.h = np.concatenate([blk[1] for blk in blocks.values()])
        # the bound rows' k_O coefficients, for the momentum reference (right-hand side only)
        # each block's rows of G (data-only updates move their right-hand side)
        ends = np.cumsum([blk[0].shape[0] for blk in blocks.values()])
        block_rows = {name: slice(end - blk[0].shape[0], end)
                for (name, blk), end in zip(blocks.items(), ends, strict=True)}
        self._bound_rows = block_rows["momentum_bound"]
        self._bound_h = self.h[self._bound_rows].copy()
        self._bound_k = self.G[self._bound_rows][:, self.indices3(K).ravel()].tocsr()
        self.momentum_reference = None
        self._floor_rows = block_rows.get("margin_floor")
        self.row_counts = {"integration": 9 * (self.n_knots - 1),
                           "boundary": row - equality.shape[0]}
        if self.robust:
            self.row_counts["robust_links"] = (
                1 + 3 * self._with_jerk + 3 * self._with_kd_change) * (self.n_knots - 1)
        self.row_counts.update({name: blk[0].shape[0] for name, blk in blocks.items()})
        if self.soc is not None:
            self.row_counts["second_order_cones"] = self.soc[0].shape[0]
        self.x_lb = np.full(self.n_variables, -np.inf)
        self.x_ub = np.full(self.n_variables, np.inf)
        if self.relax:
            self.x_lb[self.index(self._eps_slack)] = 0.0
            self.x_lb[self.index(self._region_slack)] = 0.0
        else:
            self.x_lb[self.index(EPS)] = self.margin_lower_bound
        self._rdd = self.indices3(RDD).ravel()

    def _robust_link_rows(self, boundary: BoundaryConditions) -> sp.csr_matrix:
        """Robust objective: 7 equality rows an interval (all = 0; CSR, fixed pattern).

        ``z[i+1] - z[i] = 0``, ``j[i+1] - r̈[i+1] + r̈[i] = 0`` and
        ``j_k[i+1] - g[i+1] + g[i] = 0`` with ``g[i] = k̇_O[i] - m r̄[i] × r̈[i]``, the rate of
        the centroidal angular momentum ``k̇_G = k̇_O - m r × r̈`` linearized at the CoM targets
        r̄ (:meth:`com_targets`): penalizing the change of k̇_O itself would ask
        k̇_G to cancel ``m r × r̈`` at every start and switch (a 3 kg m²/s pitch swing in the
        first 0.1 s of Talos's walk).
        """
        n, nxt = self.n_knots, self.block
        offsets = [[nxt + self._z, self._z]]
        values = [np.tile([1.0, -1.0], (n - 1, 1))]
        if self._with_jerk:
            for axis in range(3):
                offsets.append([nxt + self._jerk + axis, nxt + RDD + axis, RDD + axis])
                values.append(np.tile([1.0, -1.0, 1.0], (n - 1, 1)))
        if self._with_kd_change:
            m_skew = self.mass * np.array([skew(p) for p in self.com_targets(boundary)])
            for axis in range(3):
                others = [b for b in range(3) if b != axis]
                offsets.append([nxt + self._kd_change + axis, nxt + KD + axis, KD + axis]
                               + [nxt + RDD + b for b in others] + [RDD + b for b in others])
                ones = np.ones(n - 1)
                values.append(np.column_stack(
                    [ones, -ones, ones]
                    + [m_skew[1:, axis, b] for b in others]
                    + [-m_skew[:-1, axis, b] for b in others]))
        widths = [len(o) for o in offsets]
        columns = np.concatenate(offsets)[None, :] + self.block * np.arange(n - 1)[:, None]
        data = np.concatenate(values, axis=1).ravel()
        indptr = np.concatenate([[0], np.cumsum(np.tile(widths, n - 1))])
        return sp.csr_matrix(
            (data, columns.ravel().astype(np.int32), indptr.astype(np.int32)),
            (len(offsets) * (n - 1), self.n_variables),
        )

    def _worst_margin_rows(self):
        """Robust objective: ``z[i] - ε[i] <= 0`` at every knot (z: the walk's smallest margin)."""
        return _tiled_csr(np.zeros(self.n_knots, dtype=int), np.ones(1, dtype=int),
                          np.array([[1.0, -1.0]]), np.array([self._z, EPS]), self.block,
                          self.n_variables, np.zeros(1))

    def _integration_rows(self) -> sp.csr_matrix:
        """Eq. 11 for i = 0..N-2: 9 rows an interval, all equal to 0 (CSR, fixed pattern)."""
        n, dt = self.n_knots, np.asarray(self.schedule.dt, dtype=float)
        ones = np.ones(n - 1)
        entries = []  # (row in the interval, column offset from knot i, value per interval)
        nxt = self.block  # the next knot's variables
        for axis in range(3):
            # ṙ[i+1] - ṙ[i] - r̈[i+1] dt[i] = 0
            entries += [(axis, nxt + RD + axis, ones), (axis, RD + axis, -ones),
                        (axis, nxt + RDD + axis, -dt)]
        for axis in range(3):
            # r[i+1] - r[i] - (ṙ[i] + ṙ[i+1]) dt[i] / 2 = 0
            entries += [(3 + axis, nxt + R + axis, ones), (3 + axis, R + axis, -ones),
                        (3 + axis, RD + axis, -0.5 * dt), (3 + axis, nxt + RD + axis, -0.5 * dt)]
        for axis in range(3):
            # k_O[i+1] - k_O[i] - k̇_O[i+1] dt[i] = 0
            entries += [(6 + axis, nxt + K + axis, ones), (6 + axis, K + axis, -ones),
                        (6 + axis, nxt + KD + axis, -dt)]
        # entries are listed row by row: 3, 3, 3, 4, 4, 4, 3, 3, 3 a row
        values = np.stack([value for _, _, value in entries], axis=1)  # (N - 1, 30)
        offsets = np.array([offset for _, offset, _ in entries], dtype=np.int32)
        columns = offsets + self.block * np.arange(n - 1, dtype=np.int32)[:, None]
        indptr = np.concatenate([[0], np.cumsum(np.tile([3, 3, 3, 4, 4, 4, 3, 3, 3], n - 1))])
        return sp.csr_matrix(
            (values.ravel(), columns.ravel(), indptr.astype(np.int32)),
            (9 * (n - 1), self.n_variables),
        )

    def _margin_groups(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ā (eq. 8) once for every distinct (phase, p_w).

        Returns ``(group of every knot, rows of every group, stacked ā (rows, 6))``.
        """
        phase = self.schedule.phase_of_knot
        keys, group = np.unique(
            np.column_stack([phase, self.disturbance_points]), axis=0, return_inverse=True
        )
        facets = [self.cones[int(key[0])].facets for key in keys]
        counts = np.array([len(a) for a in facets])
        a = np.vstack(facets)
        p_w = np.repeat(keys[:, 1:], counts, axis=0)
        # ā = -a / sqrt(a^T T Q^-1 T^T a), with T^T a = [a_f + a_τ × p ; a_τ] (eq. 6)
        t = a[:, 3:]  # a_τ × p, written out (np.cross is slow on small arrays)
        cross = np.column_stack([t[:, 1] * p_w[:, 2] - t[:, 2] * p_w[:, 1],
                                 t[:, 2] * p_w[:, 0] - t[:, 0] * p_w[:, 2],
                                 t[:, 0] * p_w[:, 1] - t[:, 1] * p_w[:, 0]])
        transformed = np.hstack([a[:, :3] + cross, t])
        q_inverse = np.linalg.inv(self.disturbance_norm)
        scale = np.sqrt(((transformed @ q_inverse) * transformed).sum(axis=1))
        return group.ravel(), counts, -a / scale[:, None]

    def margin_vectors_per_row(self) -> tuple[np.ndarray, np.ndarray]:
        """(knot of every margin row, ā of every row (rows, 6)), eq. 8, vectorized over rows.

        ā depends on the knot's phase (its facets) and disturbance point only: it is computed
        once for every distinct (phase, p_w), then gathered row by row.
        """
        group, counts, abar = self._margin_groups()
        knots, picked = _stacked_rows(counts, group)
        return knots, abar[picked]

    def _margin_rows(self):
        """Eq. 10: ``ε - ā_f.(m r̈) - ā_τ.(k̇_O + (m g) × ... r) <= -m ā_f.g`` per facet."""
        group, counts, abar = self._margin_groups()
        m, weight = self.mass, self.mass * self.gravity
        # wrench = [m r̈ - m g ; k̇_O - r × m g] and -r × (m g) = skew(m g) r, so the row is
        # ε - m ā_f.r̈ - ā_τ.k̇_O - ā_τ.(skew(m g) r) <= -m ā_f.g, and
        # -ā_τ.(skew(m g) r) = (skew(m g) ā_τ).r because skew(m g)^T = -skew(m g).
        # Coefficients once per (phase, p_w), tiled over its knots
        values = np.hstack([
            np.ones((len(abar), 1)), -m * abar[:, :3], -abar[:, 3:], abar[:, 3:] @ skew(weight).T,
        ])
        offsets = np.concatenate([[EPS], RDD + np.arange(3), KD + np.arange(3), R + np.arange(3)])
        return _tiled_csr(group, counts, values, offsets, self.block, self.n_variables,
                          -m * abar[:, :3] @ self.gravity)

    def _ellipsoid_cones(self):
        """Eqs. 19 and 22 as second-order cones ``g - F x ∈ SOC(4)``, 5 a knot (+ 8 rows).

        Region (eq. 19) with ``Q = L L^T``: ``|L^T (r - c)| <= 1`` (``+ σ_r`` when relaxed).
        Momentum bound (eq. 22) for each of the 8 sign vectors α, with ``W = L^{-1}``
        (``W^T W = Q^{-1}``): ``|m W [α]× ṙ| <= s - α.k_O - m α.(ṙ × c)``, and
        ``α.(ṙ × c) = (c × α).ṙ``.
        """
        n = self.n_knots
        phase = self.schedule.phase_of_knot
        centers = np.array([region.center for region in self.regions])[phase]  # (N, 3)
        lowers = np.array([np.linalg.cholesky(region.Q) for region in self.regions])[phase]
        inverses = np.linalg.inv(lowers)  # W per knot (N, 3, 3)
        knots = np.arange(n)
        rows, cols, vals = [], [], []
        g_parts, dims = [], []
        row = 0
        # region cones: row 0: t = 1 (+ σ_r); rows 1-3: u = L^T r - L^T c  (F = -L^T)
        r_cols = self.index(R, knots)[:, None] + np.arange(3)
        block_rows = row + 4 * knots
        if self.relax:
            rows.append(block_rows)
            cols.append(self.index(self._region_slack, knots))
            vals.append(-np.ones(n))
        for a in range(3):
            for b in range(3):
                rows.append(block_rows + 1 + a)
                cols.append(r_cols[:, b])
                vals.append(-lowers[:, b, a])  # (L^T)[a, b] = L[b, a]
        g_region = np.zeros((n, 4))
        g_region[:, 0] = 1.0
        g_region[:, 1:] = -np.einsum("nba,nb->na", lowers, centers)
        g_parts.append(g_region.ravel())
        dims += [4] * n
        row += 4 * n
        # momentum cones: |m W [α]× ṙ| is the same for α and -α (SIGNS[7 - j] = -SIGNS[j]), so
        # 4 cones bound it by auxiliaries t_j [kg m^2/s], then 8 linear rows give eq. 22 exactly:
        # α.k_O + m (c × α).ṙ + t_j(α) - s <= 0 (minimizing s makes each binding t_j its norm).
        rd_cols = self.index(RD, knots)[:, None] + np.arange(3)
        k_cols = self.index(K, knots)[:, None] + np.arange(3)
        aux = PAPER_VARIABLES_PER_KNOT
        for j in range(4):
            block_rows = row + 4 * knots
            rows.append(block_rows)  # t = t_j  →  F_t = -1 on t_j
            cols.append(self.index(aux + j, knots))
            vals.append(-np.ones(n))
            matrix = -self.mass * inverses @ skew(SIGNS[j])  # u = m W [α]× ṙ  →  F_u = -m W [α]×
            for a in range(3):
                for b in range(3):
                    rows.append(block_rows + 1 + a)
                    cols.append(rd_cols[:, b])
                    vals.append(matrix[:, a, b])
            g_parts.append(np.zeros(4 * n))
            dims += [4] * n
            row += 4 * n
        lin_rows, lin_cols, lin_vals = [], [], []
        for k, alpha in enumerate(SIGNS):
            r_index = k + 8 * knots
            coefficient = self.mass * np.cross(centers, alpha)
            for a in range(3):
                lin_rows += [r_index, r_index]
                lin_cols += [k_cols[:, a], rd_cols[:, a]]
                lin_vals += [np.full(n, alpha[a]), coefficient[:, a]]
            lin_rows += [r_index, r_index]
            lin_cols += [self.index(aux + (k if k < 4 else 7 - k), knots), self.index(S, knots)]
            lin_vals += [np.ones(n), -np.ones(n)]
        self._ellipsoid_rows = (
            sp.csc_matrix(
                (np.concatenate(lin_vals), (np.concatenate(lin_rows), np.concatenate(lin_cols))),
                (8 * n, self.n_variables),
            ),
            np.zeros(8 * n),
        )
        f_matrix = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            (row, self.n_variables),
        )
        f_matrix.eliminate_zeros()
        return f_matrix, np.concatenate(g_parts), dims

    def _margin_floor_rows(self):
        """Relaxed eq. 4: ``-ε[i] - σ_ε[i] <= -ε_min`` (only with ``relax=True``)."""
        return _tiled_csr(np.zeros(self.n_knots, dtype=int), np.ones(1, dtype=int),
                          -np.ones((1, 2)), np.array([EPS, self._eps_slack]), self.block,
                          self.n_variables, np.full(1, -self.margin_lower_bound))

    def _region_rows(self):
        """Eq. 14: ``A_r r[i] <= b_r`` for the region of every knot's phase."""
        a = np.vstack([region.A for region in self.regions])
        b = np.concatenate([region.b for region in self.regions])
        counts = np.array([len(region.b) for region in self.regions])
        offsets = R + np.arange(3)
        if self.relax:  # A r - σ_r ||A_row|| <= b
            a = np.hstack([a, -np.linalg.norm(a, axis=1, keepdims=True)])
            offsets = np.append(offsets, self._region_slack)
        return _tiled_csr(self.schedule.phase_of_knot, counts, a, offsets, self.block,
                          self.n_variables, b)

    def _momentum_rows_vertices(self):
        """Eq. 18: ``α.k_O - m α.(v_j × ṙ) - s <= 0`` for 8 α and the vertices v_j that count.

        ``α.(v × ṙ) = v.(ṙ × α)`` and ``ṙ × α`` is orthogonal to α, so the maximum over the
        region's vertices depends only on their projection onto the plane orthogonal to α: a
        vertex inside the projected hull never attains it, and its row is dropped (exact; on the
        derived regions' 20-vertex polytopes about half the rows, :func:`extreme_vertices`).
        """
        pairs = [extreme_vertices(region.vertices) for region in self.regions]
        counts = np.array([len(vertex) for vertex, _ in pairs])
        vertex = np.vstack([vertex for vertex, _ in pairs])
        alpha = np.vstack([alpha for _, alpha in pairs])
        # α.(v × ṙ) = ṙ.(α × v), so the ṙ coefficient of -m α.(v × ṙ) is m (v × α)
        values = np.hstack([alpha, self.mass * np.cross(vertex, alpha), -np.ones((len(alpha), 1))])
        offsets = np.concatenate([K + np.arange(3), RD + np.arange(3), [S]])
        return _tiled_csr(self.schedule.phase_of_knot, counts, values, offsets, self.block,
                          self.n_variables, np.zeros(len(alpha)))

    def _momentum_rows_linearized(self):
        """S bounds ``|k_G - k_ref|_1`` with k_G linearized at ``(r̄, ṙ̄)`` (8 rows a knot).

        ``k_G = k_O - m r × ṙ ≈ k_O - m (r̄ × ṙ + r × ṙ̄ - r̄ × ṙ̄)`` (first order at the
        previous plan's CoM and velocity, error ``m (r - r̄) × (ṙ - ṙ̄)``), so for every α::

            α.k_O - m (α × r̄).ṙ - m (ṙ̄ × α).r - s <= α.k_ref - m α.(r̄ × ṙ̄)

        Unlike eq. 18 this is not an upper bound over the whole CoM region, but it is tight: the
        vertex bound exceeds |k_G - k_ref|_1 by up to ``m |r - v| |ṙ|`` (3-4 kg m²/s on a walk's
        region), too loose to hold k_G to a reference.
        """
        n = self.n_knots
        r_bar, rd_bar = self.linearization
        alpha = np.tile(SIGNS, (n, 1))  # (8 N, 3), knot-major
        r_rows = np.repeat(r_bar, len(SIGNS), axis=0)
        rd_rows = np.repeat(rd_bar, len(SIGNS), axis=0)
        # α.(r̄ × ṙ) = ṙ.(α × r̄) and α.(r × ṙ̄) = r.(ṙ̄ × α)
        values = np.hstack([alpha, -self.mass * np.cross(alpha, r_rows),
                            -self.mass * np.cross(rd_rows, alpha), -np.ones((len(alpha), 1))])
        offsets = np.concatenate([K + np.arange(3), RD + np.arange(3), R + np.arange(3), [S]])
        rhs = -self.mass * np.einsum("ij,ij->i", alpha, np.cross(r_rows, rd_rows))
        return _tiled_csr(np.arange(n), np.full(n, len(SIGNS)), values, offsets, self.block,
                          self.n_variables, rhs)

    def _momentum_rows_box(self):
        """Eq. 18 reduced exactly for an axis-aligned box (centre c, half sizes h).

        ``max_{r in box} α.(k_O - m r × ṙ) = α.k_O + m (c × α).ṙ + m Σ_d h_d |(α × ṙ)_d|`` and
        ``|(α × ṙ)_d| = |ṙ_{d+2} - σ_d ṙ_{d+1}|`` with ``σ_d = α_{d+1} α_{d+2}`` (indices mod 3).
        Six auxiliary ``u[d, σ] >= |ṙ_{d+2} - σ ṙ_{d+1}|`` (12 rows) and 8 rows
        ``α.k_O + m (c × α).ṙ + m Σ_d h_d u[d, σ_d(α)] - s <= 0`` give the same bound exactly:
        minimizing s drives every active u to its absolute value.
        """
        centers = np.array([region.box_center for region in self.regions])  # (phases, 3)
        halves = np.array([region.box_half_sizes for region in self.regions])
        n_phases = len(centers)
        aux = PAPER_VARIABLES_PER_KNOT
        cols, vals = [], []  # entries row by row: column offsets in a knot, values per phase
        # 12 rows a knot: ±(ṙ_{d+2} - σ ṙ_{d+1}) - u[d, σ] <= 0
        for d in range(3):
            for k, sigma in enumerate((1.0, -1.0)):
                for sign in (1.0, -1.0):
                    cols += [RD + (d + 2) % 3, RD + (d + 1) % 3, aux + 2 * d + k]
                    vals += [np.full(n_phases, sign), np.full(n_phases, -sign * sigma),
                             np.full(n_phases, -1.0)]
        # 8 rows a knot
        for alpha in SIGNS:
            coefficient = self.mass * np.cross(centers, alpha)  # (phases, 3) on ṙ
            for axis in range(3):
                cols += [K + axis, RD + axis]
                vals += [np.full(n_phases, alpha[axis]), coefficient[:, axis]]
            for d in range(3):
                sigma = alpha[(d + 1) % 3] * alpha[(d + 2) % 3]
                cols.append(aux + 2 * d + (0 if sigma > 0 else 1))
                vals.append(self.mass * halves[:, d])
            cols.append(S)
            vals.append(np.full(n_phases, -1.0))
        # the entries were listed row by row, 3 a row then 10 a row: 20 rows of width 10 a
        # phase (the zero padding is dropped), tiled over the phase's knots
        per_row = np.stack(vals, axis=1)  # (phases, 164)
        values = np.zeros((n_phases, 20, 10))
        values[:, :12, :3] = per_row[:, :36].reshape(n_phases, 12, 3)
        values[:, 12:, :] = per_row[:, 36:].reshape(n_phases, 8, 10)
        offsets = np.zeros((20, 10), dtype=int)
        offsets[:12, :3] = np.reshape(cols[:36], (12, 3))
        offsets[12:, :] = np.reshape(cols[36:], (8, 10))
        return _tiled_csr(self.schedule.phase_of_knot, np.full(n_phases, 20),
                          values.reshape(-1, 10), np.tile(offsets, (n_phases, 1)), self.block,
                          self.n_variables, np.zeros(20 * n_phases))

    # ------------------------------------------------------------------ data
    def update(
        self, boundary: BoundaryConditions | None = None, weights: CwcWeights | None = None
    ) -> None:
        """Change boundary conditions and/or weights without rebuilding the matrices.

        The set of pinned quantities (which entries are ``None``) is part of the structure; to
        change it, build a new problem.
        """
        if boundary is not None:
            pinned = {name for name, _, _ in boundary.pinned()}
            if hasattr(self, "boundary"):
                old = {name for name, _, _ in self.boundary.pinned()}
                if pinned != old:
                    raise InvalidInputError(
                        f"the pinned boundary quantities changed ({sorted(old)} → "
                        f"{sorted(pinned)}); "
                        "build a new CwcProblem for a different structure."
                    )
            else:  # the structure was built for this set (_build_structure)
                self._pinned_names = pinned
            for name, rows in self._boundary_slices:  # the pinned quantities' rows
                self.b[rows] = getattr(boundary, name)
            self.boundary = boundary
        if weights is not None:
            if not isinstance(weights, CwcWeights):
                raise InvalidInputError(
                    f"weights = {weights!r}; expected a CwcWeights (e.g. CwcWeights(margin=2))."
                )
            if self.robust and (
                (weights.momentum_rate_change > 0) != self._with_kd_change
                or (weights.com_jerk > 0) != self._with_jerk
            ):
                raise InvalidInputError(
                    f"com_jerk = {weights.com_jerk}, momentum_rate_change = "
                    f"{weights.momentum_rate_change}: turning such a term "
                    "on or off changes the QP's structure; build a new CwcProblem (CwcPlanner "
                    "does so by itself)."
                )
            self.weights = weights
        if weights is None and not (self.robust and boundary is not None):
            return
        weights = self.weights
        self._cost(weights)
        self.c[self.index(EPS)] = -weights.margin
        self.c[self.index(S)] = weights.momentum
        if self.relax:
            self.c[self.index(self._eps_slack)] = self.relax_penalty
            self.c[self.index(self._region_slack)] = self.relax_penalty

    def set_margin_floor(self, floor: float) -> None:
        """Every knot's margin must reach ``floor`` [wrench norm] (eq. 4 when 0): data only.

        Raises:
            InvalidInputError: a floor that is not finite.
        """
        if isinstance(floor, bool) or not np.isfinite(floor):
            raise InvalidInputError(f"margin floor = {floor!r}; expected a finite margin.")
        if self.relax:
            self.h[self._floor_rows] = -float(floor)
        else:
            self.x_lb[self.index(EPS)] = float(floor)

    def set_momentum_reference(self, reference) -> None:
        """Bound ``|k_G - k_ref|_1`` instead of ``|k_G|_1`` (eq. 18 / 22 with k_O - k_ref).

        Args:
            reference: k_ref [kg m^2/s] (N, 3), e.g. the centroidal angular momentum that the
                whole-body motion produces by itself
                (:func:`~wholebody_cwc.wholebody.natural_momentum.natural_momentum`); None: 0
                (the paper's bound).

        Raises:
            InvalidInputError: not a finite (N, 3) array.
        """
        if reference is None:
            self.h[self._bound_rows] = self._bound_h
            self.momentum_reference = None
            return
        value = np.asarray(reference, dtype=float)
        if value.shape != (self.n_knots, 3) or not np.all(np.isfinite(value)):
            raise InvalidInputError(
                f"momentum reference has shape {value.shape}; expected ({self.n_knots}, 3) "
                "finite values [kg m^2/s], one k_G a knot (or None)."
            )
        self.h[self._bound_rows] = self._bound_h + self._bound_k @ value.ravel()
        self.momentum_reference = value.copy()

    def com_targets(self, boundary: BoundaryConditions | None = None) -> np.ndarray:
        """The robust objective's CoM target per knot [m] (N, 3): ``c[i] + (0, 0, h)``.

        c[i] is the centre of knot i's stance soles and h the nominal CoM height (without one,
        the initial CoM's height above the first soles, from ``boundary``; default the
        current boundary conditions). The ``j_k`` rows linearize k̇_G at these points, taken
        from the boundary the QP was built with.
        """
        boundary = boundary if boundary is not None else self.boundary
        h = self.nominal_com_height
        if h is None:
            h = float(boundary.initial_com[2] - self._support[0, 2])
        return self._support + np.array([0.0, 0.0, h])

    @property
    def objective_constant(self) -> float:
        """The constant that the QP's objective leaves out (the robust objective's targets)."""
        if not self.robust:
            return 0.0
        w = self.weights
        target = self.com_targets()
        return float(w.com_centering * np.sum(target[:, :2] ** 2)
                     + w.com_height * np.sum(target[:, 2] ** 2))

    def _cost(self, weights: CwcWeights) -> None:
        """P (diagonal, CSC) and c, but for the ε, s and slack entries of c.

        Eq. 23's c_r̈ on r̈; the robust objective adds its CoM targets on r and the difference
        variables' weights (module docstring).
        """
        diagonal = np.zeros(self.n_variables)
        diagonal[self._rdd] = 2.0 * weights.com_acceleration
        self.c = np.zeros(self.n_variables)
        if self.robust:
            r = self.indices3(R)
            quadratic = np.array(
                [weights.com_centering, weights.com_centering, weights.com_height]
            )
            diagonal[r] = 2.0 * quadratic
            if self._with_jerk:
                diagonal[self.indices3(self._jerk)] = 2.0 * weights.com_jerk
            if self._with_kd_change:
                diagonal[self.indices3(self._kd_change)] = 2.0 * weights.momentum_rate_change
            self.c[r] = -2.0 * quadratic * self.com_targets()
            self.c[self.index(self._z)] = -weights.worst_margin
        columns = np.flatnonzero(diagonal)
        self.P = sp.csc_matrix(
            (diagonal[columns], columns.astype(np.int32),
             np.searchsorted(columns, np.arange(self.n_variables + 1)).astype(np.int32)),
            (self.n_variables, self.n_variables),
        )

    def qp(self) -> QpProblem:
        """The assembled QP (shares arrays with this builder)."""
        return QpProblem(
            self.P, self.c, self.A, self.b, self.G, self.h, self.x_lb, self.x_ub, self.soc,
            self.block,
        )

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Split a solution vector into named per-knot arrays (SI units)."""
        out = {
            name: x[self.indices3(offset)]
            for name, offset in (("r", R), ("rd", RD), ("rdd", RDD), ("k_O", K), ("k_O_dot", KD))
        }
        out["margin"] = x[self.index(EPS)]
        out["s"] = x[self.index(S)]
        if self.robust:
            out["worst_margin"] = x[self.index(self._z)]
        if self.relax:
            out["margin_slack"] = x[self.index(self._eps_slack)]
            out["region_slack"] = x[self.index(self._region_slack)]
        return out
