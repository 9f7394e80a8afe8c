"""What a scene holds besides the robot: terrain boxes and contact overlays.

The overlays of the paper's figures: CoM path, footstep polygons, friction cones, contact
forces. Lengths [m], forces [N], ``force_scale`` [m/N], colors as 0xRRGGBB.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import InvalidInputError

if TYPE_CHECKING:  # pragma: no cover
    pass



#: Colors (0xRRGGBB): planned contact forces (red), simulated ones (blue, the colour of the
#: simulated robot), friction cones (cyan), footstep outlines (black), CoM path (orange).
FORCE_COLOR = 0xE00000
SIM_FORCE_COLOR = 0x1450FF
SIM_ROBOT_COLOR = 0x3C78FF
CONE_COLOR = 0x00D8D8
FOOTSTEP_COLOR = 0x000000
COM_COLOR = 0xFF7F00
#: Opacity of the simulated (second, translucent) robot.
SIM_ROBOT_OPACITY = 0.4


# --------------------------------------------------------------------------------------------
# Scene description
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SceneBox:
    """A terrain block (a box), drawn as a solid.

    Frozen (its arrays are read-only); compared and hashed by identity since it holds arrays.

    Attributes:
        center: Box center in the world frame, shape (3,) [m].
        rotation: Box orientation (world_R_box), shape (3, 3).
        size: Full edge lengths along the box axes, shape (3,) [m].
        color: Color as 0xRRGGBB.
        opacity: Opacity in [0, 1]; below 1 the box is drawn transparent.
    """

    center: np.ndarray
    rotation: np.ndarray
    size: np.ndarray
    color: int = 0x999999
    opacity: float = 1.0

    def __post_init__(self) -> None:
        """Validate and freeze the arrays."""
        center = as_array(self.center, (3,), "SceneBox.center")
        rotation = as_array(self.rotation, (3, 3), "SceneBox.rotation")
        size = as_array(self.size, (3,), "SceneBox.size")
        if np.any(size <= 0):
            raise InvalidInputError(f"SceneBox.size must be positive [m], got {size.tolist()}")
        if (
            not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6)
            or np.linalg.det(rotation) <= 0
        ):
            raise InvalidInputError(
                f"SceneBox.rotation must be a rotation matrix, got {rotation.tolist()}"
            )
        if not 0.0 <= float(self.opacity) <= 1.0:
            raise InvalidInputError(f"SceneBox.opacity must be in [0, 1], got {self.opacity}")
        for name, value in (("center", center), ("rotation", rotation), ("size", size)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)


@dataclass
class SceneOverlay:
    """Extras drawn on top of the robot.

    Attributes:
        boxes: Terrain blocks.
        com_path: CoM trajectory, shape (N, 3) [m], drawn as a line; ``None`` for none.
        footsteps: Contact polygons, each of shape (M, 3) [m] (M >= 2 vertices in order),
            drawn as closed black line loops.
        friction_cones: Friction cones ``(apex (3,) [m], axis (3,) unit, mu, height [m])`` or
            ``(apex, axis, mu, height, active)``, drawn as cyan semi-transparent cones with their
            apex at the contact point, opening along ``axis`` with half-angle ``atan(mu)`` (as in
            Fig. 1 of Dai & Tedrake, 2016). ``active`` is a sequence of ``(start, end)`` motion
            times [s]: :meth:`MotionViewer.animate` shows the cone only inside them (its
            ``visible`` property is animated); without it the cone is always shown.
        forces: Contact forces, one list per sample of the motion given to
            :meth:`MotionViewer.animate` (same length as its ``t``); each entry is a list of
            ``(point (3,) [m], force (3,) [N])``. Drawn as red arrows of length
            ``|force| * force_scale``, each visible only while its sample is the current one.
            Without an animation, the first sample's arrows are drawn.
        force_scale: Arrow length per newton [m/N]; the default 1e-3 draws Talos's weight
            (about 886 N) as a 0.89 m arrow.
    """

    boxes: list[SceneBox] = field(default_factory=list)
    com_path: np.ndarray | None = None
    footsteps: list[np.ndarray] = field(default_factory=list)
    friction_cones: list[tuple[np.ndarray, np.ndarray, float, float]] = field(default_factory=list)
    forces: list[list[tuple[np.ndarray, np.ndarray]]] = field(default_factory=list)
    force_scale: float = 1e-3



@dataclass
class ForceSeries:
    """Contact forces sampled on their own time base, drawn as arrows of one colour.

    Sample ``i`` is shown from ``t[i]`` until ``t[i + 1]`` (the last one until the end).

    Attributes:
        name: Scene-tree name of the arrow pool (``<overlay>/forces/<name>/<i>``), no ``/``.
        t: Sample times [s], shape (K,), strictly increasing, on the animated motion's clock.
        forces: One list of ``(point (3,) [m], force (3,) [N])`` per sample (K lists).
        color: Arrow colour as 0xRRGGBB.
        width: Arrow thickness relative to the default (shaft radius 16 mm, head 40 mm); a
            thinner series drawn after a thicker one stays visible inside it when both coincide.
    """

    name: str
    t: np.ndarray
    forces: list[list[tuple[np.ndarray, np.ndarray]]]
    color: int = FORCE_COLOR
    width: float = 1.0


def nice_force_scale(weight: float, height: float, fraction: float = 0.3) -> float:
    """A round arrow scale [m/N] that draws ``weight`` about ``fraction * height`` long.

    The scale in N per m is ``weight / (fraction * height)`` rounded (in log scale) to the
    nearest 1, 2 or 5 times a power of ten: Talos (886 N, 1.69 m): 2000 N/m (its weight
    0.44 m long); G1 (327 N, 1.29 m): 1000 N/m (0.33 m).

    Args:
        weight: Robot weight m|g| [N].
        height: Robot height [m].
        fraction: Wanted arrow length of the weight, as a fraction of the height.

    Returns:
        The scale in [m/N] (1 / (N per m)).
    """
    if not (weight > 0 and height > 0 and fraction > 0):
        raise InvalidInputError(
            f"weight, height and fraction must be positive, got {weight}, {height}, {fraction}"
        )
    newtons_per_metre = weight / (fraction * height)
    decade = 10.0 ** np.floor(np.log10(newtons_per_metre))
    steps = np.array([1.0, 2.0, 5.0, 10.0]) * decade
    best = steps[np.argmin(np.abs(np.log(steps / newtons_per_metre)))]
    return float(1.0 / best)


def framed_camera(
    center: np.ndarray,
    ground_z: float,
    height: float,
    direction=(0.2, -1.0, 0.25),
    fill: float = 0.55,
    fov_deg: float = 75.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Camera ``(position, target)`` [m] that frames a standing robot of ``height``.

    The target is at half the robot's height above ``ground_z`` over ``center``; the camera
    looks at it along ``-direction`` from the distance at which the robot's height spans
    ``fill`` of the vertical field of view ``fov_deg`` (meshcat's default camera: 75 deg), so a
    1.3 m G1 fills as much of the picture as a 1.7 m Talos.

    Args:
        center: Point over which the robot is framed (x, y used) [m], shape (3,) or (2,).
        ground_z: Height of the ground under the robot [m].
        height: Robot height [m] (> 0).
        direction: From the target towards the camera (normalized here); default: from the
            robot's right (-y), a little ahead (+x) and above.
        fill: Fraction of the view's height the robot spans, in (0, 1].
        fov_deg: Vertical field of view of the camera [deg].
    """
    center = np.asarray(center, dtype=float)
    direction = np.asarray(direction, dtype=float)
    if not (height > 0 and 0 < fill <= 1 and 0 < fov_deg < 180) or not np.linalg.norm(direction):
        raise InvalidInputError(
            f"framed_camera: height {height} m, fill {fill}, fov {fov_deg} deg, direction "
            f"{direction.tolist()}: expected positive height, fill in (0, 1], 0 < fov < 180, "
            "a non-zero direction"
        )
    target = np.array([center[0], center[1], ground_z + 0.5 * height])
    distance = height / (fill * 2.0 * np.tan(np.radians(0.5 * fov_deg)))
    return target + distance * direction / np.linalg.norm(direction), target


def as_array(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Convert to a finite float array of the given shape (-1 = any length)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a numeric array of shape {shape}") from exc
    ok = arr.ndim == len(shape) and all(
        s in (-1, n) for s, n in zip(shape, arr.shape, strict=False)
    )
    if not ok:
        raise InvalidInputError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or infinite values")
    return arr





def terrain_scene_boxes(terrain, opacity: float = 1.0) -> list[SceneBox]:
    """The boxes of a :class:`~wholebody_cwc.Terrain` as :class:`SceneBox` (for MotionViewer).

    Args:
        terrain: The terrain (its ``boxes``: centre [m], rotation, size [m] and color each).
        opacity: Opacity of every box, in [0, 1].
    """
    return [SceneBox(b.center, b.rotation, b.size, b.color, opacity) for b in terrain.boxes]
