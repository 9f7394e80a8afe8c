"""The main job end to end: files, Pinocchio-checked tracking, and the animation in a browser."""

import json

import numpy as np
import pytest

from wholebody_cwc import CentroidalPlan, InvalidInputError
from wholebody_cwc.walk import run_walk


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk")
    return run_walk("talos", "flat", steps=2, out=out, progress=False), out


def test_walk_writes_every_file(walk):
    result, out = walk
    for name in ("plan.json", "motion.npz", "motion.csv", "walk.html", "figures/com.png",
                 "figures/margin.png", "figures/momentum.png"):
        assert (out / name).is_file(), name
    plan = CentroidalPlan.load(out / "plan.json")
    np.testing.assert_array_equal(plan.r, result.plan.r)
    data = np.load(out / "motion.npz", allow_pickle=False)
    assert set(data.files) == {"t", "q", "v", "joint_names", "robot", "provenance"}
    assert data["q"].shape == (len(data["t"]), result.robot.nq)
    assert json.loads((out / "plan.json").read_text())["format"] == "wholebody_cwc.plan"
    assert set(result.stage_times) >= {"loading", "solve", "tracking", "export"}
    assert "stance soles" in result.summary()


def test_walk_tracks_the_plan(walk):
    result, _ = walk
    report = result.report
    assert report.com_error_max <= 1e-3
    assert report.stance_position_error_max <= 1e-3
    assert report.stance_angle_error_max <= 0.5
    assert report.joint_limit_violation_count == 0
    assert not np.any(result.evaluation.friction_violation)
    assert result.plan.margin.min() > 0


def test_zmp_walk_on_g1(tmp_path):
    result = run_walk("g1", "flat", steps=2, planner="zmp", out=None, progress=False)
    assert result.plan.planner == "zmp"
    assert result.report.com_error_max <= 1e-3
    assert result.report.stance_position_error_max <= 1e-3


def test_bad_walk_arguments():
    with pytest.raises(InvalidInputError, match="terrain"):
        run_walk(terrain="moon", out=None)
    with pytest.raises(InvalidInputError, match="planner"):
        run_walk(planner="mpc", out=None)


def test_walk_animation_in_chromium(walk, tmp_path):
    from test_visualization_browser import CHROMIUM, _changed, _screenshot

    if CHROMIUM is None:
        pytest.skip("no chromium binary on PATH (apt-get install chromium)")
    _, out = walk
    early, _, status = _screenshot(out / "walk.html", 0.3, tmp_path / "a.png", dump_dom=True)
    late, _, _ = _screenshot(out / "walk.html", 2.6, tmp_path / "b.png")
    assert status == "seeked"
    moved = _changed(early, late)
    assert moved.sum() > 500, f"only {moved.sum()} pixels differ between t = 0.3 s and 2.6 s"
    # the scene is not empty: the robot (white/dark) stands out from sky and ground
    assert early.std() > 20


def test_live_viewer_serves_the_scene(walk):
    import urllib.request

    from wholebody_cwc.walk import show_live

    result, _ = walk
    viewer = show_live(result, wait=False)
    try:
        with urllib.request.urlopen(viewer.viewer.url(), timeout=20) as page:
            assert page.status == 200
    finally:
        viewer.close()
