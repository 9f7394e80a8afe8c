"""Receding-horizon re-planning (issue 19): nominal reproduction, perturbed re-plans, structure
reuse, the relaxed fallback, input validation, and the bench rows."""

from __future__ import annotations

import numpy as np
import pytest

from wholebody_cwc import BoundaryConditions, CwcPlanner
from wholebody_cwc.exceptions import InvalidInputError
from wholebody_cwc.planning.receding import RecedingHorizonPlanner, ReplanResult
from wholebody_cwc.testing import assert_plan_consistent


@pytest.fixture(scope="module")
def nominal(talos):
    """(planner, plan): a 2-step flat Talos walk planned as the default walk's first plan."""
    from wholebody_cwc.walk import walk_plan_weights, walk_schedule

    _, left, right, schedule = walk_schedule("flat", talos, steps=2)
    planner = CwcPlanner(schedule, talos.mass, talos.name, regions="derived",
                         nominal_com_height=talos.nominal_com_height)
    final_com = schedule.phases[-1].support_center + [0.0, 0.0, talos.nominal_com_height]
    boundary = BoundaryConditions(initial_com=talos.nominal_com_over(left, right),
                                  final_com=final_com)
    return planner, planner.plan(boundary, weights=walk_plan_weights()[0])


def _state(plan, knot):
    return plan.r[knot], plan.rd[knot], plan.k_G[knot]


@pytest.mark.parametrize("t", [0.5, 1.9, 2.35])
def test_replan_from_the_nominal_state_is_the_nominal_plan(nominal, t):
    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan)
    i0, i1 = replanner.knots(t)
    assert i1 - i0 == 64  # 1.6 s at 25 ms: 65 knots
    result = replanner.replan(t, *_state(plan, i0))
    assert isinstance(result, ReplanResult)
    assert result.status == "solved" and result.horizon_knots == 65
    window = slice(i0, i1 + 1)
    np.testing.assert_allclose(result.plan.t, plan.t[window])
    np.testing.assert_allclose(result.plan.r, plan.r[window], atol=1e-5)
    np.testing.assert_allclose(result.plan.rd, plan.rd[window], atol=1e-4)
    # k_O enters the objective only through the bound s (eq. 18, a max over vertices) and the
    # margin rows (k̇_O): nearly flat directions, the solvers stop 0.02 kg m^2/s apart there
    np.testing.assert_allclose(result.plan.k_O, plan.k_O[window], atol=0.05)
    np.testing.assert_allclose(result.plan.margin, plan.margin[window], atol=2e-3)


def test_perturbed_replan_is_consistent_and_starts_at_the_measured_state(nominal):
    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan)
    t = 1.9  # mid single support of the first step
    i0, i1 = replanner.knots(t)
    com = plan.r[i0] + [0.02, -0.015, 0.0]
    velocity = plan.rd[i0] + [0.15, 0.1, 0.0]
    momentum = plan.k_G[i0] + [0.5, -0.3, 0.2]
    result = replanner.replan(t, com, velocity, momentum)
    assert result.status == "solved", result.violations
    replan = result.plan
    assert_plan_consistent(replan)  # eq. 11, eq. 4 in every cone, eq. 18, regions, boundary
    np.testing.assert_allclose(replan.r[0], com, atol=1e-8)
    np.testing.assert_allclose(replan.rd[0], velocity, atol=1e-8)
    np.testing.assert_allclose(replan.k_G[0], momentum, atol=1e-6)
    # the terminal condition: the nominal's state at the horizon's end
    np.testing.assert_allclose(replan.r[-1], plan.r[i1], atol=1e-8)
    np.testing.assert_allclose(replan.rd[-1], plan.rd[i1], atol=1e-8)
    np.testing.assert_allclose(replan.k_O[-1], plan.k_O[i1], atol=1e-8)
    assert replan.margin.min() > 0.0
    assert not np.allclose(replan.r, plan.r[i0 : i1 + 1], atol=1e-3)  # it did re-plan


def test_second_replan_reuses_the_structure(nominal, monkeypatch):
    from wholebody_cwc.solvers import knot_ipm

    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan)
    analyses = []
    original = knot_ipm.KnotBandedQp.__init__

    def counting(self, problem):
        analyses.append(problem)
        original(self, problem)

    monkeypatch.setattr(knot_ipm.KnotBandedQp, "__init__", counting)
    i0, _ = replanner.knots(2.3)
    first = replanner.replan(2.3, *_state(plan, i0))
    problem = replanner._windows[i0].problems[False]
    assert not first.structure_reused
    assert replanner.builds == 1 and len(analyses) == 1
    com, velocity, momentum = _state(plan, i0)
    second = replanner.replan(2.31, com + [0.01, 0.0, 0.0], velocity + [0.0, 0.1, 0.0],
                              momentum)
    assert second.status == "solved"
    assert second.structure_reused
    assert replanner.builds == 1, "the start knot's problem was rebuilt"
    assert len(analyses) == 1, "knot-ipm analysed the QP structure again"
    assert replanner._windows[i0].problems[False] is problem
    assert second.start_knot == first.start_knot
    np.testing.assert_allclose(second.plan.r[0], com + [0.01, 0.0, 0.0], atol=1e-8)
    # another start knot: one more (lazy) build
    replanner.replan(2.5, *_state(plan, replanner.knots(2.5)[0]))
    assert replanner.builds == 2


def test_refreshed_structure_solves_like_a_fresh_one(nominal):
    from wholebody_cwc.solvers.knot_ipm import KnotIpmBackend

    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan)
    i0, i1 = replanner.knots(1.9)
    replanner.replan(1.9, *_state(plan, i0))
    window = replanner._windows[i0]
    com, velocity, momentum = _state(plan, i0)
    boundary = replanner.boundary(i0, i1, com + [0.0, 0.02, 0.0], velocity, momentum)
    problem, _ = replanner._problem(window, boundary, False)
    backend = KnotIpmBackend()
    kept = backend.solve(problem.qp(), structure=window.structures[False])
    fresh = backend.solve(problem.qp())
    assert kept.status == fresh.status == "solved"
    np.testing.assert_allclose(kept.x, fresh.x, atol=1e-9)


def test_infeasible_push_returns_a_relaxed_plan(nominal):
    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan)
    t = 1.9
    i0, _ = replanner.knots(t)
    com, velocity, momentum = _state(plan, i0)
    result = replanner.replan(t, com, velocity + [0.0, 5.0, 0.0], momentum)  # 5 m/s sideways
    assert result.status == "relaxed"
    assert result.plan is not None and result.violations
    assert result.plan.extra["receding_horizon"]["status"] == "relaxed"
    np.testing.assert_allclose(result.plan.rd[0], velocity + [0.0, 5.0, 0.0], atol=1e-6)
    # and the loop goes on: the next re-plan from the nominal state is solved again
    assert replanner.replan(t, com, velocity, momentum).status == "solved"


def test_start_outside_the_com_region_is_relaxed_not_raised(nominal):
    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan)
    i0, _ = replanner.knots(0.5)
    com, velocity, momentum = _state(plan, i0)
    result = replanner.replan(0.5, com + [0.0, 0.0, 0.5], velocity, momentum)
    assert result.status in ("relaxed", "failed")
    if result.status == "relaxed":
        assert any(v["kind"] == "com_region" for v in result.violations)


@pytest.mark.parametrize(
    ("t", "com", "velocity", "match"),
    [
        (1.0, [np.nan, 0.0, 0.9], [0, 0, 0], "com"),
        (1.0, [0.0, 0.0, 0.9], [0.0, np.inf, 0.0], "com_velocity"),
        (1.0, [0.0, 0.0], [0, 0, 0], "com"),
        (-0.5, [0.0, 0.0, 0.9], [0, 0, 0], "outside the walk"),
        (1e3, [0.0, 0.0, 0.9], [0, 0, 0], "outside the walk"),
        (float("nan"), [0.0, 0.0, 0.9], [0, 0, 0], "t"),
    ],
)
def test_bad_input_raises_invalid_input(nominal, t, com, velocity, match):
    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan)
    with pytest.raises(InvalidInputError, match=match):
        replanner.replan(t, com, velocity)


def test_bad_construction_raises_invalid_input(nominal):
    planner, plan = nominal
    with pytest.raises(InvalidInputError, match="horizon"):
        RecedingHorizonPlanner(planner, plan, horizon=0.0)
    with pytest.raises(InvalidInputError, match="terminal"):
        RecedingHorizonPlanner(planner, plan, terminal="cube")
    with pytest.raises(InvalidInputError, match="CwcPlanner"):
        RecedingHorizonPlanner("planner", plan)
    with pytest.raises(InvalidInputError, match="CentroidalPlan"):
        RecedingHorizonPlanner(planner, {"r": plan.r})
    with pytest.raises(InvalidInputError, match="momentum_bound"):
        RecedingHorizonPlanner(planner, plan, momentum_bound="cube")


def test_horizon_is_cut_at_the_walk_end(nominal):
    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan)
    t = plan.t[-1] - 0.5
    i0, i1 = replanner.knots(t)
    assert i1 == plan.n_knots - 1
    result = replanner.replan(t, *_state(plan, i0))
    assert result.status == "solved" and result.horizon_knots == i1 - i0 + 1
    np.testing.assert_allclose(result.plan.r, plan.r[i0:], atol=1e-5)


def test_bounding_box_momentum_bound_is_consistent(nominal):
    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan, momentum_bound="bounding-box")
    i0, _ = replanner.knots(1.9)
    com, velocity, momentum = _state(plan, i0)
    result = replanner.replan(1.9, com + [0.02, 0.0, 0.0], velocity, momentum)
    assert result.status == "solved"
    assert_plan_consistent(result.plan)  # s still bounds |k_G|_1 (the box holds the region)


def test_bench_rows(nominal):
    from wholebody_cwc.benchmark import format_table, machine_info, replan_benchmark

    rows = replan_benchmark(samples=1, starts=2, progress=False, setup=nominal)
    assert [row["case"] for row in rows] == ["replan-1.6s", "replan-1.6s-cold",
                                             "replan-1.6s-bbox"]
    for row in rows:
        assert row["knots"] == 65 and row["runs"] == 2
        assert 0 < row["solve_time_s"] <= row["solve_time_p95_s"]
    assert rows[0]["structure_reused"] and not rows[1]["structure_reused"]
    assert rows[2]["structure_reused"] and rows[2]["n_constraints"] < rows[0]["n_constraints"]
    assert "replan-1.6s-cold" in format_table({"machine": machine_info(), "rows": rows})


def test_capture_point_terminal_set(nominal):
    from wholebody_cwc.planning.receding import CAPTURE_MARGIN

    planner, plan = nominal
    replanner = RecedingHorizonPlanner(planner, plan, terminal="capture")
    t = 1.9
    i0, i1 = replanner.knots(t)
    com, velocity, momentum = _state(plan, i0)
    result = replanner.replan(t, com + [0.0, 0.02, 0.0], velocity + [0.3, 0.2, 0.0], momentum)
    assert result.status == "solved"
    assert_plan_consistent(result.plan)
    last = result.plan
    omega = np.sqrt(9.81 / planner.nominal_com_height)
    xi = last.r[-1, :2] + last.rd[-1, :2] / omega
    phase = planner.schedule.phases[planner.schedule.phase_of_knot[i1]]
    points = np.vstack([c.points for c in phase.contacts])[:, :2]
    lo, hi = points.min(axis=0), points.max(axis=0)
    assert np.all(xi >= lo + CAPTURE_MARGIN - 1e-6) and np.all(xi <= hi - CAPTURE_MARGIN + 1e-6)
    second = replanner.replan(t, com, velocity, momentum)
    assert second.structure_reused and replanner.builds == 1
