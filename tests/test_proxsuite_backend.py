"""ProxSuite (ProxQP) backend: reaches PIQP's optimum, bounded in time, honest statuses.

See docs/proxsuite.md for why ProxQP alone fails on the CWC QP and what the backend does.
"""

import time

import numpy as np
import pytest
import scipy.sparse as sp

pytest.importorskip("proxsuite")
pytest.importorskip("piqp")

from conftest import walk_planner  # noqa: E402

from wholebody_cwc import (  # noqa: E402
    CwcWeights,
    GaitTiming,
)
from wholebody_cwc.planning.scenarios import flat_walk_footsteps  # noqa: E402
from wholebody_cwc.solvers.base import QpProblem  # noqa: E402
from wholebody_cwc.solvers.piqp_ import PiqpBackend  # noqa: E402
from wholebody_cwc.solvers.proxsuite_ import (  # noqa: E402
    ProxsuiteBackend,
    _is_farkas_certificate,
)

TIMING = GaitTiming(
    dt=0.05,
    initial_double_support=0.25,
    single_support=0.25,
    double_support=0.2,
    final_double_support=0.25,
)


def _problem(talos, **planner_options):
    """One step, 16 knots."""
    planner, boundary = walk_planner(
        talos, *flat_walk_footsteps(talos, 1, 0.2), TIMING, **planner_options
    )
    return planner, boundary, planner.problem(boundary, CwcWeights()).qp()


@pytest.fixture(scope="module")
def derived(talos):
    return _problem(talos)


@pytest.fixture(scope="module")
def box(talos):
    return _problem(talos, regions="paper-box")


def _reference(qp):
    solution = PiqpBackend().solve(qp)
    assert solution.found
    return qp.objective(solution.x)


def _assert_optimal(qp, solution, tolerance=1e-5):
    assert solution.found, solution.raw_status
    reference = _reference(qp)
    assert abs(qp.objective(solution.x) - reference) <= tolerance * abs(reference)
    assert max(qp.residuals(solution.x)) < 1e-6


def test_default_polishes_piqp_to_its_optimum(derived):
    _, _, qp = derived
    solution = ProxsuiteBackend().solve(qp)
    _assert_optimal(qp, solution)
    assert solution.raw_status.startswith("piqp: PIQP_SOLVED")
    assert solution.raw_status.endswith("PROXQP_SOLVED")
    assert solution.solver == "proxsuite"


def test_warm_start_from_clarabel(box):
    _, _, qp = box
    solution = ProxsuiteBackend(warm_start="clarabel").solve(qp)
    _assert_optimal(qp, solution)
    assert solution.raw_status.startswith("clarabel:")


def test_without_row_screening(box):
    _, _, qp = box
    solution = ProxsuiteBackend(screen_rows=False).solve(qp)
    _assert_optimal(qp, solution)
    assert f"{qp.G.shape[0]} of {qp.G.shape[0]} inequality rows" in solution.raw_status


def test_proxqp_alone_reaches_the_optimum_on_a_small_horizon(box):
    """Cold ProxQP with the tuned settings (no equality-constrained guess, its test off)."""
    _, _, qp = box
    solution = ProxsuiteBackend(warm_start=None).solve(qp)
    _assert_optimal(qp, solution)
    assert solution.raw_status == "PROXQP_SOLVED"


def test_planner_uses_it_by_name(derived):
    planner, boundary, _ = derived
    plan = planner.plan(boundary, solver="proxsuite")
    reference = planner.plan(boundary, solver="piqp")
    assert plan.solver["name"] == "proxsuite"
    assert plan.solver["objective"] == pytest.approx(reference.solver["objective"], rel=1e-5)


def test_time_limit_kills_proxqp(box):
    _, _, qp = box
    start = time.perf_counter()
    solution = ProxsuiteBackend(warm_start=None, time_limit=0.05).solve(qp)
    assert time.perf_counter() - start < 5.0
    assert solution.status == "max_iterations"
    assert solution.x is None
    assert "time limit" in solution.raw_status


def test_iteration_limit_is_not_solved(box):
    _, _, qp = box
    solution = ProxsuiteBackend(warm_start=None, max_iterations=2).solve(qp)
    assert solution.status == "max_iterations"
    assert not solution.found


def _tiny(h):
    """min x0 + x1 s.t. x0 - x1 = 0, G x <= h with G = [[1, 0], [-1, 0]]."""
    return QpProblem(
        sp.csc_matrix((2, 2)),
        np.array([1.0, 1.0]),
        sp.csc_matrix(np.array([[1.0, -1.0]])),
        np.zeros(1),
        sp.csc_matrix(np.array([[1.0, 0.0], [-1.0, 0.0]])),
        np.asarray(h, float),
        np.full(2, -np.inf),
        np.full(2, np.inf),
    )


def test_infeasible_problem_is_reported_from_the_warm_start():
    solution = ProxsuiteBackend().solve(_tiny([-1.0, -1.0]))  # x0 <= -1 and x0 >= 1
    assert solution.status == "infeasible"
    assert "ProxQP not run" in solution.raw_status


@pytest.mark.parametrize("time_limit", [60.0, None], ids=["forked", "in-process"])
@pytest.mark.parametrize("warm_start", ["piqp", None])
def test_tiny_feasible_problem(time_limit, warm_start):
    backend = ProxsuiteBackend(time_limit=time_limit, warm_start=warm_start)
    solution = backend.solve(_tiny([2.0, 1.0]))  # -1 <= x0 <= 2
    assert solution.found, solution.raw_status
    np.testing.assert_allclose(solution.x, [-1.0, -1.0], atol=1e-6)


def test_farkas_check_has_the_right_sign():
    """ProxQP 0.8 computes ``- l^T [z]_-``: with l = -1e20 any negative z then looks infeasible."""
    a_matrix = sp.csc_matrix((0, 1))
    c_matrix = sp.csc_matrix(np.array([[1.0], [-1.0]]))
    lower = np.full(2, -1e20)
    y = np.zeros(0)
    # x <= -1 and -x <= -1 (x >= 1): z = (1, 1) is a certificate, 1*(-1) + 1*(-1) < 0.
    assert _is_farkas_certificate(a_matrix, c_matrix, np.zeros(0), lower, [-1.0, -1.0], y, [1, 1])
    # Feasible x <= 2, -x <= 1: (1, 1) is no certificate.
    assert not _is_farkas_certificate(a_matrix, c_matrix, np.zeros(0), lower, [2.0, 1.0], y, [1, 1])
    # The pattern ProxQP accepts: a negative component against the "infinite" lower bound.
    assert not _is_farkas_certificate(
        a_matrix, c_matrix, np.zeros(0), lower, [2.0, 1.0], y, [-1.0, -1.0]
    )
