"""Terrain courses, footsteps on them, the paper-tilted scenario and the trajectory evaluator."""

import json
import time

import numpy as np
import pytest

from wholebody_cwc import (
    BoundaryConditions,
    ContactPhase,
    ContactSchedule,
    ContactSurface,
    CwcPlanner,
    CwcWeights,
    GaitTiming,
)
from wholebody_cwc.contact.footsteps import (
    FootstepFileError,
    check_sole_on_terrain,
    footsteps_for_terrain,
    load_footsteps,
    rotation_to_rpy,
    save_footsteps,
)
from wholebody_cwc.contact.terrain import Terrain
from wholebody_cwc.geometry.spatial import rotation_about_axis, rpy_to_rotation
from wholebody_cwc.planning.evaluation import evaluate_plan, evaluate_trajectory
from wholebody_cwc.planning.scenarios import SCENARIOS, paper_flat, paper_tilted

G = 9.81


# ----------------------------------------------------------------------------- fixtures
def _paper_plan(scenario, talos):
    planner = CwcPlanner(
        scenario.schedule,
        talos.mass,
        "talos",
        nominal_com_height=talos.nominal_com_height,
        regions="paper-box",
    )
    plan = planner.plan(BoundaryConditions(initial_com=scenario.initial_com))
    return scenario, planner, plan


@pytest.fixture(scope="module")
def tilted(talos):
    return _paper_plan(paper_tilted(talos), talos)


@pytest.fixture(scope="module")
def flat(talos):
    return _paper_plan(paper_flat(talos), talos)


def static_stance(talos, mu, rotation=None, n=11):
    """Both nominal soles (optionally re-oriented), one phase, the CoM at rest above them."""
    q = talos.q_nominal
    soles = [talos.sole_contact(q, foot, mu) for foot in ("left", "right")]
    if rotation is not None:
        soles = [ContactSurface(s.name, s.position, rotation, s.vertices, mu) for s in soles]
    phase = ContactPhase(tuple(soles), ("left", "right"), 0.0, 1.0)
    t = np.linspace(0.0, 1.0, n)
    r = np.tile(talos.nominal_com, (n, 1))
    return [phase], t, r


# ----------------------------------------------------------------------------- scenario
def test_paper_tilted_has_268_knots_and_4556_paper_variables(talos, tilted):
    scenario, _, _ = tilted
    assert scenario.schedule.n_knots == 268
    assert SCENARIOS["paper-tilted"] is paper_tilted
    assert scenario.schedule.duration == pytest.approx(13.35)
    assert len(scenario.schedule.phases) == 1 + 2 * 8
    planner = CwcPlanner(
        scenario.schedule,
        talos.mass,
        momentum_bound="vertices",
        nominal_com_height=talos.nominal_com_height,
        regions="paper-box",
    )
    problem = planner.problem(BoundaryConditions(initial_com=scenario.initial_com), CwcWeights())
    assert problem.n_paper_variables == 4556  # the paper's count for 268 samples
    mus = {c.mu for p in scenario.schedule.phases for c in p.contacts}
    assert mus == {0.4}


def test_paper_tilted_plan_is_feasible_and_can_keep_a_positive_margin(talos, tilted):
    scenario, planner, plan = tilted
    assert plan.margin.min() >= -1e-7
    # the sum objective lets ε touch 0 at some single-support knots; a floor keeps it positive
    floored = CwcPlanner(
        scenario.schedule,
        talos.mass,
        nominal_com_height=talos.nominal_com_height,
        margin_lower_bound=10.0,
        cache=planner.cache,
        regions="paper-box",
    ).plan(BoundaryConditions(initial_com=scenario.initial_com))
    assert floored.margin.min() >= 10.0 - 1e-6


# ----------------------------------------------------------------------------- terrain
@pytest.mark.parametrize(
    "terrain",
    [Terrain.flat(), Terrain.tilted_course(), Terrain.stairs(), Terrain.tilted_course(n_rows=7)],
    ids=["flat", "tilted", "stairs", "tilted7"],
)
def test_surfaces_are_where_their_boxes_are_drawn(terrain):
    for surface in terrain.surfaces:
        box = terrain.box_of(surface.name)
        assert box is not None
        np.testing.assert_allclose(box.top_center, surface.position, atol=1e-12)
        np.testing.assert_allclose(box.top_normal, surface.normal, atol=1e-12)
        np.testing.assert_allclose(box.rotation, surface.rotation, atol=1e-12)
        np.testing.assert_allclose(box.size[:2], surface.size, atol=1e-12)
        found = terrain.surface_at(*surface.position[:2])  # itself, or a block above it
        assert found is surface or found.height_at(*surface.position[:2]) > surface.position[2]
        if found is surface:
            assert terrain.height_at(*surface.position[:2]) == pytest.approx(surface.position[2])
    # boxes that carry no face (pedestals) stay below the faces above them
    for box in terrain.boxes:
        if box.surface is None:
            surface = terrain.surface_at(*box.center[:2])
            assert box.center[2] + 0.5 * box.size[2] < surface.points[:, 2].min()


def test_tilted_course_dimensions():
    terrain = Terrain.tilted_course()
    blocks = [s for s in terrain.surfaces if s.name.startswith("block")]
    assert len(blocks) == 8 and len(terrain.footholds) == 8
    for block in blocks:
        assert block.tilt_deg == pytest.approx(15.0)
        assert block.mu == 0.4
        np.testing.assert_allclose(block.size, [0.4, 0.4])
    heights = [terrain.surface(f"block_{k}_left").position[2] for k in range(4)]
    np.testing.assert_allclose(heights, [0.15, 0.30, 0.30, 0.15])
    # checkerboard of pitch (normal in the x-z plane) and roll (normal in the y-z plane)
    left0, right0 = terrain.surface("block_0_left"), terrain.surface("block_0_right")
    assert left0.normal[0] > 0.25 and abs(left0.normal[1]) < 1e-12  # pitch +15: down along +x
    assert right0.normal[1] < -0.25 and abs(right0.normal[0]) < 1e-12  # roll +15: up to +y
    assert terrain.surface_at(0.0, 5.0) is None  # beside the course: nothing
    assert terrain.surface_at(0.0, 0.0).name == "ground"
    assert terrain.surface_at(0.4, 0.1).name == "block_0_left"  # the block hides the ground


def test_stairs_dimensions():
    terrain = Terrain.stairs(rise=0.17, run=0.28, n_steps=3, width=0.9, mu=0.7)
    for k in range(1, 4):
        step = terrain.surface(f"step_{k}")
        assert step.position[2] == pytest.approx(0.17 * k)
        np.testing.assert_allclose(step.size, [0.28, 0.9])
        assert step.mu == 0.7 and step.tilt_deg == 0.0


# ----------------------------------------------------------------------------- footsteps
@pytest.mark.parametrize(
    "terrain, n_steps",
    [(Terrain.tilted_course(), None), (Terrain.stairs(), None), (Terrain.flat(0.8), 5)],
    ids=["tilted", "stairs", "flat"],
)
def test_footsteps_lie_on_their_surfaces(talos, terrain, n_steps):
    left, right, steps = footsteps_for_terrain(terrain, talos, n_steps)
    soles = [left, right] + [step.surface for step in steps]
    for sole in soles:
        surface = check_sole_on_terrain(sole, terrain, sole.name, plane_tolerance=1e-9)
        distance = (sole.points - surface.position) @ surface.normal
        np.testing.assert_allclose(distance, 0.0, atol=1e-12)  # on the face's plane
        np.testing.assert_allclose(sole.rotation, surface.rotation, atol=1e-12)
        np.testing.assert_allclose(sole.vertices, talos.sole_vertices)
        assert sole.mu == surface.mu
    feet = [step.foot for step in steps]
    if terrain.name == "tilted-course":
        assert feet == ["left", "right"] * 4
        for step in steps:  # each foot on its own column's block
            assert terrain.surface_at(*step.surface.center[:2]).name.endswith(step.foot)
    if terrain.name == "stairs":
        assert feet == ["left", "right", "left", "right", "left"]  # passing gait + closing step
        heights = [terrain.surface_at(*s.surface.center[:2]).name for s in steps]
        assert heights == ["step_1", "step_2", "step_3", "step_4", "step_4"]
    assert all(a != b for a, b in zip(feet[:-1], feet[1:], strict=False))


def test_footsteps_file_round_trip(talos, tmp_path):
    terrain = Terrain.tilted_course()
    left, right, steps = footsteps_for_terrain(terrain, talos)
    for suffix in (".toml", ".json"):
        path = save_footsteps(tmp_path / f"steps{suffix}", left, right, steps)
        left2, right2, steps2 = load_footsteps(path, talos, terrain)
        for a, b in zip(
            [left, right] + [s.surface for s in steps],
            [left2, right2] + [s.surface for s in steps2],
            strict=True,
        ):
            np.testing.assert_allclose(a.points, b.points, atol=1e-12)
            assert a.mu == b.mu and a.name == b.name
        assert [s.foot for s in steps] == [s.foot for s in steps2]


def write_toml(tmp_path, steps, name="steps.toml", header="mu = 0.4\n"):
    lines = [header]
    for step in steps:
        lines.append("[[steps]]")
        lines += [f"{key} = {value}" for key, value in step.items()]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_footsteps_file_schema_with_rpy_and_terrain_mu(talos, tmp_path):
    terrain = Terrain.tilted_course()
    block = terrain.surface("block_0_left")
    rpy = rotation_to_rpy(block.rotation)
    np.testing.assert_allclose(rpy_to_rotation(*rpy), block.rotation, atol=1e-12)
    origin = block.position - block.rotation[:, :2] @ talos.sole_vertices.mean(axis=0)
    path = tmp_path / "steps.json"
    path.write_text(
        json.dumps({"steps": [{"foot": "left", "position": origin.tolist(), "rpy": rpy.tolist()}]})
    )
    _, _, steps = load_footsteps(path, talos, terrain)
    assert steps[0].surface.mu == 0.4  # from the block
    np.testing.assert_allclose(steps[0].surface.center, block.position, atol=1e-12)
    with pytest.raises(FootstepFileError, match="no friction coefficient"):
        load_footsteps(path, talos)  # no terrain and no mu


@pytest.mark.parametrize(
    "step, message",
    [
        ({"foot": '"left"', "position": "[10.0, 0.085, 0.0]"}, r"steps onto nothing"),
        ({"foot": '"left"', "position": "[nan, 0.085, 0.0]"}, r"position.*NaN"),
        ({"foot": '"middle"', "position": "[0.2, 0.085, 0.0]"}, r"foot = 'middle'.*'left' or"),
        ({"position": "[0.2, 0.085, 0.0]"}, r"foot = None.*missing"),
        ({"foot": '"left"', "position": "[0.0, 0.085, 0.05]"}, r"not on the plane.*0.05"),
        (
            {"foot": '"left"', "position": "[0.4054, 0.085, 0.15]"},
            r"not on the plane of surface 'block_0_left'",
        ),
        (
            {"foot": '"left"', "position": "[0.15, 0.085, 0.0]", "rpy": "[0, 0, 0]"},
            r"corner \d .* is over surface 'block_0_left'.*overhangs",
        ),
        ({"foot": '"left"', "positon": "[0.0, 0.085, 0.0]"}, r"unknown key.*positon"),
        ({"foot": '"left"', "position": "[0.0, 0.085]"}, r"shape \(2,\); expected \(3,\)"),
    ],
    ids=[
        "onto-nothing",
        "nan",
        "unknown-foot",
        "no-foot",
        "above-plane",
        "tilted-block-flat-sole",
        "overhang",
        "typo",
        "shape",
    ],
)
def test_footsteps_file_errors(talos, tmp_path, step, message):
    terrain = Terrain.tilted_course()
    path = write_toml(tmp_path, [step])
    with pytest.raises(FootstepFileError, match=message) as info:
        load_footsteps(path, talos, terrain)
    assert "steps[0]" in str(info.value) and str(path) in str(info.value)


def test_footsteps_file_errors_in_json_and_syntax(talos, tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"mu": 0.5, "steps": [{"foot": "left", "position": [NaN, 0, 0]}]}')
    with pytest.raises(FootstepFileError, match="NaN"):
        load_footsteps(path, talos)
    path.write_text('{"steps": [')
    with pytest.raises(FootstepFileError, match="not valid JSON"):
        load_footsteps(path, talos)
    with pytest.raises(FootstepFileError, match="extension"):
        load_footsteps(tmp_path / "steps.yaml", talos)


# ----------------------------------------------------------------------------- evaluator
@pytest.mark.parametrize("case", ["flat", "tilted"])
def test_evaluator_finds_no_violation_on_cwc_plans(case, request):
    scenario, planner, plan = request.getfixturevalue(case)
    for friction in ("coulomb", "pyramid"):
        evaluation = evaluate_plan(plan, friction=friction, cache=planner.cache)
        assert evaluation.n_friction_violations == 0
        assert evaluation.friction_usage.max() <= 1.0 + 1e-6
        assert np.all(evaluation.wrench_reproduced)
        assert evaluation.force_residual.max() < 1e-4  # N
        assert evaluation.torque_residual.max() < 1e-4  # N m
        assert len(evaluation.margin_violations) == 0
        np.testing.assert_allclose(evaluation.margin, plan.margin, atol=1e-6)
        np.testing.assert_allclose(evaluation.wrench, plan.wrench)
    if case == "flat":
        assert evaluation.zmp_defined.all() and evaluation.zmp_inside.all()
    else:
        # only the initial stance on the ground is flat; the blocks are tilted
        assert 0 < evaluation.zmp_defined.sum() < plan.n_knots
        assert evaluation.zmp_inside[evaluation.zmp_defined].all()
    assert "0 knots violate" in evaluation.summary()


def test_evaluator_forces_reproduce_the_wrench(tilted):
    scenario, planner, plan = tilted
    evaluation = evaluate_plan(plan, cache=planner.cache)
    # independent Newton-Euler check of the returned point forces, about the origin
    f = np.nan_to_num(evaluation.point_forces)
    p = np.nan_to_num(evaluation.point_positions)
    np.testing.assert_allclose(f.sum(axis=1), plan.wrench[:, :3], atol=1e-4)
    np.testing.assert_allclose(np.cross(p, f).sum(axis=1), plan.wrench[:, 3:], atol=1e-4)
    np.testing.assert_allclose(np.nansum(evaluation.contact_forces, axis=1), f.sum(axis=1))
    # every point force inside its exact Coulomb cone
    assert np.nanmax(evaluation.friction_excess) < 1e-6
    assert np.all(np.nan_to_num(evaluation.normal_force) >= -1e-6)


def test_evaluator_on_a_schedule_matches_the_plan(tilted, talos):
    scenario, planner, plan = tilted
    a = evaluate_trajectory(
        plan.t, plan.r, plan.rdd, plan.k_O_dot, scenario.schedule, talos.mass, cache=planner.cache
    )
    b = evaluate_plan(plan, cache=planner.cache)
    np.testing.assert_array_equal(a.phase, plan.phase)
    np.testing.assert_allclose(a.margin, b.margin, atol=1e-9)


def test_evaluator_flags_sliding_on_low_friction_flat_ground(talos):
    phases, t, r = static_stance(talos, mu=0.3)
    rdd = np.zeros_like(r)
    rdd[:, 0] = 4.0  # |f_t| / f_n = 4 / 9.81 = 0.408 > 0.3
    evaluation = evaluate_trajectory(t, r, rdd, np.zeros_like(r), phases, talos.mass)
    assert evaluation.n_friction_violations == len(t)
    assert evaluation.worst_friction["ratio"] == pytest.approx(4.0 / G, rel=1e-3)
    assert evaluation.worst_friction["mu"] == 0.3
    assert np.all(evaluation.friction_usage > 1.3)
    assert np.all(evaluation.wrench_reproduced)  # the forces still make the wrench ...
    assert np.all(evaluation.force_residual < 1e-4)
    assert np.nanmin(evaluation.friction_excess.max(axis=1)) > 1.0  # ... outside the cone [N]
    assert np.all(evaluation.margin < 0)
    assert evaluation.zmp_inside.all()  # the ZMP criterion alone misses it
    assert f"{len(t)} knots violate" in evaluation.summary()


def test_evaluator_flags_vertical_force_on_a_tilted_stance(talos):
    phases, t, r = static_stance(talos, mu=0.3, rotation=rotation_about_axis([0, 1, 0], 0.35))
    zero = np.zeros_like(r)
    evaluation = evaluate_trajectory(t, r, zero, zero, phases, talos.mass)
    assert evaluation.n_friction_violations == len(t)
    assert evaluation.worst_friction["ratio"] == pytest.approx(np.tan(0.35), rel=1e-3)
    assert not evaluation.zmp_defined.any()  # tilted: no ZMP
    assert np.all(evaluation.margin < 0)
    # mu = 0.5 > tan(20 deg) = 0.364: the exact Coulomb cone holds the stance, but the 4-edge
    # inner pyramid (|f_x| <= mu / sqrt(2) f_z = 0.354 f_z) of the CWC margin does not
    phases, t, r = static_stance(talos, mu=0.5, rotation=rotation_about_axis([0, 1, 0], 0.35))
    evaluation = evaluate_trajectory(t, r, zero, zero, phases, talos.mass)
    assert evaluation.n_friction_violations == 0 and np.all(evaluation.margin < 0)
    pyramid = evaluate_trajectory(t, r, zero, zero, phases, talos.mass, friction="pyramid")
    assert pyramid.n_friction_violations == len(t)
    # mu = 0.6: both hold it
    phases, t, r = static_stance(talos, mu=0.6, rotation=rotation_about_axis([0, 1, 0], 0.35))
    evaluation = evaluate_trajectory(t, r, zero, zero, phases, talos.mass, friction="pyramid")
    assert evaluation.n_friction_violations == 0 and np.all(evaluation.margin > 0)


def test_zmp_inside_for_a_static_stance_and_outside_when_tipping(talos):
    phases, t, r = static_stance(talos, mu=1.0)
    zero = np.zeros_like(r)
    evaluation = evaluate_trajectory(t, r, zero, zero, phases, talos.mass)
    assert evaluation.zmp_inside.all()
    np.testing.assert_allclose(evaluation.zmp[:, :2], r[:, :2], atol=1e-12)  # ZMP under the CoM
    points = np.vstack([c.points for c in phases[0].contacts])
    front = points[:, 0].max()
    assert evaluation.zmp_distance[0] == pytest.approx(
        min(front - r[0, 0], r[0, 0] - points[:, 0].min(), points[:, 1].max() - r[0, 1]), abs=1e-9
    )
    np.testing.assert_allclose(evaluation.wrench_reproduced, True)
    # the CoM 0.5 m ahead of the feet: ZMP outside, tipping (no unilateral forces reproduce it)
    r_ahead = r + [0.5, 0.0, 0.0]
    evaluation = evaluate_trajectory(t, r_ahead, zero, zero, phases, talos.mass)
    assert not evaluation.zmp_inside.any()
    assert evaluation.zmp_distance[0] == pytest.approx(-(r_ahead[0, 0] - front), abs=1e-9)
    assert not evaluation.wrench_reproduced.any()
    weight = talos.mass * G
    assert evaluation.torque_residual[0] == pytest.approx(
        weight * (r_ahead[0, 0] - front), rel=1e-3
    )


def test_evaluation_of_549_knots_is_fast(flat):
    scenario, planner, plan = flat
    assert plan.n_knots == 549
    start = time.perf_counter()
    evaluate_plan(plan, cache=planner.cache)
    assert time.perf_counter() - start < 2.0


def test_evaluator_rejects_bad_input(talos):
    phases, t, r = static_stance(talos, mu=1.0)
    zero = np.zeros_like(r)
    bad = r.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"r contains NaN.*\[3, 1\]"):
        evaluate_trajectory(t, bad, zero, zero, phases, talos.mass)
    with pytest.raises(ValueError, match=r"rdd has shape \(11, 2\)"):
        evaluate_trajectory(t, r, zero[:, :2], zero, phases, talos.mass)
    with pytest.raises(ValueError, match="friction = 'exact'"):
        evaluate_trajectory(t, r, zero, zero, phases, talos.mass, friction="exact")
    with pytest.raises(ValueError, match="exceed the phases"):
        evaluate_trajectory(t + 5.0, r, zero, zero, phases, talos.mass)
    schedule = ContactSchedule.from_phases(phases, GaitTiming().dt)
    assert (
        evaluate_trajectory(
            schedule.t,
            np.tile(r[0], (schedule.n_knots, 1)),
            *[np.zeros((schedule.n_knots, 3))] * 2,
            schedule,
            talos.mass,
        ).n_friction_violations
        == 0
    )
