"""The tilted course for each robot: G1 walks its scaled course, Talos tracks the ZMP baseline."""

import numpy as np
import pytest

from wholebody_cwc.contact.terrain import Terrain
from wholebody_cwc.exceptions import InvalidInputError, PlanningError
from wholebody_cwc.planning.planner import CwcPlanner
from wholebody_cwc.planning.problem import BoundaryConditions
from wholebody_cwc.planning.zmp_baseline import support_heights
from wholebody_cwc.robot.humanoid import Humanoid
from wholebody_cwc.walk import (
    LEVEL_FRICTION_EDGES,
    TILTED_FRICTION_EDGES,
    ankle_roll_limit_deg,
    default_friction_edges,
    make_terrain,
    run_walk,
    tilted_course_size,
    walk_schedule,
)

BAR = 1e-3  # CoM and stance soles within 1 mm of the plan at every sample


def test_talos_gets_the_paper_course_and_g1_a_half_size_one():
    paper = Terrain.tilted_course()
    for robot in (None, "talos"):
        course = make_terrain("tilted", robot)
        assert course.description == paper.description
        for ours, theirs in zip(course.surfaces, paper.surfaces, strict=True):
            np.testing.assert_array_equal(ours.position, theirs.position)
            np.testing.assert_array_equal(ours.rotation, theirs.rotation)
    g1 = make_terrain("tilted", "g1")
    blocks = [s for s in g1.surfaces if s.name.startswith("block_")]
    assert len(blocks) == 8
    np.testing.assert_allclose([b.size for b in blocks], 0.2)
    assert max(b.tilt_deg for b in blocks) == pytest.approx(3.0)
    assert {round(float(b.position[2]), 6) for b in blocks} == {0.075, 0.15}
    assert {s.mu for s in g1.surfaces} == {0.4}


def test_first_guess_for_other_robots_uses_com_height_and_ankle_roll():
    g1 = Humanoid.from_name("g1")
    talos = Humanoid.from_name("talos")
    assert ankle_roll_limit_deg(talos) == pytest.approx(30.0, abs=1e-3)
    assert ankle_roll_limit_deg(g1) == pytest.approx(15.0, abs=1e-3)
    assert tilted_course_size(talos) == (1.0, 15.0)

    class Unlisted:  # a G1-like robot without a measured course
        name = "unlisted"
        nominal_com_height = g1.nominal_com_height
        model, q_nominal = g1.model, g1.q_nominal
        frame_id, sole_frame = g1.frame_id, g1.sole_frame

    assert tilted_course_size(Unlisted()) == (0.77, 7.5)


def test_g1_walks_its_tilted_course():
    result = run_walk("g1", "tilted", out=None, progress=False)
    assert result.plan.planner == "cwc"
    assert result.plan.com_region["kind"] == "polytope"
    assert len(result.schedule.phases) == 17
    report = result.report
    assert report.com_error_max <= BAR
    assert report.stance_position_error_max <= BAR
    assert report.stance_angle_error_max <= 0.5
    assert report.joint_limit_violation_count == 0
    assert not np.any(result.evaluation.friction_violation)
    # tilted soles: the 8-edge pyramid (default_friction_edges), whose plan the whole body can
    # follow within its torque limits and inside the plan's cones at every sample (measured
    # 0.93x and a margin of 2.6; with 4 edges 2.96x at the shoulder and -3.9)
    assert result.plan.extra["friction_pyramid"]["n_edges"] == TILTED_FRICTION_EDGES
    dynamics = result.dynamics
    assert dynamics.worst_torque["ratio"] <= 1.0, dynamics.worst_torque
    assert dynamics.margin_min > 0.0, dynamics.summary_line()


def test_default_friction_edges_follow_the_soles():
    talos = Humanoid.from_name("talos")
    assert default_friction_edges(walk_schedule("flat", talos, 2)[3]) == LEVEL_FRICTION_EDGES == 4
    assert default_friction_edges(walk_schedule("stairs", talos)[3]) == LEVEL_FRICTION_EDGES
    assert default_friction_edges(walk_schedule("tilted", talos)[3]) == TILTED_FRICTION_EDGES == 8
    for bad in (2, 4.0, True, "8"):
        with pytest.raises(InvalidInputError, match="friction_edges"):
            run_walk(talos, "flat", steps=2, out=None, progress=False, friction_edges=bad)


def test_zmp_height_follows_the_lower_stance_sole():
    talos = Humanoid.from_name("talos")
    _, _, _, schedule = walk_schedule("tilted", talos)
    times, heights = support_heights(schedule)
    for phase in schedule.phases:
        low = min(c.center[2] for c in phase.contacts)
        if phase.kind == "double":
            np.testing.assert_allclose(np.interp([phase.start, phase.end], times, heights), low)
    # flat ground: one height
    _, _, _, flat = walk_schedule("flat", talos, 4)
    np.testing.assert_array_equal(support_heights(flat)[1], 0.0)


def test_talos_tracks_the_zmp_plan_on_the_tilted_course():
    result = run_walk("talos", "tilted", planner="zmp", out=None, progress=False)
    plan, report = result.plan, result.report
    assert plan.planner == "zmp"
    h = result.robot.nominal_com_height
    for k, phase in enumerate(plan.phases):
        if phase["kind"] == "double":
            low = min(np.mean(c["points"], axis=0)[2] for c in phase["contacts"])
            np.testing.assert_allclose(plan.r[plan.phase == k, 2], low + h, atol=1e-9)
    assert report.com_error_max <= BAR
    assert report.stance_position_error_max <= BAR
    assert report.joint_limit_violation_count == 0
    # the true CWC margin: the ZMP plan still leaves the cone on this course (the paper's claim)
    assert plan.margin.min() < 0


def test_infeasible_tilted_course_is_diagnosed():
    """A schedule whose CoM regions leave no transition: the diagnosis names phase and knot.

    The regions are the derived ones with the former placement (the per-foot polytopes rotated
    with the 15 deg soles, ``placement="pose"``): they leave Talos's 0.45 s tilted double
    supports no feasible transition. Its relaxed problem is badly scaled (PIQP's ``sparse_ldlt``
    KKT needed 500 iterations on it).
    """
    from wholebody_cwc.planning.planner import _intersect, gait_boxes
    from wholebody_cwc.regions.derived import derived_regions

    talos = Humanoid.from_name("talos")
    _, left, right, schedule = walk_schedule("tilted", talos)
    kinematic = derived_regions(schedule, talos, placement="pose")
    boxes = gait_boxes(schedule, talos.nominal_com_height, kinematic)
    regions = [_intersect(k, b) or b for k, b in zip(kinematic, boxes, strict=True)]
    planner = CwcPlanner(schedule, talos.mass, talos.name, regions=regions,
                         nominal_com_height=talos.nominal_com_height)
    with pytest.raises(PlanningError, match="infeasible schedule: knot") as info:
        planner.plan(BoundaryConditions(initial_com=talos.nominal_com_over(left, right)))
    error = info.value
    assert error.phase is not None and error.knot is not None
    assert schedule.phase_of_knot[error.knot] == error.phase
    assert " m in the least-violating plan" in str(error)