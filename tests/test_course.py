"""The user's course through the whole pipeline, and the kinematic regions on every course."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from wholebody_cwc import (
    BoundaryConditions,
    CwcPlanner,
    FootstepFileError,
    evaluate_plan,
    plan_zmp,
    soundness_check,
)
from wholebody_cwc.cli import main
from wholebody_cwc.contact.course import load_course, save_course
from wholebody_cwc.walk import run_walk, walk_schedule

STONES = Path(__file__).resolve().parents[1] / "examples" / "tilted_stones.toml"


@pytest.fixture(scope="module")
def course(talos):
    return load_course(STONES, talos)


def test_course_file_gives_terrain_footsteps_and_per_step_timing(course):
    names = [s.name for s in course.terrain.surfaces]
    assert names == ["ground", "block", "stone_pitch", "stone_roll"]
    assert [s.surface.mu for s in course.footsteps] == [1.0, 1.0, 0.5, 0.5, 1.0, 1.0]
    schedule = course.schedule()
    durations = [round(p.duration, 9) for p in schedule.phases]
    assert durations == [1.0, 0.9, 0.45, 0.9, 0.45, 1.0, 0.5, 1.0, 0.5, 0.9, 0.45, 0.9, 1.0]
    # soles on the stones take the stones' tilt: 10 deg
    for step in course.footsteps[2:4]:
        assert np.degrees(np.arccos(step.surface.normal[2])) == pytest.approx(10.0, abs=1e-4)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_course_file_round_trips(course, talos, tmp_path, suffix):
    again = load_course(save_course(tmp_path / f"course{suffix}", course), talos)
    assert again.step_timing == course.step_timing
    a, b = course.schedule(), again.schedule()
    np.testing.assert_array_equal(a.t, b.t)
    for pa, pb in zip(a.phases, b.phases, strict=True):
        for ca, cb in zip(pa.contacts, pb.contacts, strict=True):
            np.testing.assert_array_equal(ca.points, cb.points)
            assert ca.mu == cb.mu


def test_walk_on_the_users_course_end_to_end(tmp_path, talos):
    """`walk --footsteps FILE`: plan, track and write; the robust plan beats the ZMP baseline."""
    out = tmp_path / "walk"
    assert main(["walk", "--footsteps", str(STONES), "--out", str(out), "--no-html"]) == 0
    assert (out / "plan.json").is_file() and (out / "motion.npz").is_file()
    data = json.loads((out / "plan.json").read_text())
    assert data["objective"] == "robust" and len(data["phases"]) == 13
    result = run_walk(footsteps=STONES, out=None, html=False, progress=False)
    margin = evaluate_plan(result.plan).margin
    course = load_course(STONES, talos)
    zmp = plan_zmp(course.schedule(), talos.mass, talos.nominal_com_height, "talos",
                   initial_com=talos.nominal_com_over(course.initial_left, course.initial_right))
    assert margin.min() > evaluate_plan(zmp).margin.min() > 0
    assert result.warnings == []
    assert result.report.com_error_max < 1e-3


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace('surface = "block"\nxy = [0.30, 0.085]', 'surface = "rock"'),
         "no terrain surface named 'rock'"),
        (lambda t: t.replace('xy = [0.30, 0.085]', 'xy = [0.30, 0.085]\nposition = [0, 0, 0]'),
         "either 'surface'"),
        (lambda t: t.replace("xy = [0.30, 0.085]", "xy = [0.9, 0.6]"), "outside surface .block."),
        (lambda t: t.replace("xy = [0.30, 0.085]", "xy = [0.61, 0.085]"), "overhangs surface"),
        (lambda t: t.replace("single_support = 0.9", "single_support = -1"),
         r"timing.single_support \[s\] = -1"),
        (lambda t: t.replace("ground_mu = 1.0", "ground_mu = 1.0\nlava = true"), "lava"),
        (lambda t: t.replace("single_support = 1.0", "single_support = 'slow'", 1),
         "single_support"),
        (lambda t: t.replace('size = [0.55, 0.5]', 'size = [0.55, -0.5]'), "size"),
    ],
)
def test_course_file_errors_name_the_entry_and_the_fix(tmp_path, talos, edit, message):
    path = tmp_path / "bad.toml"
    path.write_text(edit(STONES.read_text()))
    with pytest.raises(FootstepFileError, match=message):
        load_course(path, talos)


def test_course_file_must_have_a_known_extension(tmp_path, talos):
    path = tmp_path / "course.yaml"
    shutil.copy(STONES, path)
    with pytest.raises(FootstepFileError, match="use .toml or .json"):
        load_course(path, talos)


@pytest.mark.parametrize("robot_name", ["talos", "g1"])
def test_derived_regions_on_the_tilted_course_without_fallback(robot_name, request):
    """Issue 14: the kinematic ∩ gait-box region plans the tilted course (no gait-box fallback)."""
    robot = request.getfixturevalue(robot_name)
    _, left, right, schedule = walk_schedule("tilted", robot)
    planner = CwcPlanner(schedule, robot.mass, robot.name, regions="derived",
                         nominal_com_height=robot.nominal_com_height)
    assert not any("gait box alone" in note for note in planner.region_notes)
    plan = planner.plan(BoundaryConditions(initial_com=robot.nominal_com_over(left, right)))
    assert evaluate_plan(plan).margin.min() >= (5.0 if robot_name == "talos" else 1.0)


def test_derived_regions_on_tilted_soles_are_reachable(talos):
    """Whole-body IK reaches the regions of tilted stances (a sample of the course's phases)."""
    _, _, _, schedule = walk_schedule("tilted", talos)
    planner = CwcPlanner(schedule, talos.mass, talos.name, regions="derived",
                         nominal_com_height=talos.nominal_com_height)
    phases = [3, 4, 6]  # single and double supports on 15 deg blocks
    assert all(any(c.normal[2] < 0.99 for c in schedule.phases[k].contacts) for k in phases)
    checks = soundness_check(talos, schedule, planner.regions, n_points=20, phases=phases)
    assert all(c.rate >= 0.95 for c in checks), [(c.phase, c.rate) for c in checks]


def test_a_stance_out_of_reach_is_named_before_planning(tmp_path, talos):
    """A step too long for the legs: the derived region says so, naming the phase and soles."""
    from wholebody_cwc import GeometryError

    text = STONES.read_text().replace(
        'surface = "block"\nxy = [0.55, -0.085]', 'surface = "ground"\nxy = [1.3, -0.3]')
    path = tmp_path / "far.toml"
    path.write_text(text)
    course = load_course(path, talos)
    with pytest.raises(GeometryError, match=r"phase 4 .*empty kinematic CoM region.*right_sole_2"):
        CwcPlanner(course.schedule(), talos.mass, "talos",
                   nominal_com_height=talos.nominal_com_height)


def test_per_step_durations_keep_the_stance_checks(tmp_path, talos):
    """A course file with per-step durations still rejects crossing feet (issue 15's check)."""
    from wholebody_cwc import GeometryError

    text = STONES.read_text().replace('xy = [0.55, -0.085]', 'xy = [0.55, 0.15]')
    path = tmp_path / "crossing.toml"
    path.write_text(text)
    course = load_course(path, talos)
    assert any(d != (None, None) for d in course.step_timing)
    with pytest.raises(GeometryError, match="footsteps\\[1\\]"):
        course.schedule()
