"""The momentum reference of the CWC bound and the momentum-consistent second pass (issue 16).

Judged by re-derivations: the bound s against eq. 17b evaluated by hand about the reference at
every region vertex, cvxpy on the plan file alone (which carries k_ref), and Pinocchio on the
tracked motion (its own centroidal momentum and CWC margin).
"""

import json

import numpy as np
import pytest

from wholebody_cwc import (
    BoundaryConditions,
    CentroidalPlan,
    InvalidInputError,
    momentum_consistent_plan,
    natural_momentum,
    track_plan,
)
from wholebody_cwc.planning.planner import CwcPlanner
from wholebody_cwc.solvers.cvxpy_reference import solve_reference
from wholebody_cwc.testing import assert_plan_consistent
from wholebody_cwc.walk import walk_plan_weights, walk_schedule

SIGNS = np.array([[a, b, c] for a in (1, -1) for b in (1, -1) for c in (1, -1)], float)


@pytest.fixture(scope="module")
def walk(talos):
    _, left, right, schedule = walk_schedule("flat", talos, 2)
    planner = CwcPlanner(schedule, talos.mass, "talos", regions="paper-box",
                         nominal_com_height=talos.nominal_com_height)
    boundary = BoundaryConditions(initial_com=talos.nominal_com_over(left, right))
    return planner, boundary


@pytest.fixture(scope="module")
def reference(walk, talos):
    planner, boundary = walk
    return natural_momentum(talos, planner.plan(boundary))


def _bound_by_hand(plan, reference):
    """Eq. 17b about k_ref: max over the region's vertices v of |k_O - k_ref - m v × ṙ|_1."""
    out = np.empty(plan.n_knots)
    for i in range(plan.n_knots):
        vertices = np.array(plan.com_region["per_phase"][plan.phase[i]]["vertices"])
        k_g = plan.k_O[i] - reference[i] - plan.mass * np.cross(vertices, plan.rd[i])
        out[i] = np.abs(k_g).sum(axis=1).max()
    return out


def test_the_bound_is_taken_about_the_reference(walk, reference):
    planner, boundary = walk
    plan = planner.plan(boundary, momentum_reference=reference)
    np.testing.assert_allclose(plan.momentum_reference, reference)
    # minimizing s makes it the worst vertex's |k_O - k_ref - m v × ṙ|_1 (eq. 17b, 18)
    np.testing.assert_allclose(plan.s, _bound_by_hand(plan, reference), atol=1e-5)
    assert np.all(plan.s >= plan.bounded_momentum_l1 - 1e-6)
    # the plain plan's s is not that bound (the reference changes the optimum)
    plain = planner.plan(boundary)
    assert np.abs(plain.s - _bound_by_hand(plain, reference)).max() > 0.1
    np.testing.assert_allclose(plain.s, _bound_by_hand(plain, np.zeros_like(reference)),
                               atol=1e-5)


def test_the_reference_is_data_only_and_resets(walk, reference):
    planner, boundary = walk
    plain = planner.plan(boundary)
    planner.plan(boundary, momentum_reference=reference)
    again = planner.plan(boundary)  # the cached problem's right-hand side goes back
    assert again.solver["objective"] == pytest.approx(plain.solver["objective"], rel=1e-12)
    assert "momentum_reference" not in again.extra
    np.testing.assert_array_equal(again.momentum_reference, np.zeros((again.n_knots, 3)))


def test_the_linearized_bound_is_tight_and_first_order(walk, reference):
    """s = |k_O - k_ref - m (r̄ × ṙ + r × ṙ̄ - r̄ × ṙ̄)|_1 exactly, and close to the true k_G."""
    planner, boundary = walk
    plain = planner.plan(boundary)
    plan = planner.plan(boundary, momentum_reference=reference,
                        momentum_linearization=(plain.r, plain.rd))
    assert plan.extra["momentum_bound"] == "linearized"
    r_bar, rd_bar = plan.momentum_linearization
    np.testing.assert_array_equal(r_bar, plain.r)
    linear = plan.k_O - plan.mass * (np.cross(plain.r, plan.rd) + np.cross(plan.r, plain.rd)
                                     - np.cross(plain.r, plain.rd))
    bound = np.abs(linear - reference).sum(axis=1)
    # s is an upper bound (primal feasibility, 1e-8) and tight at the optimum up to the
    # interior point's stop (complementarity <= 1e-7 |objective|; measured 1.3e-6 of slack)
    assert np.all(plan.s >= bound - 1e-7)
    np.testing.assert_allclose(plan.s, bound, atol=1e-5)
    # the linearization error is exactly the second-order term m (r - r̄) × (ṙ - ṙ̄), so s
    # bounds the true deviation up to it (triangle inequality)
    error = plan.mass * np.cross(plan.r - plain.r, plan.rd - plain.rd)
    np.testing.assert_allclose(plan.k_G, linear - error, atol=1e-9)
    true = np.abs(plan.k_G - reference).sum(axis=1)
    assert np.all(true <= plan.s + np.abs(error).sum(axis=1) + 1e-6)
    # the vertex bound over the region is much looser (the reason for the linearization)
    vertex = planner.plan(boundary, momentum_reference=reference)
    assert np.mean(vertex.s - vertex.bounded_momentum_l1) > 10 * np.mean(
        plan.s - np.abs(plan.k_G - reference).sum(axis=1)).clip(min=1e-3)
    with pytest.raises(InvalidInputError, match="momentum_linearization must be"):
        planner.plan(boundary, momentum_linearization=(plain.r, plain.rd[:3]))


@pytest.mark.parametrize("linearized", [False, True])
def test_cvxpy_on_the_plan_file_uses_the_reference(walk, reference, tmp_path, linearized):
    pytest.importorskip("cvxpy")
    planner, boundary = walk
    about = None
    if linearized:
        plain = planner.plan(boundary)
        about = (plain.r, plain.rd)
    plan = planner.plan(boundary, momentum_reference=reference, momentum_linearization=about)
    path = plan.save(tmp_path / "plan.json")
    data = json.loads(path.read_text())
    assert np.array(data["momentum_reference"]).shape == (plan.n_knots, 3)
    solved = solve_reference(data)
    assert solved["status"] == "optimal"
    assert solved["objective"] == pytest.approx(plan.solver["objective"], rel=1e-6)
    loaded = CentroidalPlan.load(path)
    np.testing.assert_allclose(loaded.momentum_reference, reference)
    assert_plan_consistent(loaded)
    data["momentum_reference"] = (np.array(data["momentum_reference"]) + 5.0).tolist()
    tampered = CentroidalPlan.from_dict(data)
    with pytest.raises(AssertionError, match="k_ref"):
        assert_plan_consistent(tampered)


def test_natural_momentum_is_the_motions_own(talos, walk, reference):
    """Tracking without the momentum task and reading Pinocchio at the knots."""
    import pinocchio as pin

    planner, boundary = walk
    plan = planner.plan(boundary)
    motion = track_plan(talos, plan, momentum=False, progress=False)
    data = talos.model.createData()
    for knot in (0, plan.n_knots // 3, plan.n_knots - 1):
        j = int(np.argmin(np.abs(motion.t - plan.t[knot])))
        expected = pin.computeCentroidalMomentum(talos.model, data, motion.q[j], motion.v[j])
        np.testing.assert_allclose(reference[knot], expected.angular, atol=1e-9)
    # a walking body swings its legs: the natural momentum is not the plan's small k_G
    assert np.abs(reference).max() > 0.5


def test_the_consistent_plan_is_followed_better(talos, walk):
    """Measured on the motion with Pinocchio: momentum error and its own CWC margin.

    With the walk's smoothing of k̇_O (c_k): the plan's k̇ at the touchdowns is then one the
    body can make.
    """
    planner, boundary = walk
    weights, replan_weights = walk_plan_weights()
    results = {}
    for passes in (0, 1):
        plan = momentum_consistent_plan(planner, talos, boundary, weights, passes=passes,
                                        replan_weights=replan_weights)
        assert plan.extra["momentum_passes"] == passes
        motion = track_plan(talos, plan, progress=False)
        dynamics = motion.dynamics(talos, plan)
        planned = plan.at(dynamics.t)["k_G"]
        error = np.sqrt(((dynamics.momentum[:, 3:] - planned) ** 2).sum(axis=1).mean())
        size = np.sqrt((planned**2).sum(axis=1).mean())
        results[passes] = error / size, dynamics.margin_min, plan.margin.min()
    (error0, wb0, _), (error1, wb1, plan1) = results[0], results[1]
    assert error1 < 0.6 * error0  # measured 0.45 against 0.99 (the 6-step walks: docs)
    assert wb1 > wb0 and wb1 > 0.8 * plan1


def test_bad_references_and_passes_are_named(walk, talos):
    planner, boundary = walk
    n = planner.schedule.n_knots
    with pytest.raises(InvalidInputError, match=r"momentum reference has shape \(3,\)"):
        planner.plan(boundary, momentum_reference=np.zeros(3))
    with pytest.raises(InvalidInputError, match="finite"):
        planner.plan(boundary, momentum_reference=np.full((n, 3), np.nan))
    with pytest.raises(InvalidInputError, match="passes = -1"):
        momentum_consistent_plan(planner, talos, boundary, passes=-1)
