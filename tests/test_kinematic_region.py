"""Kinematic CoM admissible regions (Sec. III-B, eq. 14): cache, geometry and IK soundness."""

import json
import warnings

import numpy as np
import pytest

from wholebody_cwc import (
    BoundaryConditions,
    ComPolytope,
    ContactSchedule,
    ContactSurface,
    CwcPlanner,
    Footstep,
    GaitTiming,
    GeometryError,
    InvalidInputError,
    RobotFileError,
)
from wholebody_cwc.geometry.polytope import (
    halfspaces_from_vertices,
    sample_in_polytope,
    vertices_from_halfspaces,
)
from wholebody_cwc.geometry.spatial import rotation_about_axis, rpy_to_rotation
from wholebody_cwc.planning.scenarios import flat_walk_footsteps
from wholebody_cwc.regions.cache import (
    cache_path,
    load_foot_regions,
    model_fingerprint,
    regenerate_regions,
)
from wholebody_cwc.regions.derived import (
    DEFAULT_MAX_VERTICES,
    derived_regions,
    intersect_placed,
    single_foot_region,
)
from wholebody_cwc.regions.exploration import generate_foot_regions
from wholebody_cwc.regions.foot_region import FootCoMRegion
from wholebody_cwc.regions.soundness import soundness_check

TIMING = GaitTiming(dt=0.05)
#: Tilted course per robot: (tilt [deg], step length [m], rise per step [m]).
TILTED = {"talos": (15.0, 0.25, 0.05), "g1": (10.0, 0.15, 0.02)}


@pytest.fixture(scope="module", params=["talos", "g1"])
def robot(request, talos, g1):
    return {"talos": talos, "g1": g1}[request.param]


def flat_schedule(robot):
    left, right, steps = flat_walk_footsteps(robot, 3, 0.2)
    return ContactSchedule.from_footsteps(left, right, steps, TIMING)


def tilted_schedule(robot, angle, step, rise, mu=0.6):
    """Three steps onto blocks tilted about y, then x (both signs), each higher."""
    q = robot.q_nominal
    left0, right0 = robot.sole_contact(q, "left", mu), robot.sole_contact(q, "right", mu)
    steps = []
    for k, (foot, axis, sign) in enumerate(
        (("left", [0, 1, 0], 1), ("right", [1, 0, 0], -1), ("left", [1, 0, 0], 1)), start=1
    ):
        base = left0 if foot == "left" else right0
        rotation = rotation_about_axis(axis, sign * np.radians(angle))
        position = base.position + np.array([step * k if k < 3 else 2 * step, 0.0, rise * k])
        steps.append(
            Footstep(foot, ContactSurface(f"{foot}{k}", position, rotation, base.vertices, mu))
        )
    return ContactSchedule.from_footsteps(left0, right0, steps, TIMING)


# ---------------------------------------------------------------------------- cache
def test_cache_matches_regeneration(robot, tmp_path):
    """The committed cache is what `wholebody-cwc regions --robot NAME` regenerates (~1 s)."""
    cached = json.loads(cache_path(robot.name).read_text())
    path = regenerate_regions(
        robot,
        seed=cached["seed"],
        n_samples=cached["n_samples"],
        margin=cached["margin"],
        progress=False,
        path=tmp_path / "regions.json",
    )
    fresh = json.loads(path.read_text())
    assert fresh["model_fingerprint"] == cached["model_fingerprint"] == model_fingerprint(robot)
    assert fresh["version"] == cached["version"]
    for foot in ("left", "right"):
        for key in ("A", "b", "vertices", "center", "ray_lengths", "radii"):
            np.testing.assert_allclose(
                fresh["feet"][foot][key], cached["feet"][foot][key], atol=1e-7, err_msg=key
            )


def test_generation_is_seeded(talos):
    small = [generate_foot_regions(talos, seed=3, n_samples=30, progress=False) for _ in range(2)]
    for foot in ("left", "right"):
        np.testing.assert_array_equal(small[0][foot].vertices, small[1][foot].vertices)
        assert small[0][foot].seed == 3 and small[0][foot].n_samples == 30


def test_load_checks_model_and_reports_missing_cache(robot, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fingerprint mismatch for the shipped models
        regions = load_foot_regions(robot)
    assert set(regions) == {"left", "right"}
    with pytest.raises(RobotFileError, match=f"wholebody-cwc regions --robot {robot.name}"):
        load_foot_regions(robot.name, path=tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text('{"format": "something else"}')
    with pytest.raises(RobotFileError, match="regenerate"):
        load_foot_regions(robot.name, path=tmp_path / "bad.json")


# ---------------------------------------------------------------------------- geometry
def test_foot_region_round_trip_and_serialization(robot):
    for region in load_foot_regions(robot).values():
        # V -> H -> V (cdd) gives back the same vertex set
        a, b = halfspaces_from_vertices(region.vertices)
        vertices = vertices_from_halfspaces(a, b)
        assert len(vertices) == len(region.vertices)
        distance = np.linalg.norm(vertices[:, None] - region.vertices[None], axis=2)
        assert np.all(distance.min(axis=1) < 1e-9)
        # H and V describe the same polytope: every vertex is feasible and on >= 3 facets
        tight = np.abs(region.vertices @ region.A.T - region.b) < 1e-9
        assert np.all(tight.sum(axis=1) >= 3)
        assert np.all(region.vertices @ region.A.T <= region.b + 1e-9)
        again = FootCoMRegion.from_dict(json.loads(json.dumps(region.to_dict())))
        np.testing.assert_array_equal(again.A, region.A)
        assert again.contains(region.center)


def test_region_contains_nominal_com_and_excludes_unreachable_points(robot):
    left, right, _ = flat_walk_footsteps(robot, 1, 0.2)
    stance = ContactSchedule.from_footsteps(left, right, [], TIMING)  # one double support
    (region,) = derived_regions(stance, robot)
    assert region.contains(robot.nominal_com)
    for foot, sole in (("left", left), ("right", right)):
        assert not region.contains(sole.center)  # CoM at the sole
        assert not region.contains(sole.center + [0.0, 0.0, 0.2 * robot.nominal_com_height])
        per_foot = load_foot_regions(robot)[foot]
        assert per_foot.contains(per_foot.center)
        assert not per_foot.contains([0.0, 0.0, 0.0])
        assert not per_foot.contains([0.0, 0.0, 2.0])
    assert not region.contains(robot.nominal_com + [0.0, 0.0, 2.0 - robot.nominal_com_height])
    assert not region.contains(robot.nominal_com + [0.0, 0.0, 0.1])  # above straight legs
    low, high = region.vertices[:, 2].min(), region.vertices[:, 2].max()
    assert low > 0.3 * robot.nominal_com_height
    assert robot.nominal_com_height < high < 1.1 * robot.nominal_com_height


def test_tilted_placement_and_intersection(talos, rng):
    regions = load_foot_regions(talos)
    left, right = regions["left"], regions["right"]
    position = np.array([0.25, 0.085, 0.05])
    rotation = rpy_to_rotation(np.radians(10.0), np.radians(15.0), np.radians(20.0))
    placed = single_foot_region(left, position, rotation)
    # vertices move rigidly with the sole and satisfy the placed halfspaces
    np.testing.assert_allclose(placed.vertices, position + left.vertices @ rotation.T)
    assert np.all(placed.vertices @ placed.A.T <= placed.b + 1e-9)
    for point in rng.uniform(-0.5, 0.5, (200, 3)) + left.center:
        assert placed.contains(position + rotation @ point) == left.contains(point)
    # intersection (no pruning) = points in both placed polytopes
    flat_right = [np.array([0.0, -0.085, 0.0]), np.eye(3)]
    a, b, vertices = intersect_placed(
        [(left, position, rotation), (right, *flat_right)], max_vertices=None
    )
    both = [single_foot_region(left, position, rotation), single_foot_region(right, *flat_right)]
    probe = (
        vertices.min(axis=0) - 0.05 + rng.uniform(size=(2000, 3)) * (np.ptp(vertices, axis=0) + 0.1)
    )
    inside = np.all(probe @ a.T <= b + 1e-9, axis=1)
    expected = np.array([all(p.contains(x, 1e-9) for p in both) for x in probe])
    assert inside.sum() > 50 and np.array_equal(inside, expected)
    # pruning keeps a subset of the vertices: the pruned region lies inside both
    _, _, pruned = intersect_placed([(left, position, rotation), (right, *flat_right)], 12)
    assert len(pruned) <= 12
    assert all(p.contains(v, 1e-9) for v in pruned for p in both)


def test_derived_regions_per_phase_budget_and_translation(robot):
    schedule = flat_schedule(robot)
    regions = derived_regions(schedule, robot)
    full = derived_regions(schedule, robot, max_vertices=None)
    assert len(regions) == len(schedule.phases)
    for region, unpruned, phase in zip(regions, full, schedule.phases, strict=True):
        assert 4 <= len(region.vertices) <= DEFAULT_MAX_VERTICES
        assert not region.is_box
        assert all(unpruned.contains(v, 1e-7) for v in region.vertices)  # inner approximation
        for contact in phase.contacts:  # CoM above every stance sole, never at it
            assert not region.contains(contact.center)
    # phases 1 and 5 are single support on the right sole, 0 and 6 the feet side by side, each
    # pair one stride apart: their regions are translates
    for first, second in ((1, 5), (0, 6)):
        shift = (
            schedule.phases[second].contacts[0].position
            - schedule.phases[first].contacts[0].position
        )
        assert np.linalg.norm(shift) > 0.3
        np.testing.assert_allclose(
            regions[second].vertices, regions[first].vertices + shift, atol=1e-12
        )


def test_empty_intersection_names_the_phase(talos):
    left, right, _ = flat_walk_footsteps(talos, 1, 0.2)
    far = ContactSurface("far", left.position + [1.2, 0.0, 0.0], left.rotation, left.vertices, 1.0)
    schedule = ContactSchedule.from_footsteps(left, right, [Footstep("left", far)], TIMING)
    with pytest.raises(GeometryError, match=r"phase 2 \(double support.*'far'"):
        derived_regions(schedule, talos)
    with pytest.raises(GeometryError, match=r"phase 0 .*height_band"):
        derived_regions(
            ContactSchedule.from_phases(schedule.phases[1:2], 0.05), talos, height_band=(2, 3)
        )


def test_height_band_is_a_global_bound(talos):
    schedule = flat_schedule(talos)
    regions = derived_regions(schedule, talos, height_band=(0.80, 0.90))
    for region, phase in zip(regions, schedule.phases, strict=True):
        ground = np.mean([contact.position[2] for contact in phase.contacts])
        assert region.vertices[:, 2].min() == pytest.approx(ground + 0.80, abs=1e-9)
        assert region.vertices[:, 2].max() == pytest.approx(ground + 0.90, abs=1e-9)


# ---------------------------------------------------------------------------- soundness
@pytest.mark.parametrize("course", ["flat", "tilted"])
def test_soundness_whole_body_ik(robot, course):
    """Random CoM points of the regions are reached by IK within 1 mm (40 a phase)."""
    if course == "flat":
        schedule, phases = flat_schedule(robot), [0, 1, 2]
    else:
        schedule, phases = tilted_schedule(robot, *TILTED[robot.name]), [2, 3, 4, 5]
    regions = derived_regions(schedule, robot)
    results = soundness_check(robot, schedule, regions, n_points=40, seed=7, phases=phases)
    kinds = {(r.kind, r.tilted) for r in results}
    assert kinds >= ({("double", False), ("single", False)} if course == "flat" else set())
    if course == "tilted":
        assert {("double", True), ("single", True)} <= kinds
    for result in results:
        # every phase >= 95 %, tilted stances included (their soles' polytopes explored at the
        # tilt; with the flat soles' polytopes Talos's roll/pitch double support on 15 deg
        # blocks reached 87.5 %, docs/com_regions.md)
        assert result.rate >= 0.95, (result.phase, result.rate, result.failures[:3])
        assert result.max_error < 1e-3


def test_flat_polytopes_on_tilted_soles_miss_the_ankle_limit(talos):
    """The flat sole's polytope placed on a tilted sole overreaches where the ankle runs out.

    The points of :func:`test_soundness_whole_body_ik` (Talos, tilted): with the regions built
    from the flat soles' polytopes (``tilted="flat"``) whole-body IK misses 5 of 40 points of
    the double support between a block pitched 15 deg and one rolled 15 deg, at the edge where
    an ankle is at its joint limit; the regions from the polytopes explored at the tilt (every
    point reached there) leave the misses out.
    """
    schedule = tilted_schedule(talos, *TILTED["talos"])
    flat = derived_regions(schedule, talos, tilted="flat")
    explored = derived_regions(schedule, talos)
    checks = soundness_check(talos, schedule, flat, n_points=40, seed=7, phases=[2, 3, 4, 5])
    worst = min(checks, key=lambda c: c.rate)
    assert worst.rate < 0.95 and worst.kind == "double"
    assert all(c.normal[2] < 0.97 for c in schedule.phases[worst.phase].contacts)
    outside = [not explored[worst.phase].contains(p, 1e-9) for p in worst.failures]
    assert np.mean(outside) >= 0.5, outside


def test_tilted_polytopes_cache_and_exploration(talos):
    """The cached tilted polytopes are what exploration gives; a new tilt is explored once."""
    from wholebody_cwc.regions.cache import load_tilted_foot_regions
    from wholebody_cwc.regions.derived import sole_tilt
    from wholebody_cwc.regions.exploration import tilted_foot_region

    cached = load_tilted_foot_regions(talos)
    assert len(cached) >= 8 and all(r.tilt is not None for r in cached)
    first = cached[0]
    fresh = tilted_foot_region(talos, first.foot, first.tilt, seed=first.seed,
                               n_samples=first.n_samples, margin=first.margin)
    for key in ("A", "b", "vertices", "center", "radii"):
        np.testing.assert_allclose(getattr(fresh, key), getattr(first, key), atol=1e-7,
                                   err_msg=key)
    # a 5 deg roll (not in the cache): explored once, shared by the phases that stand on it
    schedule = tilted_schedule(talos, 5.0, 0.2, 0.0)
    extra: list = []
    derived_regions(schedule, talos, tilted_regions=extra)
    tilts = [(f, sole_tilt(c.rotation)) for p in schedule.phases
             for f, c in zip(p.feet, p.contacts, strict=True) if c.normal[2] < 1 - 1e-9]
    assert len(extra) == len({(f, tuple(np.round(t, 9).ravel())) for f, t in tilts}) == 3
    again = list(extra)
    derived_regions(schedule, talos, tilted_regions=again)
    assert len(again) == 3  # nothing explored the second time


def test_sample_in_polytope_is_inside(rng):
    box = ComPolytope.box([0.0, 0.0, 0.8], [0.3, 0.3, 0.1])
    points = sample_in_polytope(box.A, box.b, box.vertices, 500, rng)
    assert points.shape == (500, 3) and all(box.contains(p) for p in points)


# ---------------------------------------------------------------------------- planner
def test_cwc_planner_solves_flat_walk_with_derived_regions(robot):
    schedule = flat_schedule(robot)
    regions = derived_regions(schedule, robot)
    planner = CwcPlanner(
        schedule,
        robot.mass,
        robot.name,
        regions=regions,
        nominal_com_height=robot.nominal_com_height,
    )
    plan = planner.plan(BoundaryConditions(initial_com=robot.nominal_com))
    assert plan.extra["momentum_bound"] == "vertices"
    assert plan.margin.min() > 0
    for knot in range(plan.n_knots):
        assert regions[plan.phase[knot]].contains(plan.r[knot], 1e-6)


def test_too_steep_a_sole_is_named_before_planning(talos):
    """A 30 deg rolled foothold: no tilted polytope; the error names the phase and the sole."""
    left, right, _ = flat_walk_footsteps(talos, 1, 0.2)
    steep = ContactSurface("steep", left.position + [0.2, 0.0, 0.05],
                           rotation_about_axis([1, 0, 0], np.radians(30.0)), left.vertices, 1.0)
    schedule = ContactSchedule.from_footsteps(left, right, [Footstep("left", steep)], TIMING)
    with pytest.raises(GeometryError, match=r"phase 2 .*left sole on 'steep'.*ankle has no range"):
        derived_regions(schedule, talos)


def test_com_height_floor_keeps_every_knot_above_the_mean_stance_sole(talos):
    """Talos's stairs: 0.9 of the nominal height above the mean stance sole at every knot."""
    from wholebody_cwc.walk import walk_plan_weights, walk_schedule

    _, left, right, schedule = walk_schedule("stairs", talos)
    height = talos.nominal_com_height
    planner = CwcPlanner(schedule, talos.mass, talos.name, nominal_com_height=height,
                         com_height_floor=0.9)
    plan = planner.plan(BoundaryConditions(initial_com=talos.nominal_com_over(left, right)),
                        weights=walk_plan_weights()[0])
    assert not any("gait box alone" in note for note in planner.region_notes)
    floors = np.array([np.mean([c.position[2] for c in schedule.phases[p].contacts])
                       for p in plan.phase]) + 0.9 * height
    assert np.all(plan.r[:, 2] >= floors - 1e-6)
    assert plan.margin.min() > 0
    # without the floor the same walk squats below it (0.88 of the nominal height, measured)
    free = CwcPlanner(schedule, talos.mass, talos.name, nominal_com_height=height).plan(
        BoundaryConditions(initial_com=talos.nominal_com_over(left, right)),
        weights=walk_plan_weights()[0])
    assert np.min(free.r[:, 2] - floors) < -1e-3


def test_com_height_floor_rejects_what_it_cannot_apply(talos):
    schedule = flat_schedule(talos)
    height = talos.nominal_com_height
    for bad in (0.0, -0.5, 1.5, True, "0.9"):
        with pytest.raises(InvalidInputError, match="com_height_floor"):
            CwcPlanner(schedule, talos.mass, talos.name, nominal_com_height=height,
                       com_height_floor=bad)
    with pytest.raises(InvalidInputError, match="com_height_floor"):
        CwcPlanner(schedule, talos.mass, talos.name, com_height_floor=0.9)  # no height
    with pytest.raises(InvalidInputError, match="derived regions"):
        CwcPlanner(schedule, talos.mass, talos.name, regions="paper-box",
                   nominal_com_height=height, com_height_floor=0.9)
