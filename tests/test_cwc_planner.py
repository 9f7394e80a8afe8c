"""Centroidal consistency of CWC plans (eqs. 4, 8, 10-14, 18, 23), re-derived independently."""

import json

import numpy as np
import pytest
from conftest import TIMING, walk_planner  # the shared walk fixture's timing and builder
from scipy.optimize import nnls

from wholebody_cwc import (
    BoundaryConditions,
    CentroidalPlan,
    ComPolytope,
    ContactSchedule,
    ContactSurface,
    CwcPlanner,
    CwcWeights,
    Footstep,
    GaitTiming,
    PlanFileError,
    PlanningError,
    paper_box_regions,
)
from wholebody_cwc.geometry.spatial import rotation_about_axis
from wholebody_cwc.planning.scenarios import flat_walk_footsteps, get_scenario


@pytest.fixture(scope="module")
def plan(walk):
    planner, boundary = walk
    return planner.plan(boundary)


def tilted_schedule(talos, mu=0.4, angle=15.0):
    """Two steps onto blocks tilted about different axes."""
    q = talos.q_nominal
    left0, right0 = talos.sole_contact(q, "left", mu), talos.sole_contact(q, "right", mu)
    steps = []
    for k, (foot, axis, sign) in enumerate(
        (("left", [0, 1, 0], 1), ("right", [1, 0, 0], -1), ("left", [1, 0, 0], 1)), start=1
    ):
        base = left0 if foot == "left" else right0
        rotation = rotation_about_axis(axis, sign * np.radians(angle))
        position = base.position + [0.25 * k if k < 3 else 0.5, 0.0, 0.05 * k]
        steps.append(
            Footstep(foot, ContactSurface(f"{foot}{k}", position, rotation, base.vertices, mu))
        )
    return ContactSchedule.from_footsteps(left0, right0, steps, TIMING)


def test_paper_flat_has_549_knots_and_9333_variables(talos):
    from wholebody_cwc.planning.scenarios import paper_flat

    scenario = paper_flat(talos)
    assert scenario.schedule.n_knots == 549
    planner = CwcPlanner(
        scenario.schedule,
        talos.mass,
        momentum_bound="vertices",
        objective="paper",  # the paper's variables only
        nominal_com_height=talos.nominal_com_height,
        regions="paper-box",
    )
    problem = planner.problem(BoundaryConditions(initial_com=scenario.initial_com), CwcWeights())
    assert problem.n_variables == 9333 == problem.n_paper_variables
    assert len(planner.cache) < len(scenario.schedule.phases)  # phases share their cones


def test_integration_residuals(plan):
    assert np.all(plan.integration_residuals() <= 1e-8)


def test_wrench_in_cone_with_reported_margin(walk, plan):
    planner, _ = walk
    wrench = plan.wrench
    for i in range(plan.n_knots):
        cone = planner.cones[plan.phase[i]]
        # NNLS over the friction-cone generators reproduces the wrench (it is in the CWC)
        _, residual = nnls(cone.generators, wrench[i], maxiter=10000)
        assert residual <= 1e-6 * np.linalg.norm(wrench[i])
        # the margin recomputed from the wrench (eq. 8) is the reported ε
        margin = cone.margin(wrench[i], plan.disturbance_points[i], plan.disturbance_norm)
        assert margin == pytest.approx(plan.margin[i], rel=1e-6, abs=1e-6)
        assert plan.margin[i] >= -1e-7


def test_wrench_is_newton_euler_of_the_trajectory(plan, talos):
    # eq. 4: force = m (r̈ - g), torque about O = k̇_O - r × m g
    g = np.array([0, 0, -9.81])
    np.testing.assert_allclose(plan.wrench[:, :3], talos.mass * (plan.rdd - g))
    np.testing.assert_allclose(plan.wrench[:, 3:], plan.k_O_dot - np.cross(plan.r, talos.mass * g))


def test_momentum_bound_and_region(walk, plan):
    planner, _ = walk
    assert np.all(plan.s >= plan.k_G_l1 - 1e-7)  # eq. 18 bounds |k_G|_1 (eq. 12-13)
    for i in range(plan.n_knots):
        region = planner.regions[plan.phase[i]]
        assert region.contains(plan.r[i], 1e-7)
        # literal eq. 18 at every vertex
        bound = max(
            alpha @ (plan.k_O[i] - plan.mass * np.cross(v, plan.rd[i]))
            for v in region.vertices
            for alpha in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        )
        assert plan.s[i] == pytest.approx(bound, abs=1e-6)  # s is minimized: the bound is tight


def test_boundary_conditions(walk, plan, talos):
    np.testing.assert_allclose(plan.r[0], talos.nominal_com, atol=1e-9)
    for array in (plan.rd[0], plan.rdd[0], plan.k_O[0], plan.k_O_dot[0], plan.rd[-1], plan.k_O[-1]):
        np.testing.assert_allclose(array, 0.0, atol=1e-9)


def test_evaluation_between_knots_is_consistent_with_eq_11(plan):
    state = plan.at(plan.t)
    np.testing.assert_allclose(state["r"], plan.r, atol=1e-12)
    np.testing.assert_allclose(state["rd"], plan.rd, atol=1e-12)
    # finite differences of r(t) match rd(t) inside an interval
    i = 10
    t = 0.5 * (plan.t[i] + plan.t[i + 1])
    h = 1e-6
    fd = (plan.at(t + h)["r"] - plan.at(t - h)["r"]) / (2 * h)
    np.testing.assert_allclose(plan.at(t)["rd"], fd, atol=1e-6)
    np.testing.assert_allclose(plan.at(t)["rdd"], plan.rdd[i + 1])


def test_reduced_and_literal_reach_the_same_optimum(walk, plan):
    planner, boundary = walk
    literal = CwcPlanner(
        planner.schedule, planner.mass, regions=planner.regions, momentum_bound="vertices"
    ).plan(boundary)
    assert plan.solver["n_variables"] - literal.solver["n_variables"] == 6 * plan.n_knots
    assert literal.solver["objective"] == pytest.approx(plan.solver["objective"], rel=1e-8)
    np.testing.assert_allclose(literal.r, plan.r, atol=1e-6)


@pytest.mark.parametrize("solver", ["clarabel", "piqp"])
def test_backends_agree(walk, plan, solver):
    planner, boundary = walk
    other = planner.plan(boundary, solver=solver)
    assert other.solver["objective"] == pytest.approx(plan.solver["objective"], rel=1e-5)
    scale = np.abs(plan.r).max()
    assert np.abs(other.r - plan.r).max() <= 1e-5 * scale * 10


def test_piqp_kkt_back_ends_agree_and_bad_name_raises(walk):
    """PIQP's default ``sparse_ldlt_cond`` and its ``sparse_ldlt`` reach the same optimum."""
    from wholebody_cwc import SolverError
    from wholebody_cwc.solvers.piqp_ import PiqpBackend

    planner, boundary = walk
    condensed = planner.plan(boundary, solver="piqp")
    other = planner.plan(boundary, solver=PiqpBackend(kkt_solver="sparse_ldlt"))
    assert other.solver["objective"] == pytest.approx(condensed.solver["objective"], rel=1e-9)
    np.testing.assert_allclose(other.r, condensed.r, atol=1e-7)
    with pytest.raises(SolverError, match="sparse_ldlt_cond"):
        planner.plan(boundary, solver=PiqpBackend(kkt_solver="cholesky"))


def test_resolve_with_new_data_does_not_rebuild(walk):
    planner, boundary = walk
    planner.plan(boundary)
    problem = planner.problem(boundary, CwcWeights())
    matrix = problem.G
    moved = BoundaryConditions(initial_com=boundary.initial_com + [0.01, 0.0, -0.01])
    plan = planner.plan(moved, weights=CwcWeights(margin=2.0))
    assert planner.problem(moved, CwcWeights(margin=2.0)).G is matrix
    np.testing.assert_allclose(plan.r[0], moved.initial_com)
    assert plan.weights["margin"] == 2.0


def test_save_load_round_trip(plan, tmp_path):
    path = plan.save(tmp_path / "plan.json")
    again = CentroidalPlan.load(path)
    for key in ("t", "r", "rd", "rdd", "k_O", "k_O_dot", "margin", "s", "disturbance_points"):
        np.testing.assert_array_equal(getattr(again, key), getattr(plan, key))
    assert again.to_dict() == json.loads(path.read_text())
    assert again.solver == plan.solver


def test_plan_file_is_enough_to_rebuild_the_optimum(plan, tmp_path):
    pytest.importorskip("cvxpy")
    from wholebody_cwc.solvers.cvxpy_reference import solve_reference

    data = json.loads(plan.save(tmp_path / "plan.json").read_text())
    reference = solve_reference(data)
    assert reference["status"] == "optimal"
    assert reference["objective"] == pytest.approx(plan.solver["objective"], rel=1e-6)
    np.testing.assert_allclose(reference["values"]["r"], plan.r, atol=1e-5)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(version=2), "version"),
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d["trajectory"].pop("rd"), "rd"),
        (lambda d: d["trajectory"].update(r=[[0, 0, 0]]), "shape"),
    ],
)
def test_malformed_plan_file(plan, tmp_path, mutate, message):
    data = plan.to_dict()
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(PlanFileError, match=message):
        CentroidalPlan.load(path)
    path.write_text("{not json")
    with pytest.raises(PlanFileError, match="JSON"):
        CentroidalPlan.load(path)


def test_tilted_contacts_plan_is_consistent(talos):
    schedule = tilted_schedule(talos, mu=0.6)
    planner = CwcPlanner(
        schedule, talos.mass, nominal_com_height=talos.nominal_com_height, regions="paper-box"
    )
    plan = planner.plan(BoundaryConditions(initial_com=talos.nominal_com))
    assert np.all(plan.integration_residuals() <= 1e-8)
    for i in range(plan.n_knots):
        cone = planner.cones[plan.phase[i]]
        assert cone.margin(plan.wrench[i], plan.disturbance_points[i]) == pytest.approx(
            plan.margin[i], rel=1e-6, abs=1e-6
        )
    assert plan.margin.min() > 0


def test_low_friction_on_tilt_is_infeasible_and_names_the_phase(talos):
    schedule = tilted_schedule(talos, mu=0.05)
    planner = CwcPlanner(
        schedule, talos.mass, nominal_com_height=talos.nominal_com_height, regions="paper-box"
    )
    with pytest.raises(PlanningError, match="phase") as info:
        planner.plan(BoundaryConditions(initial_com=talos.nominal_com))
    assert info.value.phase is not None and info.value.phase >= 1
    assert "friction" in str(info.value)


def test_region_excluding_stance_is_infeasible(talos, walk):
    planner, boundary = walk
    regions = paper_box_regions(planner.schedule, talos.nominal_com_height)
    bad = 3
    center = planner.schedule.phases[bad].support_center + [0.0, 0.6, 0.88]
    regions[bad] = ComPolytope.box(center, [0.1, 0.1, 0.1])
    other = CwcPlanner(planner.schedule, talos.mass, regions=regions)
    with pytest.raises(PlanningError, match="phase 3") as info:
        other.plan(boundary)
    assert info.value.phase == bad


def test_timing_too_short_is_reported(talos):
    left, right, steps = flat_walk_footsteps(talos, 2, 0.2)
    # The CoM must reach a region far to the side within one 50 ms knot.
    timing = GaitTiming(
        dt=0.05,
        initial_double_support=0.05,
        single_support=0.1,
        double_support=0.05,
        final_double_support=0.1,
    )
    schedule = ContactSchedule.from_footsteps(left, right, steps, timing)
    regions = paper_box_regions(schedule, talos.nominal_com_height)
    regions[1] = ComPolytope.box(
        schedule.phases[1].support_center + [0, 0, 0.877], [0.05, 0.05, 0.05]
    )
    planner = CwcPlanner(schedule, talos.mass, regions=regions)
    boundary = BoundaryConditions(initial_com=talos.nominal_com)
    with pytest.raises(PlanningError, match="knot") as info:
        planner.plan(boundary)
    assert info.value.knot is not None
    relaxed = planner.plan(boundary, relax=True)
    assert relaxed.extra["violations"]
    assert relaxed.extra["violations"][0]["knot"] == info.value.knot


def test_bad_weights_raise():
    from wholebody_cwc import InvalidInputError

    with pytest.raises(InvalidInputError, match="margin"):
        CwcWeights(margin=-1.0)
    with pytest.raises(InvalidInputError, match="com_acceleration"):
        CwcWeights(com_acceleration=float("nan"))


@pytest.fixture(scope="module")
def ellipsoid_plan(walk):
    planner, boundary = walk
    ellipsoidal = CwcPlanner(
        planner.schedule,
        planner.mass,
        "talos",
        regions="paper-ellipsoid",
        nominal_com_height=0.8767,
    )
    return ellipsoidal, ellipsoidal.plan(boundary)


def test_ellipsoid_inside_its_box(walk):
    from wholebody_cwc import ComEllipsoid

    planner, _ = walk
    for box in planner.regions:
        ellipsoid = ComEllipsoid.inscribed_in_box(box)
        points = ellipsoid.boundary_points(500)
        assert np.all(box.A @ points.T <= box.b[:, None] + 1e-12)
        np.testing.assert_allclose(ellipsoid.semi_axes, np.sort(box.box_half_sizes))


def test_ellipsoid_inscribed_in_general_polytope():
    from wholebody_cwc import ComEllipsoid

    # a tilted prism: a box cut by a slanted plane
    a = np.vstack([np.eye(3), -np.eye(3), [[0.5, 0.0, 1.0]]])
    b = np.array([0.2, 0.15, 1.0, 0.2, 0.15, -0.8, 1.1])
    polytope = ComPolytope.from_halfspaces(a, b)
    ellipsoid = ComEllipsoid.inscribed_in_polytope(polytope)
    points = ellipsoid.boundary_points(2000)
    assert np.all(a @ points.T <= b[:, None] + 1e-7)
    assert ellipsoid.semi_axes.min() > 0.02


def test_ellipsoid_plan_is_consistent(ellipsoid_plan):
    planner, plan = ellipsoid_plan
    assert plan.com_region["kind"] == "ellipsoid"
    assert plan.solver["name"] == "clarabel"
    assert np.all(plan.integration_residuals() <= 1e-8)
    assert np.all(plan.s >= plan.k_G_l1 - 1e-6)  # eq. 22 bounds |k_G|_1 at every knot
    for i in range(plan.n_knots):
        region = planner.regions[plan.phase[i]]
        assert region.contains(plan.r[i], 1e-6)
        cone = planner.cones[plan.phase[i]]
        assert cone.margin(plan.wrench[i], plan.disturbance_points[i]) == pytest.approx(
            plan.margin[i], rel=1e-5, abs=1e-5
        )
        # literal eq. 21c at the solution: s is the exact worst case over the ellipsoid
        w = np.linalg.cholesky(np.linalg.inv(region.Q)).T
        bound = max(
            alpha @ plan.k_O[i]
            + plan.mass * alpha @ np.cross(plan.rd[i], region.center)
            + plan.mass * np.linalg.norm(w @ np.cross(alpha, plan.rd[i]))
            for alpha in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        )
        assert plan.s[i] == pytest.approx(bound, abs=1e-5)


def test_literal_eq22_reaches_the_same_optimum(ellipsoid_plan, tmp_path):
    pytest.importorskip("cvxpy")
    from wholebody_cwc.solvers.cvxpy_reference import solve_reference

    _, plan = ellipsoid_plan
    data = json.loads(plan.save(tmp_path / "plan.json").read_text())
    assert data["com_region"]["per_phase"][0].keys() == {"center", "Q"}
    reference = solve_reference(data)
    assert reference["objective"] == pytest.approx(plan.solver["objective"], rel=1e-6)
    np.testing.assert_allclose(reference["values"]["r"], plan.r, atol=1e-5)


@pytest.mark.parametrize("regions", ["derived", "derived-ellipsoid"])
def test_derived_region_plans_are_consistent(talos, regions):
    """Issue 4: plans with kinematic regions pass the centroidal-consistency checks."""
    planner, boundary = walk_planner(talos, *flat_walk_footsteps(talos, 2, 0.2), regions=regions)
    plan = planner.plan(boundary)
    assert np.all(plan.integration_residuals() <= 1e-8)
    assert np.all(plan.s >= plan.k_G_l1 - 1e-6)
    for i in range(plan.n_knots):
        region = planner.regions[plan.phase[i]]
        assert region.contains(plan.r[i], 1e-6)
        cone = planner.cones[plan.phase[i]]
        _, residual = nnls(cone.generators, plan.wrench[i], maxiter=10000)
        assert residual <= 1e-6 * np.linalg.norm(plan.wrench[i])
        assert cone.margin(plan.wrench[i], plan.disturbance_points[i]) == pytest.approx(
            plan.margin[i], rel=1e-5, abs=1e-5)
    np.testing.assert_allclose(plan.r[0], talos.nominal_com, atol=1e-7)
    np.testing.assert_allclose(plan.rd[-1], 0.0, atol=1e-7)


def test_region_kinds_polytope_and_ellipsoid(tmp_path):
    """``--region polytope|ellipsoid`` picks that kind of the default region's family."""
    from wholebody_cwc import InvalidInputError
    from wholebody_cwc.cli import main
    from wholebody_cwc.planning.planner import region_of_kind

    assert region_of_kind("ellipsoid") == "derived-ellipsoid"
    assert region_of_kind("ellipsoid", "paper-box") == "paper-ellipsoid"
    assert region_of_kind("polytope", "paper-ellipsoid") == "paper-box"
    assert region_of_kind("polytope", "gait-box") == "gait-box"
    assert region_of_kind("kinematic", "paper-box") == "kinematic"
    with pytest.raises(InvalidInputError, match="gait-box has no ellipsoidal variant"):
        region_of_kind("ellipsoid", "gait-box")

    out = tmp_path / "plan.json"
    command = ["plan", "--scenario", "paper-tilted", "--region", "ellipsoid", "--out", str(out)]
    assert main(command) == 0
    written = CentroidalPlan.load(out)
    assert written.com_region["kind"] == "ellipsoid"
    # the scenario's region is the paper box: its ellipsoid variant is the paper's ellipsoid
    scenario = get_scenario("paper-tilted")
    reference = CwcPlanner(
        scenario.schedule,
        scenario.robot.mass,
        scenario.robot.name,
        regions="paper-ellipsoid",
        margin_lower_bound=scenario.margin_lower_bound,
        nominal_com_height=scenario.robot.nominal_com_height,
    ).plan(BoundaryConditions(initial_com=scenario.initial_com))
    assert written.solver["objective"] == pytest.approx(reference.solver["objective"], rel=1e-9)


def test_pruned_vertices_of_eq_18_attain_the_same_maximum():
    """extreme_vertices keeps, per α, every vertex that can attain max_v α.(v × ṙ) (exact)."""
    from wholebody_cwc.planning.problem import SIGNS, extreme_vertices

    rng = np.random.default_rng(18)
    vertices = rng.normal(size=(20, 3)) * [0.1, 0.1, 0.05] + [0.0, 0.0, 0.9]
    kept_v, kept_a = extreme_vertices(vertices)
    assert len(kept_v) < 8 * len(vertices)
    for rd in rng.normal(size=(200, 3)):
        for alpha in SIGNS:
            full = np.max(np.cross(vertices, rd) @ alpha)
            mine = kept_v[np.all(kept_a == alpha, axis=1)]
            assert np.max(np.cross(mine, rd) @ alpha) == pytest.approx(full, abs=1e-12)
    box = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    assert len(extreme_vertices(box)[0]) == 8 * 6  # a hexagon per α
