"""Meshcat visualization of whole-body motions, with an offline HTML export.

The :class:`MotionViewer` draws a Pinocchio robot (its visual meshes), terrain blocks and the
contact overlays of the paper's figures (CoM path, footstep polygons, friction cones, contact
forces), animates a motion at real time, and exports the scene as one self-contained HTML page
(viewer JavaScript inline, meshes as data URLs, no network needed).

Opening the exported page as ``page.html?t=1.5`` seeks the animation to 1.5 s after the motion
start and pauses it; without ``?t=`` the animation plays once from the start. The page holds its
``load`` event until the whole scene has been decoded and drawn, so ``chromium --headless
--screenshot`` captures the final picture and not an empty canvas.

Meshcat is imported lazily (only when a viewer is built), so importing this module is cheap and
works without meshcat installed. Meshes are read only by :func:`load_visual_model`, never when the
kinematic model is loaded.

Units: lengths [m], times [s], forces [N]; ``force_scale`` is in [m/N].

Example:
    >>> import meshcat  # doctest: +SKIP
    >>> visual_model = load_visual_model(model, urdf_path, package_dirs=[share])  # doctest: +SKIP
    >>> viewer = MotionViewer(model, visual_model, offline_visualizer())  # doctest: +SKIP
    >>> box = SceneBox(center, np.eye(3), size)  # doctest: +SKIP
    >>> viewer.add_overlay(SceneOverlay(boxes=[box]))  # doctest: +SKIP
    >>> viewer.animate(t, q, fps=30)  # doctest: +SKIP
    >>> viewer.save_html("motion.html")  # doctest: +SKIP
    >>> viewer.close()  # doctest: +SKIP
"""

from __future__ import annotations

import math
import subprocess
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError
from .html import COMMAND_MARK, VIEWER_LINE, seek_script
from .scene import (
    COM_COLOR,
    CONE_COLOR,
    FOOTSTEP_COLOR,
    FORCE_COLOR,
    SIM_ROBOT_COLOR,
    SIM_ROBOT_OPACITY,
    ForceSeries,
    SceneBox,
    SceneOverlay,
    as_array,
)
from .transforms import (
    continuous_quaternion,
    decompose_scaled_placement,
    homogeneous,
    quat_xyzw,
    rotation_y_to,
)

if TYPE_CHECKING:  # pragma: no cover
    import meshcat



_MESHCAT_HINT = (
    "wholebody_cwc.visualization needs the 'meshcat' package (tested with 0.3.2): "
    "pip install 'meshcat>=0.3.2'"
)

#: Name of the arrow pool of :attr:`SceneOverlay.forces` and ``animate(overlay_forces=...)``.
CONTACT_FORCES = "contact"

#: Scale given to unused force arrows of the pool: small enough to be invisible, non-zero so
#: that three.js can still invert the node matrix.
_HIDDEN_SCALE = 1e-6


def _import_meshcat():
    """Import meshcat and its submodules, with an install hint on failure."""
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    except ImportError as exc:  # pragma: no cover - meshcat is a declared dependency
        raise ImportError(_MESHCAT_HINT) from exc
    return meshcat



def _ordered_mesh(geometry, material, render_order: int):
    """A meshcat Mesh whose three.js ``renderOrder`` is ``render_order``.

    meshcat lower-cases property names (``set_property("renderOrder")`` sets ``renderorder``),
    so the order goes into the object's JSON, which three.js's ObjectLoader reads.
    """
    mesh = _import_meshcat().geometry.Mesh(geometry, material)
    lower = mesh.lower

    def lowered():
        data = lower()
        data["object"]["renderOrder"] = int(render_order)
        return data

    mesh.lower = lowered
    return mesh


def load_visual_model(
    model: pin.Model,
    urdf_path: str | Path,
    package_dirs: str | Path | Sequence[str | Path] | None = None,
) -> pin.GeometryModel:
    """Load the visual geometries (meshes) of a URDF for display.

    This is the only place where meshes are read: the kinematic model is loaded without them.

    Args:
        model: Kinematic model built from the same URDF.
        urdf_path: Path of the URDF file.
        package_dirs: Folders that resolve ``package://`` URIs (for example-robot-data: its
            ``cmeel.prefix/share`` folder).

    Returns:
        The visual geometry model.

    Raises:
        InvalidInputError: If the URDF file does not exist.
    """
    urdf_path = Path(urdf_path)
    if not urdf_path.is_file():
        raise InvalidInputError(f"URDF file not found: {urdf_path}")
    if package_dirs is None:
        dirs: list[str] = []
    elif isinstance(package_dirs, (str, Path)):
        dirs = [str(package_dirs)]
    else:
        dirs = [str(d) for d in package_dirs]
    return pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.VISUAL, package_dirs=dirs)



# --------------------------------------------------------------------------------------------
# Viewer
# --------------------------------------------------------------------------------------------


class MotionViewer:
    """Show a robot, terrain and contact overlays in Meshcat, and animate whole-body motions.

    Args:
        model: Kinematic model of the robot.
        visual_model: Visual geometries (see :func:`load_visual_model`).
        viewer: Meshcat visualizer to draw into. ``None`` starts a private meshcat server
            listening on 127.0.0.1 only (stopped by :meth:`close`); for an offline export
            without any server pass :func:`~wholebody_cwc.viz.recorder.offline_visualizer`.
        root_name: Scene-tree name of the robot; overlays go under ``<root_name>_overlay``.

    Attributes:
        model: The kinematic model.
        visual_model: The visual geometry model.
        viewer: The meshcat visualizer.
        root_name: Scene-tree name of the robot.
        force_scale: Arrow length per newton [m/N] used for contact forces.
        ghosts: Scene-tree names of the second robots added by :meth:`add_ghost`.
        animation: The last ``meshcat.animation.Animation`` set by :meth:`animate` (keys are
            frame indices at its ``default_framerate``), or ``None``.
    """

    def __init__(
        self,
        model: pin.Model,
        visual_model: pin.GeometryModel,
        viewer: meshcat.Visualizer | None = None,
        root_name: str = "robot",
    ) -> None:
        """Load the robot meshes into the viewer and show the neutral configuration."""
        _import_meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        if not root_name or "/" in root_name:
            raise InvalidInputError(
                f"root_name must be a non-empty name without '/', got {root_name!r}"
            )
        self.model = model
        self.visual_model = visual_model
        self.root_name = root_name
        if viewer is None:
            from .recorder import start_local_server

            viewer = start_local_server()
        self.viewer = viewer
        self.force_scale = 1e-3
        self._closed = False
        self._data = model.createData()
        self._visual_data = pin.GeometryData(visual_model)
        self._overlay_root = f"{root_name}_overlay"
        self._overlays: list[SceneOverlay] = []
        self._pools: dict[str, tuple[int, int, float]] = {}  # name -> (count, color, width)
        self._n_overlay_items = 0
        self._camera_target: list[float] | None = None
        self._legend: list[tuple[int | None, str]] = []
        self._cone_activity: list[tuple[str, np.ndarray]] = []  # cone node, (K, 2) intervals
        self.ghosts: dict[str, list[str]] = {}
        self.animation = None

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            loader = MeshcatVisualizer(model, None, visual_model)
            loader.initViewer(viewer=self.viewer, open=False)
            loader.loadViewerModel(rootNodeName=root_name)
        self._node_names = [
            loader.getViewerNodeName(g, pin.GeometryType.VISUAL)
            for g in visual_model.geometryObjects
        ]
        self._signed_scales: list[tuple[np.ndarray, np.ndarray]] | None = None
        self._mesh_scales = [
            np.array(g.meshScale, dtype=float) for g in visual_model.geometryObjects
        ]
        self.display(pin.neutral(model))

    # ----------------------------------------------------------------------------------------
    # Robot
    # ----------------------------------------------------------------------------------------

    def _check_q(self, q: Any, name: str = "q") -> np.ndarray:
        return as_array(q, (self.model.nq,), name)

    def _geometry_poses(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(translation, quaternion xyzw, signed scale) of every visual geometry at ``q``."""
        pin.forwardKinematics(self.model, self._data, q)
        pin.updateGeometryPlacements(self.model, self._data, self.visual_model, self._visual_data)
        if self._signed_scales is None:  # constant per geometry: decomposed once
            self._signed_scales = []
            for i in range(self.visual_model.ngeoms):
                _, _, signed = decompose_scaled_placement(
                    self._visual_data.oMg[i], self._mesh_scales[i]
                )
                # R diag(mesh scale) = (R diag(mesh scale / signed)) diag(signed)
                self._signed_scales.append((np.diag(self._mesh_scales[i] / signed), signed))
        poses = []
        for i, (flip, signed) in enumerate(self._signed_scales):
            oMg = self._visual_data.oMg[i]
            quat = pin.Quaternion(oMg.rotation @ flip)
            quat.normalize()
            poses.append((oMg.translation.copy(), np.array(quat.coeffs()), signed))
        return poses

    def display(self, q: np.ndarray) -> None:
        """Place the robot at configuration ``q`` (shape (nq,)).

        Args:
            q: Configuration vector (Pinocchio layout; free-flyer quaternion x y z w).
        """
        self._place(self._node_names, self._check_q(q))

    def add_ghost(
        self,
        root_name: str = "simulated",
        color: int = SIM_ROBOT_COLOR,
        opacity: float = SIM_ROBOT_OPACITY,
    ) -> None:
        """Add a second copy of the robot, in one translucent colour, animated by :meth:`animate`.

        Used for the simulated robot over the planned one. Its meshes are sent again (the page
        grows by the robot's mesh size). Its node ``root_name`` can be hidden from the viewer's
        controls (Scene folder).

        Args:
            root_name: Scene-tree name of the copy (a new name without ``/``).
            color: Colour of every mesh, 0xRRGGBB.
            opacity: Opacity in (0, 1].
        """
        if (not root_name or "/" in root_name or root_name in self.ghosts
                or root_name in (self.root_name, self._overlay_root)):
            raise InvalidInputError(f"ghost root_name {root_name!r} is empty, has '/' or is taken")
        if not 0.0 < float(opacity) <= 1.0:
            raise InvalidInputError(f"opacity must be in (0, 1], got {opacity}")
        from pinocchio.visualize import MeshcatVisualizer

        rgba = [((int(color) >> shift) & 0xFF) / 255.0 for shift in (16, 8, 0)] + [float(opacity)]
        # Where the copy coincides with the robot (a simulation that tracks the plan), both
        # surfaces have the same depth and z-fight (blotches that change with the view): the
        # copy's materials get a polygon offset towards the camera.
        window = self.viewer.window
        send = window.send

        def send_translucent(command):
            material = getattr(getattr(command, "object", None), "material", None)
            if isinstance(getattr(material, "properties", None), dict):
                material.properties.update(
                    polygonOffset=True, polygonOffsetFactor=-2.0, polygonOffsetUnits=-4.0
                )
            return send(command)

        window.send = send_translucent
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                loader = MeshcatVisualizer(self.model, None, self.visual_model)
                loader.initViewer(viewer=self.viewer, open=False)
                loader.loadViewerModel(rootNodeName=root_name, visual_color=rgba)
        finally:
            window.send = send
        nodes = [
            loader.getViewerNodeName(g, pin.GeometryType.VISUAL)
            for g in self.visual_model.geometryObjects
        ]
        self.ghosts[root_name] = nodes
        self._place(nodes, pin.neutral(self.model))

    def _place(self, nodes: list[str], q: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self._data, q)
        pin.updateGeometryPlacements(self.model, self._data, self.visual_model, self._visual_data)
        for i, node in enumerate(nodes):
            oMg = self._visual_data.oMg[i]
            self.viewer[node].set_transform(
                homogeneous(oMg.rotation, oMg.translation, self._mesh_scales[i])
            )

    def set_legend(self, entries: Sequence[tuple[int | None, str]]) -> None:
        """Legend shown in the exported page's lower left corner.

        Args:
            entries: ``(color 0xRRGGBB or None, text)`` lines; a colour draws a swatch.
        """
        self._legend = [(None if c is None else int(c), str(text)) for c, text in entries]

    def set_camera(
        self, position: Sequence[float], target: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> None:
        """Place the default camera.

        meshcat 0.3.2 cannot move the orbit center through its commands: the live viewer keeps
        looking at the world origin. The exported page (:meth:`static_html`) also sets the orbit
        center to ``target``.

        Args:
            position: Camera position in the world frame, shape (3,) [m].
            target: Point looked at (and orbited around) in the exported page, shape (3,) [m].
        """
        position = as_array(position, (3,), "position")
        target = as_array(target, (3,), "target")
        if np.linalg.norm(position - target) < 1e-6:
            raise InvalidInputError("camera position and target must differ")
        # three.js is y-up: world (x, y, z) -> (x, z, -y); the camera's parent frames cancel out.
        self.viewer["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(position[0]), float(position[2]), float(-position[1])]
        )
        self._camera_target = [float(target[0]), float(target[2]), float(-target[1])]

    # ----------------------------------------------------------------------------------------
    # Overlays
    # ----------------------------------------------------------------------------------------

    def add_overlay(self, overlay: SceneOverlay) -> None:
        """Draw terrain blocks, CoM path, footsteps and friction cones; keep the forces.

        Overlays accumulate; their forces are animated by :meth:`animate` (the first sample's
        arrows are drawn right away).

        Args:
            overlay: Items to draw.
        """
        meshcat = _import_meshcat()
        g = meshcat.geometry
        root = self.viewer[self._overlay_root]
        if overlay.force_scale <= 0 or not math.isfinite(overlay.force_scale):
            raise InvalidInputError(
                f"force_scale must be positive [m/N], got {overlay.force_scale}"
            )

        def new_node(kind: str):
            self._n_overlay_items += 1
            return root[f"{kind}/{self._n_overlay_items}"]

        for box in overlay.boxes:
            if not isinstance(box, SceneBox):
                raise InvalidInputError(
                    f"boxes must hold SceneBox objects, got {type(box).__name__}"
                )
            node = new_node("boxes")
            node.set_object(
                g.Box(box.size.tolist()),
                g.MeshLambertMaterial(color=int(box.color), opacity=float(box.opacity)),
            )
            node.set_transform(homogeneous(box.rotation, box.center))

        if overlay.com_path is not None:
            path = as_array(overlay.com_path, (-1, 3), "com_path")
            if len(path) >= 2:
                new_node("com_path").set_object(
                    g.Line(
                        g.PointsGeometry(path.T.astype(np.float32)),
                        g.LineBasicMaterial(color=COM_COLOR, linewidth=2),
                    )
                )

        for k, polygon in enumerate(overlay.footsteps):
            poly = as_array(polygon, (-1, 3), f"footsteps[{k}]")
            if len(poly) < 2:
                raise InvalidInputError(
                    f"footsteps[{k}] needs at least 2 vertices, got {len(poly)}"
                )
            new_node("footsteps").set_object(
                g.LineLoop(
                    g.PointsGeometry(poly.T.astype(np.float32)),
                    g.LineBasicMaterial(color=FOOTSTEP_COLOR, linewidth=2),
                )
            )

        for k, cone in enumerate(overlay.friction_cones):
            try:
                apex, axis, mu, height, *active = cone
                if len(active) > 1:
                    raise ValueError
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(
                    f"friction_cones[{k}] must be (apex, axis, mu, height[, active]), "
                    f"got {cone!r}"
                ) from exc
            intervals = None
            if active and active[0] is not None:
                intervals = as_array(active[0], (-1, 2), f"friction_cones[{k}] active")
                if np.any(intervals[:, 1] < intervals[:, 0]):
                    raise InvalidInputError(
                        f"friction_cones[{k}] active intervals must have start <= end [s]"
                    )
            apex = as_array(apex, (3,), f"friction_cones[{k}] apex")
            axis = as_array(axis, (3,), f"friction_cones[{k}] axis")
            mu, height = float(mu), float(height)
            if np.linalg.norm(axis) < 1e-9 or not mu > 0 or not height > 0:
                raise InvalidInputError(
                    f"friction_cones[{k}]: axis must be non-zero, mu and height positive "
                    f"(got mu={mu}, height={height})"
                )
            axis = axis / np.linalg.norm(axis)
            node = new_node("friction_cones")
            # three.js cylinder: axis +y, centered; radiusBottom = 0 puts the apex at -height/2.
            node.set_object(
                g.Cylinder(height, radiusTop=mu * height, radiusBottom=0.0),
                g.MeshLambertMaterial(color=CONE_COLOR, opacity=0.35, depthWrite=False),
            )
            node.set_transform(homogeneous(rotation_y_to(axis), apex + 0.5 * height * axis))
            if intervals is not None:
                cone_node = f"{self._overlay_root}/friction_cones/{self._n_overlay_items}"
                self._cone_activity.append((cone_node, intervals))

        if overlay.forces:
            self.force_scale = float(overlay.force_scale)
            forces = self._check_forces(overlay.forces, None, "overlay.forces")
            self._ensure_arrows(CONTACT_FORCES, max(len(f) for f in forces), FORCE_COLOR)
            self._show_arrows(CONTACT_FORCES, forces[0])
        self._overlays.append(overlay)

    def _check_forces(self, forces, n_samples: int | None, name: str):
        """Validate per-sample force lists; returns lists of (point, force) arrays."""
        if n_samples is not None and len(forces) != n_samples:
            raise InvalidInputError(
                f"{name} must have one list per sample of t ({n_samples}), got {len(forces)}"
            )
        out = []
        for k, frame in enumerate(forces):
            items = []
            for j, item in enumerate(frame):
                try:
                    point, force = item
                except (TypeError, ValueError) as exc:
                    raise InvalidInputError(
                        f"{name}[{k}][{j}] must be (point (3,), force (3,)), got {item!r}"
                    ) from exc
                items.append(
                    (
                        as_array(point, (3,), f"{name}[{k}][{j}] point"),
                        as_array(force, (3,), f"{name}[{k}][{j}] force"),
                    )
                )
            out.append(items)
        return out

    # Force arrows: fixed pools of (shaft, head) nodes re-posed every animation frame, one pool
    # (colour and thickness) per force series. They are drawn without depth test, over the
    # robot (an arrow from a sole runs up through the foot and the shin, which would hide most
    # of it), pool after pool in creation order (three.js renderOrder).
    _SHAFT_RADIUS = 0.016
    _HEAD_RADIUS = 0.04
    _HEAD_LENGTH = 0.09

    def _arrow_nodes(self, pool: str, i: int) -> tuple[str, str]:
        base = f"{self._overlay_root}/forces/{pool}/{i}"
        return f"{base}/shaft", f"{base}/head"

    def _ensure_arrows(self, pool: str, n: int, color: int, width: float = 1.0) -> None:
        """Create arrow objects of ``color`` until the pool ``pool`` holds ``n``.

        ``width`` scales the shaft and head radii (fixed by the pool's first call).
        """
        g = _import_meshcat().geometry
        if not (math.isfinite(width) and width > 0):
            raise InvalidInputError(f"arrow width must be positive, got {width}")
        order = list(self._pools).index(pool) if pool in self._pools else len(self._pools)
        count, pool_color, width = self._pools.get(pool, (0, int(color), float(width)))
        material = g.MeshLambertMaterial(
            color=pool_color, transparent=True, opacity=0.95, depthTest=False
        )
        while count < n:
            shaft, head = self._arrow_nodes(pool, count)
            self.viewer[shaft].set_object(_ordered_mesh(
                g.Cylinder(1.0, radius=width * self._SHAFT_RADIUS), material, 10 + order
            ))
            self.viewer[head].set_object(_ordered_mesh(
                g.Cylinder(self._HEAD_LENGTH, radiusTop=0.0,
                           radiusBottom=width * self._HEAD_RADIUS),
                material,
                10 + order,
            ))
            count += 1
        self._pools[pool] = (count, pool_color, width)

    def _arrow_poses(self, pool: str, items, rest: list[np.ndarray] | None = None):
        """Pose of every arrow of ``pool``: list of (shaft (p, q, s), head (p, q, s)).

        Unused arrows get a tiny scale. ``rest`` (updated in place) keeps, per arrow, the last
        point it was drawn at, where it is parked while hidden, so that three.js interpolation
        between frames never sweeps an arrow across the scene.
        """
        poses = []
        for i in range(self._pools.get(pool, (0, 0, 1.0))[0]):
            anchor = np.zeros(3) if rest is None else rest[i]
            hidden = (anchor, np.array([0.0, 0.0, 0.0, 1.0]), np.full(3, _HIDDEN_SCALE))
            if i >= len(items):
                poses.append((hidden, hidden))
                continue
            point, force = items[i]
            if rest is not None:
                rest[i] = point
            length = float(np.linalg.norm(force)) * self.force_scale
            if length < 1e-6:
                poses.append((hidden, hidden))
                continue
            d = force / np.linalg.norm(force)
            quat = quat_xyzw(rotation_y_to(d))
            head_len = min(self._HEAD_LENGTH, length)
            shaft_len = max(length - head_len, _HIDDEN_SCALE)
            shaft = (point + 0.5 * shaft_len * d, quat, np.array([1.0, shaft_len, 1.0]))
            k = head_len / self._HEAD_LENGTH
            head = (point + (shaft_len + 0.5 * head_len) * d, quat, np.full(3, k))
            poses.append((shaft, head))
        return poses

    def _show_arrows(self, pool: str, items) -> None:
        for i, (shaft, head) in enumerate(self._arrow_poses(pool, items)):
            for node, (p, quat, s) in zip(self._arrow_nodes(pool, i), (shaft, head), strict=True):
                R = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()
                self.viewer[node].set_transform(homogeneous(R, p, s))

    # ----------------------------------------------------------------------------------------
    # Animation
    # ----------------------------------------------------------------------------------------

    def _resample(self, t: np.ndarray, q: np.ndarray, fps: float):
        """Frame times (from 0) and configurations at ``fps``, plus the source sample index."""
        duration = float(t[-1] - t[0])
        n_full = int(math.floor(duration * fps + 1e-9))
        taus = [k / fps for k in range(n_full + 1)]
        if duration - taus[-1] > 1e-9:
            taus.append(duration)  # exact end, at a fractional frame index
        taus = np.array(taus)
        configs, samples = self._configs_at(t[0] + taus, t, q)
        return taus, configs, samples

    def _configs_at(self, times: np.ndarray, t: np.ndarray, q: np.ndarray):
        """Configurations of ``q(t)`` at ``times`` [s] (interpolated; held before and after).

        Returns the configurations and, per time, the index of the sample at or before it
        (0 before the first).
        """
        configs, samples = [], []
        for time in times:
            i = int(np.searchsorted(t, time + 1e-12, side="right")) - 1
            i = min(max(i, 0), len(t) - 1)
            samples.append(i)
            if i >= len(t) - 1 or time <= t[0]:
                configs.append(q[i].copy())
                continue
            alpha = (time - t[i]) / (t[i + 1] - t[i])
            configs.append(pin.interpolate(self.model, q[i], q[i + 1], float(np.clip(alpha, 0, 1))))
        return configs, samples

    def _check_motion(self, t, q, name: str) -> tuple[np.ndarray, np.ndarray]:
        t = as_array(t, (-1,), f"{name} t")
        q = as_array(q, (-1, self.model.nq), f"{name} q")
        if len(t) == 0 or len(q) != len(t):
            raise InvalidInputError(
                f"{name}: t and q must have the same non-zero length, got {len(t)}, {len(q)}"
            )
        if len(t) > 1 and np.any(np.diff(t) <= 0):
            raise InvalidInputError(f"{name}: t must be strictly increasing")
        return t, q

    def animate(
        self,
        t: np.ndarray,
        q: np.ndarray,
        overlay_forces: list[list[tuple[np.ndarray, np.ndarray]]] | None = None,
        fps: float = 30,
        *,
        force_scale: float | None = None,
        play: bool = True,
        repetitions: int = 1,
        ghosts: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
        force_series: Sequence[ForceSeries] = (),
    ) -> int:
        """Set a real-time animation of the motion ``q(t)`` (and of the contact forces).

        The motion is resampled at ``fps`` frames per second (configurations interpolated on
        the configuration manifold with ``pin.interpolate``; the last frame is exactly at
        ``t[-1]``), so that the browser plays it at real time: animation time ``s`` shows the
        motion at ``t[0] + s``. Each geometry is animated through its position, rotation and
        signed scale (mirrored meshes stay right). Forces are held from sample ``i`` until
        sample ``i + 1``. Friction cones given with ``active`` intervals are visible only
        inside them (an animated ``visible`` property).

        Args:
            t: Sample times, shape (N,) [s], strictly increasing.
            q: Configurations, shape (N, nq).
            overlay_forces: Contact forces, one list of ``(point (3,) [m], force (3,) [N])`` per
                sample, drawn in :data:`~wholebody_cwc.viz.scene.FORCE_COLOR`. ``None`` uses
                the forces of the overlays added so far, if their length matches N.
            fps: Frames per second of the resampled animation.
            force_scale: Arrow length per newton [m/N]; ``None`` keeps :attr:`force_scale`.
            play: Start playing as soon as a browser loads the scene.
            repetitions: How many times the animation plays.
            ghosts: Motions of the robots added by :meth:`add_ghost`, ``{name: (t (M,) [s],
                q (M, nq))}`` on the same clock as ``t`` (each held at its first / last
                configuration outside its own time span).
            force_series: More forces, each on its own time base and in its own colour
                (:class:`~wholebody_cwc.viz.scene.ForceSeries`; no arrow before its first
                sample).

        Returns:
            The number of animation frames.

        Raises:
            InvalidInputError: On malformed times, configurations or forces.
        """
        meshcat = _import_meshcat()
        t, q = self._check_motion(t, q, "motion")
        if not (math.isfinite(fps) and fps > 0):
            raise InvalidInputError(f"fps must be positive, got {fps}")
        if force_scale is not None:
            if not (math.isfinite(force_scale) and force_scale > 0):
                raise InvalidInputError(f"force_scale must be positive [m/N], got {force_scale}")
            self.force_scale = float(force_scale)
        if overlay_forces is None:
            stored = [o.forces for o in self._overlays if o.forces]
            overlay_forces = stored[-1] if stored and len(stored[-1]) == len(t) else None
            if stored and overlay_forces is None:
                warnings.warn(
                    "overlay forces do not match the number of samples of t; not animated",
                    stacklevel=2,
                )
        series: list[tuple[str, np.ndarray, list]] = []
        if overlay_forces is not None:
            forces = self._check_forces(overlay_forces, len(t), "overlay_forces")
            self._ensure_arrows(CONTACT_FORCES, max((len(f) for f in forces), default=0),
                                FORCE_COLOR)
            series.append((CONTACT_FORCES, t, forces))
        for k, extra in enumerate(force_series):
            if not isinstance(extra, ForceSeries) or not extra.name or "/" in extra.name:
                raise InvalidInputError(
                    f"force_series[{k}] must be a ForceSeries with a name without '/'"
                )
            if extra.name == CONTACT_FORCES and overlay_forces is not None or any(
                extra.name == name for name, _, _ in series
            ):
                raise InvalidInputError(f"force_series[{k}]: name {extra.name!r} is used twice")
            times = as_array(extra.t, (-1,), f"force_series[{k}].t")
            if len(times) > 1 and np.any(np.diff(times) <= 0):
                raise InvalidInputError(f"force_series[{k}].t must be strictly increasing")
            forces = self._check_forces(extra.forces, len(times), f"force_series[{k}].forces")
            self._ensure_arrows(extra.name, max((len(f) for f in forces), default=0),
                                extra.color, extra.width)
            series.append((extra.name, times, forces))
        ghost_motions = {}
        for name, motion in (ghosts or {}).items():
            if name not in self.ghosts:
                raise InvalidInputError(f"ghosts: {name!r} was not added by add_ghost")
            try:
                ghost_t, ghost_q = motion
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(f"ghosts[{name!r}] must be (t, q)") from exc
            ghost_motions[name] = self._check_motion(ghost_t, ghost_q, f"ghosts[{name!r}]")

        taus, configs, _ = self._resample(t, q, fps)
        times = t[0] + taus
        ghost_configs = {
            name: self._configs_at(times, *motion)[0] for name, motion in ghost_motions.items()
        }
        # per force series and frame: the sample shown (-1: before the first sample, none)
        shown = [
            (name, forces, np.searchsorted(st, times + 1e-12, side="right") - 1)
            for name, st, forces in series
        ]
        anim = meshcat.animation.Animation(default_framerate=fps)
        last_quat: dict[str, np.ndarray] = {}

        def put(frame_vis, node: str, pose, with_scale: bool) -> None:
            p, quat, s = pose
            quat = continuous_quaternion(quat, last_quat.get(node))
            last_quat[node] = quat
            fv = frame_vis[node]
            fv.set_property("position", "vector3", [float(x) for x in p])
            fv.set_property("quaternion", "quaternion", [float(x) for x in quat])
            if with_scale:
                fv.set_property("scale", "vector3", [float(x) for x in s])

        n_frames = len(taus)
        rests = {}
        for name, forces, _ in shown:  # park each arrow at its first point from the start
            rest = [np.zeros(3) for _ in range(self._pools[name][0])]
            for frame in reversed(forces):
                for i, (point, _) in enumerate(frame):
                    rest[i] = point
            rests[name] = rest
        robots = [(self._node_names, configs)] + [
            (self.ghosts[name], ghost_configs[name]) for name in ghost_configs
        ]
        for k, tau in enumerate(taus):
            frame_vis = anim.at_frame(self.viewer, float(tau * fps))
            # Mesh scales are constant: keys at the first and the last frame are enough.
            ends = k == 0 or k == n_frames - 1
            for nodes, robot_configs in robots:
                for node, pose in zip(nodes, self._geometry_poses(robot_configs[k]), strict=True):
                    put(frame_vis, node, pose, ends)
            for name, forces, index in shown:
                items = forces[index[k]] if index[k] >= 0 else []
                for i, (shaft, head) in enumerate(self._arrow_poses(name, items, rests[name])):
                    shaft_node, head_node = self._arrow_nodes(name, i)
                    put(frame_vis, shaft_node, shaft, True)
                    put(frame_vis, head_node, head, True)
        # Cones with active intervals: a discrete visible track, keyed where it changes.
        for node, intervals in self._cone_activity:
            visible = np.any(
                (times[:, None] >= intervals[:, 0] - 1e-9)
                & (times[:, None] <= intervals[:, 1] + 1e-9),
                axis=1,
            )
            for k in range(n_frames):
                if k in (0, n_frames - 1) or visible[k] != visible[k - 1]:
                    anim.at_frame(self.viewer, float(taus[k] * fps))[node].set_property(
                        "visible", "boolean", bool(visible[k])
                    )
            self.viewer[node].set_property("visible", bool(visible[0]))
        self.display(configs[0])
        for name in ghost_configs:
            self._place(self.ghosts[name], ghost_configs[name][0])
        for name in self._pools:
            first = [(n, f, i) for n, f, i in shown if n == name]
            items = first[0][1][first[0][2][0]] if first and first[0][2][0] >= 0 else []
            self._show_arrows(name, items)
        self.viewer.set_animation(anim, play=play, repetitions=int(repetitions))
        self.animation = anim
        return n_frames

    # ----------------------------------------------------------------------------------------
    # Export and shutdown
    # ----------------------------------------------------------------------------------------

    def static_html(self) -> str:
        """Self-contained HTML page of the current scene, animation included.

        The page needs no network (viewer JavaScript inline, assets as data URLs). Opening it as
        ``page.html?t=1.5`` seeks the animation to 1.5 s (animation time, i.e. ``t[0] + 1.5`` of
        the motion) and pauses; without ``?t=`` it plays from the start once everything is
        loaded. The page's ``load`` event is held until the scene has been drawn (30 s at
        most), and ``window.wbcStatus`` becomes ``"seeked"``, ``"playing"`` or ``"timeout"``;
        ``window.wbcSeek(t)`` seeks from the browser console. The status is also the
        ``data-wbc-status`` attribute of ``<html>`` (visible with ``chromium --dump-dom``).

        Returns:
            The HTML text.
        """
        html = self.viewer.static_html()
        if VIEWER_LINE not in html:
            warnings.warn(
                "unexpected meshcat static HTML layout: the ?t= seek script was not injected",
                stacklevel=2,
            )
            return html
        script = seek_script(html.count(COMMAND_MARK), self._camera_target, self._legend)
        return html.replace(VIEWER_LINE, VIEWER_LINE + script, 1)

    def save_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` (UTF-8, atomically) and return the path."""
        from ..fileio import atomic_write

        return atomic_write(Path(path), self.static_html())

    def close(self) -> None:
        """Stop the viewer's meshcat server process; never raises, safe to call twice.

        meshcat 0.3.2's ``Visualizer.close()`` raises, so the server subprocess is terminated
        directly. A viewer passed in by the caller is stopped too.
        """
        if self._closed:
            return
        self._closed = True
        window = getattr(self.viewer, "window", None)
        proc = getattr(window, "server_proc", None)
        try:
            if proc is not None and proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=5)
            for stream in (getattr(proc, "stdout", None), getattr(proc, "stderr", None)):
                if stream is not None:
                    stream.close()
        except Exception:  # noqa: BLE001 - closing must not raise
            pass
        try:
            window.zmq_socket.close(linger=0)
        except Exception:  # noqa: BLE001
            pass

    def __enter__(self) -> MotionViewer:
        """Return self (use ``with MotionViewer(...) as viewer:``)."""
        return self

    def __exit__(self, *exc_info) -> None:
        """Close the viewer."""
        self.close()

