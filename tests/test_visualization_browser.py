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


# --------------------------------------------------------------------------------------------
# The walk's page (walk.html): simulated robot, active cones, force arrows, framing
# --------------------------------------------------------------------------------------------

#: Probe times [s]: double support, single support on the right foot, on the left foot
#: (multiples of 1/30 s: frames of the 30 fps animation, no interpolation between keys).
WALK_TIMES = (0.5, 1.9, 2.8)
#: Simulated time of the Talos walk [s] (it covers WALK_TIMES; the whole walk is 4.7 s).
SIM_DURATION = 3.0

#: Injected into a copy of walk.html: on the page's ``wbc-ready`` event, it seeks to every
#: probe time and records the three.js scene's state into ``<html data-wbc-probe=...>``.
_PROBE = """
(function () {
  var TIMES = %s;
  function node(path) {
    var n = viewer.scene_tree;
    for (var i = 0; i < path.length; i++) { n = n.children[path[i]]; if (!n) { return null; } }
    return n;
  }
  function meshOf(n) { var o = n && n.children["<object>"]; return o ? o.object : null; }
  function robotInfo(name) {
    var visuals = node(["meshcat", name, "visuals"]);
    if (!visuals) { return null; }
    var opacities = [], colors = {};
    Object.keys(visuals.children).forEach(function (k) {
      var m = meshOf(visuals.children[k]);
      if (m && m.material) {
        opacities.push(m.material.transparent ? m.material.opacity : 1.0);
        colors[m.material.color.getHex()] = true;
      }
    });
    return { meshes: opacities.length, opacity_min: Math.min.apply(null, opacities),
             opacity_max: Math.max.apply(null, opacities), colors: Object.keys(colors).length };
  }
  function arrows(pool) {
    var p = node(["meshcat", "robot_overlay", "forces", pool]);
    if (!p) { return null; }
    return Object.keys(p.children).map(function (k) {
      var shaft = p.children[k].children["shaft"], head = p.children[k].children["head"];
      var s = meshOf(shaft), h = meshOf(head);
      return { length: shaft.object.scale.y + head.object.scale.y * h.geometry.parameters.height,
               base: [shaft.object.position.x, shaft.object.position.y, shaft.object.position.z],
               color: s.material.color.getHex(), order: s.renderOrder,
               depth_test: s.material.depthTest, radius: s.geometry.parameters.radiusTop };
    });
  }
  function cones() {
    var c = node(["meshcat", "robot_overlay", "friction_cones"]);
    return c ? Object.keys(c.children).map(function (k) { return c.children[k].object.visible; })
             : null;
  }
  function extent(name) {  // the robot's vertical extent: world (three.js y-up) and on screen
    var root = node(["meshcat", name]), camera = viewer.camera;
    camera.updateMatrixWorld(); camera.updateProjectionMatrix();
    root.object.updateMatrixWorld(true);
    var r = { low: Infinity, high: -Infinity, ndc_low: Infinity, ndc_high: -Infinity };
    root.object.traverse(function (o) {
      if (!o.isMesh) { return; }
      var pos = o.geometry.attributes.position, step = Math.max(1, Math.floor(pos.count / 300));
      var v = new o.position.constructor();
      for (var i = 0; i < pos.count; i += step) {
        v.fromBufferAttribute(pos, i).applyMatrix4(o.matrixWorld);
        r.low = Math.min(r.low, v.y); r.high = Math.max(r.high, v.y);
        v.project(camera);
        r.ndc_low = Math.min(r.ndc_low, v.y); r.ndc_high = Math.max(r.ndc_high, v.y);
      }
    });
    return r;
  }
  window.addEventListener("wbc-ready", function (event) {
    var out = { times: {} };
    try {
      out.robot = robotInfo("robot");
      out.simulated = robotInfo("simulated");
      var cam = new viewer.camera.position.constructor(), tg = viewer.controls.target;
      viewer.camera.updateMatrixWorld();
      viewer.camera.getWorldPosition(cam);
      out.camera = { position: [cam.x, cam.y, cam.z], target: [tg.x, tg.y, tg.z] };
      var legend = document.getElementById("wbc-legend");
      out.legend = legend ? legend.textContent : null;
      TIMES.forEach(function (t) {
        window.wbcSeek(t);
        out.times[String(t)] = { cones: cones(), planned: arrows("planned"),
                                 simulated: arrows("simulated"), extent: extent("robot") };
      });
    } catch (err) { out.error = String(err) + " " + err.stack; }
    if (!isNaN(event.detail.seek)) { window.wbcSeek(event.detail.seek); }
    document.documentElement.setAttribute("data-wbc-probe", JSON.stringify(out));
  });
})();
"""


def _page_commands(page: Path) -> list[dict]:
    """The meshcat commands embedded in an exported page (decoded msgpack)."""
    import base64

    umsgpack = pytest.importorskip("umsgpack")
    html = page.read_text(encoding="utf-8")
    encoded = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]*)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(item)) for item in encoded]


def _probe(page: Path, png: Path, t: float) -> dict:
    """Load ``page`` (with the probe injected) in Chromium at ``?t=``; return the probe's data."""
    import html as html_module
    import json

    text = page.read_text(encoding="utf-8")
    end = text.rindex("</body>")
    probed = page.with_name(page.stem + "_probe.html")
    probed.write_text(
        text[:end] + "<script>" + _PROBE % json.dumps(list(WALK_TIMES)) + "</script>" + text[end:],
        encoding="utf-8",
    )
    url = probed.resolve().as_uri() + f"?t={t}"
    cmd = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
        "--disable-background-networking", "--disable-component-update", "--no-first-run",
        "--disable-sync", "--disable-quic", "--enable-unsafe-swiftshader",
        f"--user-data-dir={png.parent / ('profile-' + png.stem)}", f"--screenshot={png}",
        "--window-size=1280,720", "--dump-dom", url,
    ]
    proc = subprocess.run(cmd, capture_output=True, timeout=240)
    head = proc.stdout[:200_000].decode("utf-8", "replace")
    status = re.search(r'data-wbc-status="(\w+)"', head)
    assert status and status.group(1) == "seeked", proc.stderr.decode(errors="replace")[-2000:]
    match = re.search(r'data-wbc-probe="([^"]*)"', head)
    assert match, "the probe did not run"
    data = json.loads(html_module.unescape(match.group(1)))
    assert "error" not in data, data["error"]
    assert png.is_file()
    return data


@pytest.fixture(scope="module")
def walk_pages(tmp_path_factory):
    """A 2-step Talos walk (then ``simulate DIR``) and a 2-step G1 walk without simulation."""
    from wholebody_cwc.fileio import verify_manifest
    from wholebody_cwc.sim import SimulationSettings
    from wholebody_cwc.walk import run_walk, simulate_walk_folder

    out = tmp_path_factory.mktemp("walks")
    start = time.perf_counter()
    talos, g1 = out / "talos", out / "g1"
    run_walk("talos", "flat", steps=2, out=talos, progress=False, simulate=False)
    before = _page_commands(talos / "walk.html")
    simulate_walk_folder(talos, SimulationSettings(duration=SIM_DURATION), progress=False)
    assert verify_manifest(talos) == []  # the re-written walk.html is in the manifest
    run_walk("g1", "flat", steps=2, out=g1, progress=False, simulate=False)
    return {"talos": talos, "g1": g1, "talos_before_sim": before,
            "build_time": time.perf_counter() - start}


def test_the_simulated_robot_is_in_walk_html_only_with_a_simulation(walk_pages):
    """``--no-sim``: the page of today; ``simulate DIR`` re-writes it with a second robot."""

    def robots(commands):
        return {c["path"].split("/")[2] for c in commands if c["type"] == "set_object"
                and "/visuals/" in c["path"]}

    assert robots(walk_pages["talos_before_sim"]) == {"robot"}
    assert robots(_page_commands(walk_pages["talos"] / "walk.html")) == {"robot", "simulated"}
    assert robots(_page_commands(walk_pages["g1"] / "walk.html")) == {"robot"}


def _expected_cones(plan, t: float) -> list[bool]:
    """Per cone (footholds in order of first use, their points in order): active at ``t``."""
    names, order = [], {}
    for phase in plan.phases:
        for contact in phase["contacts"]:
            if contact["name"] not in order:
                order[contact["name"]] = len(contact["points"])
                names.append(contact["name"])
    (phase,) = [p for p in plan.phases if p["start"] < t < p["end"]]
    active = {c["name"] for c in phase["contacts"]}
    return [name in active for name in names for _ in range(order[name])]


def _shown(arrows: list[dict]) -> list[dict]:
    return [a for a in arrows if a["length"] > 1e-3]


@pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium binary on PATH (apt-get install chromium)"
)
def test_walk_page_in_chromium(walk_pages):
    """In the browser: the translucent simulated robot, cones only at the active contacts,
    planned (red) and simulated (blue) force arrows at the legend's scale, the camera framed
    to the robot's height (Talos and G1)."""
    from wholebody_cwc.planning.evaluation import evaluate_plan
    from wholebody_cwc.planning.plan import CentroidalPlan

    start = time.perf_counter()
    talos_dir, g1_dir = walk_pages["talos"], walk_pages["g1"]
    talos = _probe(talos_dir / "walk.html", talos_dir / "talos.png", 1.9)
    g1 = _probe(g1_dir / "walk.html", g1_dir / "g1.png", 1.9)
    browser_time = time.perf_counter() - start

    # (a) The simulated robot: as many meshes as the planned one, one colour, translucent.
    assert talos["simulated"]["meshes"] == talos["robot"]["meshes"] > 20
    assert talos["simulated"]["colors"] == 1
    assert talos["simulated"]["opacity_max"] < 0.7 and talos["robot"]["opacity_min"] == 1.0
    assert g1["simulated"] is None

    plan = CentroidalPlan.load(talos_dir / "plan.json")
    forces = evaluate_plan(plan).contact_forces
    newtons_per_metre = float(re.search(r"1 m = (\d+) N", talos["legend"]).group(1))
    assert str(int(newtons_per_metre)).strip("0") in ("1", "2", "5")
    with np.load(talos_dir / "sim.npz") as sim:
        sim_t, sim_force, sim_touch = sim["t"], sim["foot_force"], sim["foot_touching"]
    counts = []
    for t in WALK_TIMES:
        state = talos["times"][str(t)]
        # (b) Cones: exactly those of the footholds active at t.
        assert state["cones"] == _expected_cones(plan, t)
        counts.append(sum(state["cones"]))
        # (c) Planned arrows: |f| / (N per m) long, one per active contact.
        knot = int(np.searchsorted(plan.t, t + 1e-12, side="right")) - 1
        phase = plan.phases[plan.phase[knot]]
        expected = sorted(np.linalg.norm(forces[knot, c]) / newtons_per_metre
                          for c in range(len(phase["contacts"])))
        shown = _shown(state["planned"])
        np.testing.assert_allclose(sorted(a["length"] for a in shown), expected, atol=1e-3)
        # (d) Simulated arrows: the sim.npz force of each touching foot.
        j = int(np.searchsorted(sim_t, t + 1e-12, side="right")) - 1
        expected = sorted(np.linalg.norm(sim_force[j, f]) / newtons_per_metre
                          for f in range(2) if sim_touch[j, f])
        np.testing.assert_allclose(
            sorted(a["length"] for a in _shown(state["simulated"])), expected, atol=1e-3
        )
    assert len(set(counts)) > 1 and max(counts) < len(talos["times"]["0.5"]["cones"])
    single = talos["times"]["1.9"]
    planned, simulated = single["planned"][0], single["simulated"][0]
    height = single["extent"]["high"] - single["extent"]["low"]
    # the weight on one foot draws an arrow of a sizeable part of the robot's height
    assert 0.2 * height < max(a["length"] for a in single["planned"]) < 0.5 * height
    assert planned["color"] == 0xE00000 and simulated["color"] == 0x1450FF
    assert simulated["radius"] < planned["radius"] and simulated["order"] > planned["order"]
    assert not planned["depth_test"]  # drawn over the robot's legs

    # (e) Camera: target at half the robot's height, distance proportional to the height, the
    # robot spanning about 0.6 of the view's height for both robots.
    ratios = []
    for page in (talos, g1):
        extent = page["times"]["0.5"]["extent"]
        h = extent["high"] - extent["low"]
        position, target = np.array(page["camera"]["position"]), np.array(page["camera"]["target"])
        assert target[1] == pytest.approx(extent["low"] + 0.5 * h, abs=0.1 * h)
        ratios.append(np.linalg.norm(position - target) / h)
        span = 0.5 * (extent["ndc_high"] - extent["ndc_low"])
        assert 0.45 < span < 0.85, f"the robot spans {span:.0%} of the view's height"
    assert ratios[0] == pytest.approx(ratios[1], rel=0.05)
    talos_h = np.ptp([talos["times"]["0.5"]["extent"][k] for k in ("low", "high")])
    g1_h = np.ptp([g1["times"]["0.5"]["extent"][k] for k in ("low", "high")])
    assert talos_h > 1.2 * g1_h  # the two robots really differ in height

    print(f"\nwalks + simulation + pages {walk_pages['build_time']:.1f} s; two browser probes "
          f"{browser_time:.1f} s; cones shown per probe time {counts}; "
          f"camera distance / height {ratios[0]:.2f}, {ratios[1]:.2f}")
