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



#: Colors (0xRRGGBB).
FORCE_COLOR = 0xFF0000
CONE_COLOR = 0x00FFFF
FOOTSTEP_COLOR = 0x000000
COM_COLOR = 0xFF7F00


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
        friction_cones: Friction cones ``(apex (3,) [m], axis (3,) unit, mu, height [m])``, drawn
            as cyan semi-transparent cones with their apex at the contact point, opening along
            ``axis`` with half-angle ``atan(mu)`` (as in Fig. 1 of Dai & Tedrake, 2016).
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
