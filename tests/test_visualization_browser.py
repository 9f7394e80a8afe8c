"""Tests of the Meshcat motion viewer and its offline HTML export, in a real headless Chromium.

The browser test exports a Talos motion (half_sitting, a knee and an elbow moving by 0.5 rad over
2 s, a terrain box, a friction cone, contact forces) and an empty scene, screenshots the pages
with ``chromium --headless --screenshot`` at ``?t=0.2`` and ``?t=1.5``, and compares pixels.
It is skipped only when no chromium binary is installed.
"""

from __future__ import annotations

import importlib.metadata
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
meshcat = pytest.importorskip("meshcat")
Image = pytest.importorskip("PIL.Image")

from wholebody_cwc.viz import (  # noqa: E402
    MotionViewer,
    SceneBox,
    SceneOverlay,
    decompose_scaled_placement,
    load_visual_model,
    offline_visualizer,
)

DURATION = 2.0  # [s]
FPS = 30
CAMERA = ([1.9, -1.4, 1.2], [0.0, 0.0, 0.65])  # position, target [m]
MIRRORED = "leg_right_4_link_0"  # a right-side Talos link with scale="1 -1 1"
NOT_MIRRORED = "leg_left_4_link_0"


def _share() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    return Path(dist.locate_file("cmeel.prefix/share"))


@pytest.fixture(scope="module")
def talos():
    """Talos model, half_sitting and its visual (mesh) model."""
    share = _share()
    data = share / "example-robot-data" / "robots" / "talos_data"
    urdf = data / "robots" / "talos_reduced.urdf"
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    pin.loadReferenceConfigurations(model, str(data / "srdf" / "talos.srdf"), False)
    q0 = model.referenceConfigurations["half_sitting"].copy()
    visual_model = load_visual_model(model, urdf, [share])
    return model, q0, visual_model


def _motion(model, q0):
    """Half-sitting with the left knee and the right elbow swinging by 0.5 rad over 2 s."""
    t = np.linspace(0.0, DURATION, 21)
    q = np.tile(q0, (len(t), 1))
    ramp = 0.25 * (1.0 - np.cos(np.pi * t / DURATION))  # 0 -> 0.5 rad [rad]
    knee = model.idx_qs[model.getJointId("leg_left_4_joint")]
    elbow = model.idx_qs[model.getJointId("arm_right_4_joint")]
    q[:, knee] += ramp
    q[:, elbow] -= ramp
    forces = [
        [
            (np.array([0.0, 0.085, 0.0]), np.array([0.0, 0.0, 440.0 + 50.0 * s])),
            (np.array([0.0, -0.085, 0.0]), np.array([30.0, 0.0, 440.0 - 50.0 * s])),
        ]
        for s in np.sin(np.pi * t / DURATION)
    ]
    return t, q, forces


def _overlay(forces=None):
    return SceneOverlay(
        boxes=[SceneBox(np.array([0.1, 0.0, -0.05]), np.eye(3), np.array([0.9, 0.6, 0.1]))],
        friction_cones=[(np.array([0.0, 0.085, 0.0]), np.array([0.0, 0.0, 1.0]), 0.6, 0.25)],
        footsteps=[
            np.array([[0.1, 0.15, 0.0], [-0.1, 0.15, 0.0], [-0.1, 0.02, 0.0], [0.1, 0.02, 0.0]])
        ],
        forces=forces or [],
    )


@pytest.fixture(scope="module")
def exported(talos, tmp_path_factory):
    """Export the Talos motion page and an empty page; return paths and the viewer's animation."""
    model, q0, visual_model = talos
    out = tmp_path_factory.mktemp("viz")
    t, q, forces = _motion(model, q0)

    robot = MotionViewer(model, visual_model, offline_visualizer())
    empty = MotionViewer(model, pin.GeometryModel(), offline_visualizer(), root_name="nothing")
    try:
        robot.add_overlay(_overlay())
        robot.set_camera(*CAMERA)
        n_frames = robot.animate(t, q, overlay_forces=forces, fps=FPS)
        start = time.perf_counter()
        html = robot.static_html()
        export_time = time.perf_counter() - start
        (out / "robot.html").write_text(html, encoding="utf-8")
        empty.set_camera(*CAMERA)
        empty.save_html(out / "empty.html")
        yield {
            "dir": out,
            "html": html,
            "robot": out / "robot.html",
            "empty": out / "empty.html",
            "animation": robot.animation,
            "root": robot.root_name,
            "n_frames": n_frames,
            "export_time": export_time,
        }
    finally:
        robot.close()
        empty.close()
        robot.close()  # idempotent, never raises


# --------------------------------------------------------------------------------------------
# Fast tests (no browser)
# --------------------------------------------------------------------------------------------


def test_html_is_self_contained(exported):
    """No script, style or asset is fetched from the network; the seek script is injected."""
    html = exported["html"]
    remote = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", re.IGNORECASE)
    assert not remote.findall(html)
    assert not re.search(r"""<script[^>]*\ssrc\s*=""", html, re.IGNORECASE)
    assert not re.search(r"""<link[^>]*\shref\s*=""", html, re.IGNORECASE)
    assert not re.search(r"""fetch\(\s*["'](?!data:)""", html)
    assert not re.search(r"""url\(\s*["']?https?:""", html, re.IGNORECASE)
    assert 'fetch("data:application/octet-binary;base64,' in html
    assert "URLSearchParams(window.location.search)" in html
    assert "animator.seek" in html
    assert len(html) > 1_000_000  # meshes inlined


def _clip(animation, node):
    for path, clip in animation.clips.items():
        if path.lower().endswith("/" + node):
            return clip
    raise AssertionError(f"no animation clip for {node}")


def test_mirrored_links_animate_a_negative_scale(exported):
    """Talos's mirrored right links are animated with a signed scale, consistent with the URDF."""
    animation = exported["animation"]
    mirrored = _clip(animation, MIRRORED)
    scales = np.array(mirrored.tracks["scale"].values)
    assert scales.size and np.all((scales < 0).sum(axis=1) == 1)
    np.testing.assert_allclose(np.abs(scales), 1.0)
    plain = np.array(_clip(animation, NOT_MIRRORED).tracks["scale"].values)
    assert np.all(plain > 0)
    quats = np.array(mirrored.tracks["quaternion"].values)
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-9)
    # All 13 mirrored links carry a scale track with one negative axis.
    n_mirrored = sum(
        1
        for clip in animation.clips.values()
        if "scale" in clip.tracks and (np.array(clip.tracks["scale"].values) < 0).any()
    )
    assert n_mirrored == 13


def test_decomposition_recomposes_mirrored_placements(talos):
    """Translation, rotation and signed scale rebuild every Talos geometry matrix exactly."""
    model, q0, visual_model = talos
    data, gdata = model.createData(), pin.GeometryData(visual_model)
    pin.forwardKinematics(model, data, q0)
    pin.updateGeometryPlacements(model, data, visual_model, gdata)
    n_negative = 0
    for i, geom in enumerate(visual_model.geometryObjects):
        oMg = gdata.oMg[i]
        p, quat, s = decompose_scaled_placement(oMg, geom.meshScale)
        R = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(
            R @ np.diag(s), oMg.rotation @ np.diag(geom.meshScale), atol=1e-12
        )
        np.testing.assert_allclose(p, oMg.translation)
        n_negative += int((s < 0).any())
    assert n_negative == 13


def test_animation_plays_at_real_time(exported):
    """Keys are frame indices at FPS; the last key is at DURATION * FPS."""
    animation = exported["animation"]
    assert exported["n_frames"] == int(DURATION * FPS) + 1
    clip = _clip(animation, MIRRORED)
    assert clip.fps == FPS
    times = clip.tracks["position"].frames
    assert times[0] == 0 and times[-1] == pytest.approx(DURATION * FPS)
    assert np.allclose(np.diff(times), 1.0)


# --------------------------------------------------------------------------------------------
# Browser test
# --------------------------------------------------------------------------------------------

CHROMIUM = shutil.which("chromium")


def _screenshot(
    page: Path, t: float | None, png: Path, dump_dom: bool = False
) -> tuple[np.ndarray, float, str]:
    """Screenshot ``page?t=...`` in headless Chromium; return RGB pixels, seconds, page status.

    The page status (``data-wbc-status`` of ``<html>``) needs ``--dump-dom``, which prints the
    whole page (about 1 s more); without it the status is ``"unknown"``.
    """
    url = page.resolve().as_uri() + ("" if t is None else f"?t={t}")
    profile = png.parent / f"profile-{png.stem}"
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--no-first-run",
        "--disable-sync",
        "--disable-quic",
        "--enable-unsafe-swiftshader",
        f"--user-data-dir={profile}",
        f"--screenshot={png}",
        "--window-size=1280,720",
        *(["--dump-dom"] if dump_dom else []),
        url,
    ]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, timeout=60)
    elapsed = time.perf_counter() - start
    assert png.is_file(), proc.stderr.decode(errors="replace")[-2000:]
    match = re.search(rb'data-wbc-status="(\w+)"', proc.stdout[:4096])
    status = match.group(1).decode() if match else ("missing" if dump_dom else "unknown")
    pixels = np.asarray(Image.open(png).convert("RGB"), dtype=np.int16)
    return pixels, elapsed, status


def _changed(a: np.ndarray, b: np.ndarray, threshold: int = 40) -> np.ndarray:
    """Mask of pixels whose largest channel difference exceeds ``threshold`` (0-255)."""
    return np.abs(a - b).max(axis=2) > threshold


@pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium binary on PATH (apt-get install chromium)"
)
def test_screenshots_show_robot_and_motion(exported):
    """The exported page draws the robot and terrain, and ``?t=`` seeks the animation."""
    out = exported["dir"]
    empty, t_empty, s_empty = _screenshot(exported["empty"], 0.2, out / "empty.png")
    early, t_early, s_early = _screenshot(exported["robot"], 0.2, out / "t0.2.png")
    late, t_late, s_late = _screenshot(exported["robot"], 1.5, out / "t1.5.png", dump_dom=True)
    # The page released its load event because it seeked and drew, not on its 30 s fallback
    # (its status, not a wall time: timing never decides a test on this shared machine).
    assert s_late == "seeked"
    assert empty.shape == early.shape == (720, 1280, 3)

    # (a) Robot + terrain are drawn: many pixels differ from the empty scene.
    drawn = _changed(early, empty)
    frac_drawn = drawn.mean()
    assert frac_drawn > 0.02, f"only {frac_drawn:.2%} of the pixels differ from the empty scene"

    # (b) The pose changes between 0.2 s and 1.5 s, inside the robot's bounding box.
    rows, cols = np.nonzero(drawn | _changed(late, empty))
    box = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
    moved = _changed(early[box], late[box])
    frac_moved = moved.mean()
    assert moved.sum() > 500, f"only {moved.sum()} pixels changed between t=0.2 s and t=1.5 s"
    assert frac_moved > 0.01
    # Outside the robot's bounding box the two frames are (almost) identical.
    outside = np.ones(drawn.shape, dtype=bool)
    outside[box] = False
    assert _changed(early, late)[outside].mean() < 0.001

    print(
        f"\nHTML {len(exported['html']) / 1e6:.1f} MB (export {exported['export_time']:.2f} s); "
        f"screenshots {t_empty:.1f} / {t_early:.1f} / {t_late:.1f} s; "
        f"drawn {frac_drawn:.2%} of the image; robot box {box[0].stop - box[0].start}x"
        f"{box[1].stop - box[1].start} px, {frac_moved:.2%} of it ({moved.sum()} px) moved"
    )
