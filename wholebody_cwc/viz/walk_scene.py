"""The walk's animation page (``walk.html``): the planned robot, the simulated one, the overlays.

What :func:`walk_scene` draws:

* the planned whole-body motion (the robot's own meshes and colours);
* when a simulation is given (``sim.npz`` of :mod:`wholebody_cwc.sim`), the simulated robot over
  it: the same meshes in one translucent blue (:data:`~.scene.SIM_ROBOT_COLOR`, opacity
  :data:`~.scene.SIM_ROBOT_OPACITY`), driven by the simulated ``q``; it can be hidden from the
  viewer's controls (Scene → ``simulated``);
* the terrain, the planned CoM path (orange) and the outline of every foothold (black);
* friction cones (cyan, half-angle ``atan(μ)``, 5 cm high) at the contact points of the
  footholds **active at the shown time** only (their visibility is animated from the plan's
  phases);
* contact forces as arrows, drawn over the robot: the plan's resultant force of each active
  contact at its centre (red, held per knot) and the simulated ground force of each foot that
  touches the ground, at its sole's centre (blue, per ``sim.npz`` sample). Both use one scale
  (:func:`~.scene.nice_force_scale`: the weight drawn about 0.3 of the robot's height, rounded
  to 1, 2 or 5 × 10^k N per m; Talos 2000 N/m, G1 1000 N/m), printed in the page's legend.
  The simulated arrows are thinner and drawn after the planned ones: where both agree the
  red one shows as a rim around the blue one;
* the camera framed to the robot's height (:func:`~.scene.framed_camera`), over the middle of
  the CoM path.

Units: [m], [s], [N]; force scales in [m/N] (the legend says N per m).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from ..wholebody.foot_schedule import FEET
from .scene import (
    COM_COLOR,
    CONE_COLOR,
    FORCE_COLOR,
    SIM_FORCE_COLOR,
    SIM_ROBOT_COLOR,
    ForceSeries,
    SceneBox,
    SceneOverlay,
    framed_camera,
    nice_force_scale,
)

#: Height of the drawn friction cones [m].
CONE_HEIGHT = 0.05
#: Arrow length of the robot's weight, as a fraction of its height (before rounding the scale).
FORCE_FRACTION_OF_HEIGHT = 0.3
#: Fraction of the view's height the standing robot spans.
CAMERA_FILL = 0.6
#: From the framed point towards the camera: the robot's right, ahead of it and above.
CAMERA_DIRECTION = (0.75, -1.0, 0.35)
#: Scene-tree name of the simulated robot.
SIMULATED = "simulated"


def robot_height(model: pin.Model, visual_model: pin.GeometryModel, q: np.ndarray) -> float:
    """Height of the robot's visual meshes at ``q`` [m]: highest minus lowest point.

    Mesh vertices are used where the geometry has them (BVH meshes), the corners of the
    local bounding box otherwise (primitives). Talos at half-sitting: 1.69 m; G1 at its
    bent-knee stance: 1.29 m.
    """
    data, gdata = model.createData(), pin.GeometryData(visual_model)
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, visual_model, gdata)
    low, high = np.inf, -np.inf
    for i, obj in enumerate(visual_model.geometryObjects):
        geometry = obj.geometry
        vertices = getattr(geometry, "vertices", None)
        if callable(vertices):
            points = np.asarray(vertices(), dtype=float)
        else:
            geometry.computeLocalAABB()
            lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
            points = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                               for z in (lo[2], hi[2])])
        if points.size == 0:
            continue
        placement = gdata.oMg[i]
        z = (points * np.asarray(obj.meshScale)) @ placement.rotation[2] + placement.translation[2]
        low, high = min(low, float(z.min())), max(high, float(z.max()))
    if not np.isfinite(high - low) or high - low <= 0:
        raise ValueError("the visual model has no geometry to measure")
    return high - low


def _active_intervals(plan) -> dict[str, list[tuple[float, float]]]:
    """Per contact (foothold) name, the phase spans ``(start, end)`` [s] it is active in."""
    spans: dict[str, list[tuple[float, float]]] = {}
    for phase in plan.phases:
        for contact in phase["contacts"]:
            spans.setdefault(contact["name"], []).append(
                (float(phase["start"]), float(phase["end"]))
            )
    return spans


def walk_overlay(plan, boxes: list[SceneBox], evaluation, force_scale: float):
    """The walk's overlay and its planned forces: ``(SceneOverlay, ForceSeries)``.

    Cones at every contact point of every foothold, each visible only while its foothold is
    active; the planned forces are the resultant of each active contact at its centre, one
    sample per knot of the plan (held until the next knot).

    Args:
        plan: The centroidal plan (its phases, knots ``t`` [s] and CoM ``r`` [m]).
        boxes: Terrain blocks to draw.
        evaluation: The plan's :class:`~wholebody_cwc.planning.evaluation.TrajectoryEvaluation`
            (``contact_forces`` [N], (n_knots, contacts, 3)).
        force_scale: Arrow length per newton [m/N].
    """
    spans = _active_intervals(plan)
    cones, outlines, seen = [], [], set()
    for phase in plan.phases:
        for contact in phase["contacts"]:
            if contact["name"] in seen:
                continue
            seen.add(contact["name"])
            points = np.array(contact["points"], dtype=float)
            normal = np.array(contact["normal"], dtype=float)
            outlines.append(points + 0.002 * normal)
            active = np.array(spans[contact["name"]])
            for point in points:
                cones.append((point, normal, contact["mu"], CONE_HEIGHT, active))
    forces = []
    for i in range(plan.n_knots):
        phase = plan.phases[plan.phase[i]]
        items = []
        for c, contact in enumerate(phase["contacts"]):
            force = evaluation.contact_forces[i, c]
            if np.all(np.isfinite(force)):
                items.append((np.mean(np.array(contact["points"], dtype=float), axis=0), force))
        forces.append(items)
    overlay = SceneOverlay(
        boxes=boxes,
        com_path=plan.r,
        footsteps=outlines,
        friction_cones=cones,
        force_scale=force_scale,
    )
    return overlay, ForceSeries("planned", np.asarray(plan.t, dtype=float), forces, FORCE_COLOR)


def simulated_forces(humanoid, simulation) -> ForceSeries:
    """The simulated ground force of each touching foot at its sole centre, per sample.

    One empty sample follows the last one (a sampling period later): a simulation that stopped
    early (a fall) shows no force after its end.

    Args:
        humanoid: The robot (its sole frames and rectangle).
        simulation: A :class:`~wholebody_cwc.sim.simulation.SimulationResult` (``t`` [s],
            ``q``, ``foot_force`` [N] (M, 2, 3) in world axes, ``foot_touching`` (M, 2)).
    """
    forces = []
    for k in range(len(simulation.t)):
        items = []
        for f, foot in enumerate(FEET):
            if simulation.foot_touching[k, f]:
                centre = humanoid.sole_corners(simulation.q[k], foot).mean(axis=0)
                items.append((centre, np.asarray(simulation.foot_force[k, f], dtype=float)))
        forces.append(items)
    times = np.asarray(simulation.t, dtype=float)
    period = float(np.median(np.diff(times))) if len(times) > 1 else 0.01
    times = np.append(times, times[-1] + period)
    forces.append([])
    return ForceSeries("simulated", times, forces, SIM_FORCE_COLOR, width=0.55)


def _legend(humanoid, force_scale: float, simulation) -> list[tuple[int | None, str]]:
    per_metre = 1.0 / force_scale
    lines: list[tuple[int | None, str]] = [
        (None, f"{humanoid.name}: planned motion (opaque)"),
    ]
    if simulation is not None:
        metrics = getattr(simulation, "metrics", {}) or {}
        success = getattr(simulation, "success", True)
        state = (f"fell at {metrics['fall_time_s']:.2f} s" if metrics.get("fell")
                 else ("walked" if success else "walked, bars missed") if "fell" in metrics
                 else "")
        lines.append((SIM_ROBOT_COLOR, "simulated in MuJoCo (translucent)"
                      + (f": {state}" if state else "")))
    lines.append((FORCE_COLOR, f"planned contact force (arrow 1 m = {per_metre:.0f} N)"))
    if simulation is not None:
        lines.append((SIM_FORCE_COLOR, f"simulated contact force (1 m = {per_metre:.0f} N)"))
    lines += [(CONE_COLOR, "friction cones of the active contacts"),
              (COM_COLOR, "planned CoM path")]
    return lines


def walk_scene(humanoid, plan, boxes: list[SceneBox], evaluation, motion, simulation=None,
               host: str | None = None, visual_model=None):
    """A :class:`~.viewer.MotionViewer` with the walk's scene and animation (module docstring).

    Args:
        humanoid: The robot.
        plan: The centroidal plan.
        boxes: Terrain blocks (:class:`~.scene.SceneBox`).
        evaluation: The plan's evaluation (its contact forces [N]).
        motion: The whole-body motion (``t`` [s], ``q``).
        simulation: The simulated walk (``t``, ``q``, ``foot_force``, ``foot_touching``), or
            None for the plan alone.
        host: None records in-process for the offline page (no server, no socket); otherwise a
            live Meshcat server listening on ``host`` only.
        visual_model: The robot's visual geometry (None: loaded from its URDF).
    """
    from .recorder import offline_visualizer, start_local_server
    from .viewer import MotionViewer

    visual = humanoid.load_geometry("visual") if visual_model is None else visual_model
    window = offline_visualizer() if host is None else start_local_server(host)
    try:
        viewer = MotionViewer(humanoid.model, visual, window)
    except BaseException:
        proc = getattr(window.window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait()
        raise
    try:
        height = robot_height(humanoid.model, visual, humanoid.q_nominal)
        weight = humanoid.mass * float(np.linalg.norm(plan.gravity))  # [N]
        scale = nice_force_scale(weight, height, FORCE_FRACTION_OF_HEIGHT)
        overlay, planned = walk_overlay(plan, boxes, evaluation, scale)
        viewer.add_overlay(overlay)
        series = [planned]
        ghosts = None
        if simulation is not None:
            viewer.add_ghost(SIMULATED)
            ghosts = {SIMULATED: (np.asarray(simulation.t), np.asarray(simulation.q))}
            series.append(simulated_forces(humanoid, simulation))
        middle = np.asarray(plan.r, dtype=float).mean(axis=0)
        ground = middle[2] - humanoid.nominal_com_height
        position, target = framed_camera(middle, ground, height, CAMERA_DIRECTION, CAMERA_FILL)
        viewer.set_camera(position=position, target=target)
        viewer.set_legend(_legend(humanoid, scale, simulation))
        viewer.animate(motion.t, motion.q, fps=30, force_scale=scale, ghosts=ghosts,
                       force_series=series)
    except BaseException:
        viewer.close()
        raise
    return viewer


def write_walk_html(humanoid, plan, boxes: list[SceneBox], evaluation, motion, path,
                    simulation=None) -> Path:
    """Write the walk's page to ``path`` (atomically; :func:`walk_scene`). Returns the path."""
    viewer = walk_scene(humanoid, plan, boxes, evaluation, motion, simulation)
    try:
        return viewer.save_html(Path(path))
    finally:
        viewer.close()


def ground_scene_boxes(ground_boxes) -> list[SceneBox]:
    """The simulation's terrain boxes (``terrain.json``) as :class:`~.scene.SceneBox`.

    ``terrain.json`` keeps no colour: every box is drawn in the terrain's block grey.
    """
    from ..contact.terrain import BLOCK_COLOR

    return [SceneBox(box.center, box.rotation, box.size, BLOCK_COLOR) for box in ground_boxes]
