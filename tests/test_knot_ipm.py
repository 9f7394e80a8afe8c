"""The knot-banded interior point (``solver="knot-ipm"``), checked against independent solvers."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from hypothesis import given, settings
from hypothesis import strategies as st
from test_cwc_planner import tilted_schedule

from wholebody_cwc import BoundaryConditions, CwcPlanner, CwcWeights, PlanningError, SolverError
from wholebody_cwc.solvers.base import QpProblem, finite_bound_entries
from wholebody_cwc.solvers.clarabel_ import ClarabelBackend
from wholebody_cwc.solvers.knot_ipm import KnotBandedQp, KnotIpmBackend, KnotStructureError
from wholebody_cwc.solvers.piqp_ import PiqpBackend


def test_structured_kkt_solve_equals_a_sparse_direct_solve(walk):
    """Schur complement on eq. 11 + per-knot Cholesky == scipy's LU of the assembled system."""
    planner, boundary = walk
    qp = planner.problem(boundary, CwcWeights()).qp()
    structure = KnotBandedQp(qp)
    rng = np.random.default_rng(0)
    d = rng.uniform(0.1, 10.0, structure.m)
    rho, delta = 1e-6, 1e-9
    structure.factor(d, rho, delta, 1e-15)
    rx = rng.standard_normal(structure.n)
    ry = np.where(structure.pad.ravel(), 0.0, rng.standard_normal(structure.A.shape[0]))
    dx, dy = structure.kkt(rx, ry)
    # the same system assembled and solved directly (pinned variables: identity rows)
    G = structure.matrix()
    H = (structure.P + G.T @ sp.diags(d) @ G + rho * sp.eye(structure.n)).tolil()
    A = structure.A.tolil()
    for j in np.flatnonzero(structure.fixed):
        H[j, :] = 0.0
        H[:, j] = 0.0
        H[j, j] = 1.0
        A[:, j] = 0.0
    K = sp.bmat([[H.tocsr(), A.T.tocsr()], [A.tocsr(), -delta * sp.eye(A.shape[0])]]).tocsc()
    rhs = np.concatenate([np.where(structure.fixed, 0.0, rx), ry])
    expected = spla.spsolve(K, rhs)
    np.testing.assert_allclose(dx, expected[: structure.n], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(dy, expected[structure.n :], rtol=1e-7, atol=1e-9)


def test_row_templates_reproduce_the_inequality_rows(walk):
    """Knots of a phase share one template: the products equal the problem's own rows."""
    planner, boundary = walk
    qp = planner.problem(boundary, CwcWeights()).qp()
    structure = KnotBandedQp(qp)
    assert len(structure.groups) <= 3 * len(planner.schedule.phases)  # one a component a phase
    cols, vals, _ = finite_bound_entries(qp)
    bounds = sp.csr_matrix((vals, (np.arange(len(cols)), cols)), (len(cols), qp.n_variables))
    rows = sp.vstack([qp.G, bounds]).tocsr()[structure.row_order]
    expected = sp.diags(1.0 / structure.row_norm) @ rows
    x = np.random.default_rng(1).standard_normal(qp.n_variables)
    z = np.random.default_rng(2).standard_normal(structure.m)
    permuted = np.empty(qp.n_variables)
    permuted[structure.new_col] = x
    np.testing.assert_allclose(structure.g_times(permuted), expected @ x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(structure.original(structure.gt_times(z)), expected.T @ z,
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("relax", [False, True])
def test_same_optimum_as_piqp_on_the_planning_qp(walk, relax):
    planner, boundary = walk
    ours = planner.plan(boundary, solver="knot-ipm", relax=relax)
    piqp = planner.plan(boundary, solver="piqp", relax=relax)
    assert ours.solver["raw_status"] == "knot-ipm: solved"
    assert ours.solver["objective"] == pytest.approx(piqp.solver["objective"], rel=1e-7)
    np.testing.assert_allclose(ours.r, piqp.r, atol=1e-5)


def test_integration_residuals_margins_and_momentum_bound_hold(walk):
    """Eq. 11 to 1e-8; every row of eqs. 10, 14, 18 to 1e-6 (QP units); s >= |k_G|_1 (eq. 13)."""
    planner, boundary = walk
    plan = planner.plan(boundary, solver="knot-ipm")
    assert np.abs(plan.integration_residuals()).max() <= 1e-8
    residuals = plan.solver["residuals"]
    assert residuals["equality"] <= 1e-8
    assert residuals["inequality"] <= 1e-6 and residuals["bounds"] <= 1e-8
    assert np.all(plan.s >= plan.k_G_l1 - 1e-6)


def test_qp_without_the_structure_goes_to_piqp(walk):
    planner, boundary = walk
    qp = planner.problem(boundary, CwcWeights()).qp()
    n = qp.n_variables
    b = qp.knot_block
    # one extra equality coupling knot 0 and knot 2: not knot-banded
    row = sp.csr_matrix(([1.0, -1.0], ([0, 0], [0, 2 * b])), (1, n))
    coupled = QpProblem(qp.P, qp.c, sp.vstack([qp.A, row]).tocsc(), np.append(qp.b, 0.0),
                        qp.G, qp.h, qp.x_lb, qp.x_ub, None, b)
    with pytest.raises(KnotStructureError, match="non-consecutive"):
        KnotBandedQp(coupled)
    solution = KnotIpmBackend().solve(coupled)
    assert solution.raw_status.startswith("not knot-banded")
    reference = PiqpBackend().solve(coupled)
    assert solution.status == "solved"
    assert coupled.objective(solution.x) == pytest.approx(coupled.objective(reference.x), rel=1e-9)
    with pytest.raises(KnotStructureError, match="blocks"):
        KnotBandedQp(QpProblem(qp.P, qp.c, qp.A, qp.b, qp.G, qp.h, qp.x_lb, qp.x_ub, None, None))


def test_infeasible_schedule_still_names_the_phase(talos):
    """Unsolved by the interior point, the QP goes to PIQP, whose certificate feeds diagnosis."""
    schedule = tilted_schedule(talos, mu=0.05)
    planner = CwcPlanner(
        schedule, talos.mass, nominal_com_height=talos.nominal_com_height, regions="paper-box"
    )
    with pytest.raises(PlanningError, match="phase") as info:
        planner.plan(BoundaryConditions(initial_com=talos.nominal_com), solver="knot-ipm")
    assert info.value.phase is not None and info.value.phase >= 1


def test_second_order_cones_are_refused(talos, walk):
    planner, boundary = walk
    ellipsoidal = CwcPlanner(planner.schedule, talos.mass, regions="paper-ellipsoid",
                             nominal_com_height=talos.nominal_com_height)
    with pytest.raises((PlanningError, SolverError), match="second-order cones|QPs only"):
        ellipsoidal.plan(boundary, solver="knot-ipm")


@st.composite
def banded_qps(draw):
    """Random feasible, bounded knot-banded QPs: per-knot rows, links between knots, pins."""
    knots = draw(st.integers(3, 7))
    block = draw(st.integers(2, 5))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    n = knots * block
    x0 = rng.uniform(-1.0, 1.0, n)
    rows, cols, vals = [], [], []
    n_rows = 0
    for k in range(knots):  # inequality rows inside each knot
        for _ in range(rng.integers(1, 2 * block + 1)):
            picked = rng.choice(block, size=rng.integers(1, block + 1), replace=False)
            rows += [n_rows] * len(picked)
            cols += list(k * block + picked)
            vals += list(rng.standard_normal(len(picked)))
            n_rows += 1
    G = sp.csc_matrix((vals, (rows, cols)), (n_rows, n))
    h = G @ x0 + rng.uniform(0.0, 1.0, n_rows)
    rows, cols, vals = [], [], []
    n_eq = 0
    for k in range(knots - 1):  # links: variable 0 of knot k+1 from knot k
        rows += [n_eq] * 3
        cols += [(k + 1) * block, k * block, k * block + (1 % block)]
        vals += [1.0, -1.0, -rng.uniform(0.1, 1.0)]
        n_eq += 1
    rows.append(n_eq)  # a pinned variable
    cols.append(block - 1)
    vals.append(1.0)
    n_eq += 1
    A = sp.csc_matrix((vals, (rows, cols)), (n_eq, n))
    A.sum_duplicates()
    P = sp.diags(rng.uniform(0.0, 2.0, n) * (rng.uniform(size=n) < 0.6)).tocsc()
    return QpProblem(P, rng.standard_normal(n), A, A @ x0, G, h, x0 - 2.0, x0 + 2.0, None, block)


@settings(max_examples=50, deadline=None)
@given(banded_qps())
def test_random_knot_banded_qps_reach_clarabels_optimum(qp):
    ours = KnotIpmBackend().solve(qp)
    reference = ClarabelBackend(gap_tolerance=1e-9).solve(qp)
    assert ours.status == "solved" and reference.status == "solved"
    scale = max(1.0, abs(qp.objective(reference.x)))
    assert abs(qp.objective(ours.x) - qp.objective(reference.x)) <= 1e-6 * scale
    equality, inequality, bound = qp.residuals(ours.x)
    assert equality <= 1e-8 and inequality <= 1e-7 and bound <= 1e-7


def test_compiled_kernels_are_cached_on_disk():
    """After warm_up the on-disk cache holds the kernels, so the next process only loads them."""
    from wholebody_cwc.solvers.knot_ipm import kernels_cached, warm_up

    warm_up()
    cached = kernels_cached()
    if cached is None:
        pytest.skip("this numba has no readable cache index")
    assert cached
