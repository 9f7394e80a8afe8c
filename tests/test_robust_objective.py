"""The robust objective (worst margin first, regularized) and the one time convention (issue 14).

Judged by independent re-derivations: cvxpy on the literal max-min form (``cp.min`` of the
margins) from the plan file alone, PIQP on the planner's own QP, the evaluator on the plan's
trajectory sampled at its knot times, and the paper's objective against eq. 23.
"""

import json

import numpy as np
import pytest
from conftest import walk_planner
from test_cwc_planner import tilted_schedule

from wholebody_cwc import (
    BoundaryConditions,
    CwcPlanner,
    CwcWeights,
    InvalidInputError,
    evaluate_trajectory,
)
from wholebody_cwc.planning.scenarios import flat_walk_footsteps
from wholebody_cwc.planning.weights import ROBUST_WEIGHTS
from wholebody_cwc.solvers.cvxpy_reference import solve_reference


@pytest.fixture(scope="module")
def tilted_planners(talos):
    schedule = tilted_schedule(talos)
    make = lambda objective: CwcPlanner(  # noqa: E731
        schedule, talos.mass, "talos", regions="paper-box",
        nominal_com_height=talos.nominal_com_height, objective=objective,
    )
    boundary = BoundaryConditions(initial_com=talos.nominal_com)
    return make("robust"), make("paper"), boundary


@pytest.fixture(scope="module")
def tilted_plans(tilted_planners):
    robust, paper, boundary = tilted_planners
    return robust.plan(boundary), paper.plan(boundary)


def test_robust_objective_matches_the_literal_max_min_form(tilted_plans, tmp_path):
    """cvxpy (Clarabel) on -c_min N min(ε) + ..., built from the plan file alone: same optimum."""
    pytest.importorskip("cvxpy")
    plan, _ = tilted_plans
    data = json.loads(plan.save(tmp_path / "plan.json").read_text())
    assert data["objective"] == "robust" and set(ROBUST_WEIGHTS) <= set(data["weights"])
    reference = solve_reference(data)
    assert reference["status"] == "optimal"
    assert reference["objective"] == pytest.approx(plan.solver["objective"], rel=1e-6)
    assert reference["values"]["eps"].min() == pytest.approx(plan.margin.min(), rel=1e-6, abs=1e-5)
    np.testing.assert_allclose(reference["values"]["r"], plan.r, atol=1e-5)


def test_knot_ipm_and_piqp_agree_on_the_robust_qp(tilted_planners, tilted_plans):
    robust, _, boundary = tilted_planners
    plan, _ = tilted_plans
    assert plan.solver["name"] == "knot-ipm" and plan.solver["raw_status"] == "knot-ipm: solved"
    other = robust.plan(boundary, solver="piqp")
    assert other.solver["objective"] == pytest.approx(plan.solver["objective"], rel=1e-7)
    np.testing.assert_allclose(other.margin, plan.margin, atol=1e-3)  # both to 1e-8 objective


def test_the_smallest_margin_is_the_auxiliary_and_beats_eq23(tilted_plans):
    robust, paper = tilted_plans
    assert robust.extra["worst_margin"] == pytest.approx(robust.margin.min(), abs=1e-6)
    # maximizing the smallest margin first: at least as good a worst case as eq. 23's sum
    assert robust.margin.min() >= paper.margin.min() - 1e-6
    assert robust.margin.min() > 0.0


def test_paper_objective_is_eq23_exactly(tilted_planners, tilted_plans, tmp_path):
    """objective='paper': the paper's 17 variables (+ box auxiliaries), eq. 23's value."""
    pytest.importorskip("cvxpy")
    _, planner, boundary = tilted_planners
    _, plan = tilted_plans
    problem = planner.problem(boundary, CwcWeights.defaults("paper"))
    assert problem.block == 17 + 6 and not problem.robust
    assert set(plan.weights) == {"margin", "momentum", "com_acceleration"}
    value = (-plan.margin.sum() + plan.s.sum() + np.sum(plan.rdd**2))
    assert plan.solver["objective"] == pytest.approx(value, rel=1e-9)
    reference = solve_reference(json.loads(plan.save(tmp_path / "p.json").read_text()))
    assert reference["objective"] == pytest.approx(plan.solver["objective"], rel=1e-6)


def test_robust_objective_value_is_recomputed_from_the_plan(tilted_planners, tilted_plans):
    robust_planner, _, boundary = tilted_planners
    plan, _ = tilted_plans
    w = plan.weights
    problem = robust_planner.problem(boundary, CwcWeights.defaults("robust"))
    target = problem.com_targets()
    value = (
        -w["margin"] * plan.margin.sum() + w["momentum"] * plan.s.sum()
        + w["com_acceleration"] * np.sum(plan.rdd**2)
        - w["worst_margin"] * plan.n_knots * plan.margin.min()
        + w["com_centering"] * np.sum((plan.r[:, :2] - target[:, :2]) ** 2)
        + w["com_height"] * np.sum((plan.r[:, 2] - target[:, 2]) ** 2)
        + w["com_jerk"] * np.sum(np.diff(plan.rdd, axis=0) ** 2)
        + w["momentum_rate_change"] * np.sum(np.diff(plan.k_O_dot, axis=0) ** 2)
    )
    assert plan.solver["objective"] == pytest.approx(value, rel=1e-7)


@pytest.mark.parametrize("objective", ["robust", "paper"])
def test_evaluating_a_plan_at_its_own_knot_times_recovers_its_margins(tilted_plans, objective):
    """One time convention: plan.at(t_k) is knot k (r̈[k] acts over (t[k-1], t[k]])."""
    plan = tilted_plans[0 if objective == "robust" else 1]
    sampled = plan.at(plan.t)
    for key in ("r", "rd", "rdd", "k_O", "k_O_dot"):
        np.testing.assert_allclose(sampled[key], getattr(plan, key), atol=1e-12, rtol=0)
    # the evaluator assigns each knot time to its phase from the plan file's phase times alone
    evaluation = evaluate_trajectory(plan.t, sampled["r"], sampled["rdd"], sampled["k_O_dot"],
                                     plan.phases, plan.mass, plan.gravity,
                                     disturbance_points=plan.disturbance_points)
    np.testing.assert_array_equal(evaluation.phase, plan.phase)
    np.testing.assert_allclose(evaluation.margin, plan.margin, atol=1e-6)
    # just after a knot, the next interval's acceleration
    after = plan.at(plan.t[:-1] + 1e-6)
    np.testing.assert_allclose(after["rdd"], plan.rdd[1:], atol=1e-12)


def test_weights_are_validated():
    with pytest.raises(InvalidInputError, match="worst_margin = -1"):
        CwcWeights(worst_margin=-1)
    with pytest.raises(InvalidInputError, match="margin = 0"):
        CwcWeights(margin=0)
    with pytest.raises(InvalidInputError, match="com_jerk = 'a'"):
        CwcWeights(com_jerk="a")
    assert CwcWeights(com_centering=0).com_centering == 0
    with pytest.raises(InvalidInputError, match="objective = 'best'"):
        CwcWeights.defaults("best")


def test_unknown_objective_is_named(talos):
    with pytest.raises(InvalidInputError, match="objective = 'robustest'.*robust, paper"):
        walk_planner(talos, *flat_walk_footsteps(talos, 1, 0.2), regions="paper-box",
                     objective="robustest")


def test_weights_must_be_cwc_weights(walk):
    planner, boundary = walk
    with pytest.raises(InvalidInputError, match="weights is a dict; expected CwcWeights"):
        planner.plan(boundary, weights={"margin": 1.0})


def test_low_margin_warnings_name_phase_knots_and_cause(tilted_planners, tilted_plans):
    robust_planner, paper_planner, _ = tilted_planners
    robust, paper = tilted_plans
    lines = paper_planner.low_margin_warnings(paper, threshold=paper.margin.min() + 1e-9)
    assert lines and all("phase" in line and "knot" in line for line in lines)
    assert any("dynamic" in line or "static" in line for line in lines)
    assert robust_planner.low_margin_warnings(robust, threshold=0.5 * robust.margin.min()) == []


def test_paper_objective_reproduces_the_paper_flat_optimum(talos):
    """objective='paper' is the plan written before the robust objective existed (1e-8)."""
    from wholebody_cwc import get_scenario

    scenario = get_scenario("paper-flat", talos)
    planner = CwcPlanner(scenario.schedule, talos.mass, "talos", regions="paper-box",
                         nominal_com_height=talos.nominal_com_height, objective="paper")
    plan = planner.plan(BoundaryConditions(initial_com=scenario.initial_com))
    # the knot-ipm optimum of paper-flat on 2026-12-16 (docs/benchmarks.md), before issue 14
    assert plan.solver["objective"] == pytest.approx(-38758.406617676046, rel=1e-8)
    assert plan.margin.min() == pytest.approx(48.4078, abs=1e-3)
