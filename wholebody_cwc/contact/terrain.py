"""Terrain courses: steppable top faces to plan footsteps on, and boxes to draw (Sec. IV-B, Fig. 9).

A :class:`Terrain` holds

* ``surfaces``: the steppable top faces (:class:`TerrainSurface`: a rectangle with a pose, a size
  and a friction coefficient; its frame has the same convention as :class:`ContactSurface`:
  rotation columns = tangent x, tangent y, normal pointing up out of the terrain);
* ``boxes``: what to draw (:class:`TerrainBox`); a box that carries a surface has its top face
  exactly on that surface (top-face centre = surface position, box rotation = surface rotation,
  box size x/y = surface size);
* ``footholds``: the course's intended sequence of surfaces to step on (used by
  :func:`wholebody_cwc.contact.footsteps.footsteps_for_terrain`).

Constructors: :meth:`Terrain.flat`, :meth:`Terrain.tilted_course` (the paper's tilted course,
modelled on the DARPA Robotics Challenge cinder-block terrain) and :meth:`Terrain.stairs`.
All lengths in metres, angles in degrees where the argument name says ``_deg``. See
``docs/terrain.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..exceptions import GeometryError, InvalidInputError
from ..geometry.spatial import rpy_to_rotation
from ..validation import finite_array
from .surface import ContactSurface

#: Colours (0xRRGGBB) used by the constructors.
GROUND_COLOR = 0xB8B8B8
BLOCK_COLOR = 0x8A8A8A
TILTED_BLOCK_COLOR = 0xA0522D
PEDESTAL_COLOR = 0x6E6E6E
STAIR_COLOR = 0x9A9A9A


def _finite_array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    return finite_array(name, value, shape)


def _check_rotation(name: str, rotation: np.ndarray) -> None:
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0:
        raise InvalidInputError(
            f"{name} = {np.round(rotation, 6).tolist()} is not a rotation matrix (orthonormal, "
            "det +1)."
        )


def _freeze(obj, **values) -> None:
    for key, value in values.items():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
        object.__setattr__(obj, key, value)


@dataclass(frozen=True, eq=False)
class TerrainBox:
    """A box to draw (a block, a stair, the ground slab).

    Frozen, arrays read-only; compared by identity (it holds arrays).

    Attributes:
        center: Box centre in world [m] (3,).
        rotation: Box-to-world rotation (3, 3); column 2 is the box's "up" axis.
        size: Full edge lengths along the box axes [m] (3,).
        color: Colour as 0xRRGGBB.
        surface: Name of the :class:`TerrainSurface` that is this box's top face (the face at
            ``+size[2] / 2`` along column 2), or None when the box carries no steppable face
            (a pedestal under a tilted block).
    """

    center: np.ndarray
    rotation: np.ndarray
    size: np.ndarray
    color: int = BLOCK_COLOR
    surface: str | None = None

    def __post_init__(self) -> None:
        """Validate and freeze the arrays."""
        center = _finite_array("TerrainBox.center", self.center, (3,))
        rotation = _finite_array("TerrainBox.rotation", self.rotation, (3, 3))
        size = _finite_array("TerrainBox.size", self.size, (3,))
        _check_rotation("TerrainBox.rotation", rotation)
        if np.any(size <= 0):
            raise InvalidInputError(
                f"TerrainBox.size = {size.tolist()} m; expected three lengths > 0."
            )
        if not 0 <= int(self.color) <= 0xFFFFFF:
            raise InvalidInputError(
                f"TerrainBox.color = {self.color!r}; expected 0x000000-0xFFFFFF."
            )
        _freeze(self, center=center, rotation=rotation, size=size, color=int(self.color))

    @property
    def top_center(self) -> np.ndarray:
        """Centre of the top face (the face at ``+size[2]/2`` along the box z axis) [m] (3,)."""
        return self.center + 0.5 * self.size[2] * self.rotation[:, 2]

    @property
    def top_normal(self) -> np.ndarray:
        """Outward unit normal of the top face (3,)."""
        return self.rotation[:, 2].copy()


@dataclass(frozen=True, eq=False)
class TerrainSurface:
    """A steppable rectangular top face with Coulomb friction.

    The surface frame follows :class:`ContactSurface`: origin ``position`` at the centre of the
    rectangle, rotation columns = tangent x, tangent y, normal (pointing up, out of the terrain).

    Attributes:
        name: Unique label, e.g. ``"block_2_left"``.
        position: Centre of the face in world [m] (3,).
        rotation: Surface-to-world rotation (3, 3); column 2 is the normal (n_z > 0).
        size: Full length along tangent x and width along tangent y [m] (2,).
        mu: Friction coefficient (> 0).
    """

    name: str
    position: np.ndarray
    rotation: np.ndarray
    size: np.ndarray
    mu: float

    def __post_init__(self) -> None:
        """Validate and freeze."""
        label = f"TerrainSurface {self.name!r}"
        position = _finite_array(f"{label} position", self.position, (3,))
        rotation = _finite_array(f"{label} rotation", self.rotation, (3, 3))
        size = _finite_array(f"{label} size", self.size, (2,))
        _check_rotation(f"{label} rotation", rotation)
        if np.any(size <= 0):
            raise GeometryError(f"{label} size = {size.tolist()} m; expected length, width > 0.")
        if rotation[2, 2] <= 1e-3:
            raise GeometryError(
                f"{label} normal {np.round(rotation[:, 2], 4).tolist()} does not point up "
                "(n_z <= 0.001); a steppable face must face upwards. Flip or re-orient it."
            )
        try:
            mu = float(self.mu)
        except (TypeError, ValueError) as error:
            raise InvalidInputError(f"{label} mu = {self.mu!r}; expected a number > 0.") from error
        if not np.isfinite(mu) or mu <= 0:
            raise InvalidInputError(f"{label} mu = {self.mu}; expected a finite number > 0.")
        _freeze(self, position=position, rotation=rotation, size=size, mu=mu)

    # ----------------------------------------------------------------- geometry
    @property
    def normal(self) -> np.ndarray:
        """Unit normal in world (3,), pointing up."""
        return self.rotation[:, 2].copy()

    @property
    def center(self) -> np.ndarray:
        """Centre of the face [m] (3,) (= ``position``)."""
        return self.position.copy()

    @property
    def vertices(self) -> np.ndarray:
        """Rectangle corners in the surface frame [m] (4, 2), counter-clockwise."""
        hx, hy = 0.5 * self.size
        return np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])

    @property
    def points(self) -> np.ndarray:
        """Rectangle corners in world [m] (4, 3)."""
        local = np.hstack([self.vertices, np.zeros((4, 1))])
        return self.position + local @ self.rotation.T

    @property
    def tilt_deg(self) -> float:
        """Angle between the normal and the vertical [deg]."""
        return float(np.degrees(np.arccos(np.clip(self.rotation[2, 2], -1.0, 1.0))))

    def local_coordinates(self, points) -> np.ndarray:
        """World points (M, 3) or (3,) [m] in the surface frame (u, v, height above the plane)."""
        points = np.asarray(points, float)
        return (points - self.position) @ self.rotation

    def height_at(self, x, y):
        """Height z [m] of the face's plane above (x, y) (scalars or arrays; inside or not)."""
        n = self.rotation[:, 2]
        p = self.position
        return (
            p[2]
            - (n[0] * (np.asarray(x, float) - p[0]) + n[1] * (np.asarray(y, float) - p[1])) / n[2]
        )

    def contains_xy(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether the vertical line through (x, y) hits the face at least ``margin`` [m] inside."""
        point = np.array([x, y, float(self.height_at(x, y))])
        u, v, _ = self.local_coordinates(point)
        hx, hy = 0.5 * self.size
        return bool(abs(u) <= hx - margin + 1e-12 and abs(v) <= hy - margin + 1e-12)

    def contact_surface(self, name: str | None = None) -> ContactSurface:
        """The whole face as a :class:`ContactSurface` (4 corner contact points)."""
        return ContactSurface.rectangle(
            name or self.name, self.position, self.rotation, self.size[0], self.size[1], self.mu
        )

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {
            "name": self.name,
            "position": self.position.tolist(),
            "rotation": self.rotation.tolist(),
            "size": self.size.tolist(),
            "mu": self.mu,
        }


@dataclass(frozen=True)
class Foothold:
    """One entry of a course's intended stepping sequence.

    Attributes:
        surface: Name of the surface to step on.
        foot: ``"left"``/``"right"`` when the course assigns the foot (a column of blocks), or
            None to let the feet alternate (stairs).
    """

    surface: str
    foot: str | None = None

    def __post_init__(self) -> None:
        """Validate the foot."""
        if self.foot not in (None, "left", "right"):
            raise InvalidInputError(
                f"Foothold foot = {self.foot!r}; expected 'left', 'right' or None."
            )


class Terrain:
    """Steppable surfaces, boxes to draw, and the course's stepping sequence.

    Args:
        surfaces: The steppable top faces (unique names).
        boxes: Boxes to draw.
        footholds: Intended stepping sequence (surface names, optionally with the foot); empty
            for open terrain (flat ground), where footsteps are laid out by step length.
        name: Label.
        description: One line (dimensions).
    """

    def __init__(
        self,
        surfaces: Sequence[TerrainSurface],
        boxes: Sequence[TerrainBox] = (),
        footholds: Sequence[Foothold] = (),
        name: str = "terrain",
        description: str = "",
    ):
        """Validate names and references (see the class docstring)."""
        self.surfaces: tuple[TerrainSurface, ...] = tuple(surfaces)
        self.boxes: tuple[TerrainBox, ...] = tuple(boxes)
        self.footholds: tuple[Foothold, ...] = tuple(footholds)
        self.name = name
        self.description = description
        if not self.surfaces:
            raise InvalidInputError("a Terrain needs at least one steppable surface.")
        self._by_name: dict[str, TerrainSurface] = {}
        for surface in self.surfaces:
            if not isinstance(surface, TerrainSurface):
                raise InvalidInputError(f"surface {surface!r} is not a TerrainSurface.")
            if surface.name in self._by_name:
                raise InvalidInputError(
                    f"two terrain surfaces are named {surface.name!r}; names must be unique."
                )
            self._by_name[surface.name] = surface
        for box in self.boxes:
            if box.surface is not None and box.surface not in self._by_name:
                raise InvalidInputError(
                    f"a TerrainBox carries surface {box.surface!r}, which is not in the terrain "
                    f"(surfaces: {', '.join(self._by_name)})."
                )
        for hold in self.footholds:
            if hold.surface not in self._by_name:
                raise InvalidInputError(
                    f"foothold on surface {hold.surface!r}, which is not in the terrain "
                    f"(surfaces: {', '.join(self._by_name)})."
                )

    # ----------------------------------------------------------------- queries
    def surface(self, name: str) -> TerrainSurface:
        """Surface by name."""
        try:
            return self._by_name[name]
        except KeyError:
            raise InvalidInputError(
                f"no terrain surface named {name!r}; surfaces: {', '.join(self._by_name)}."
            ) from None

    def box_of(self, surface: str) -> TerrainBox | None:
        """The box whose top face is ``surface`` (None if it is not drawn)."""
        for box in self.boxes:
            if box.surface == surface:
                return box
        return None

    def surface_at(self, x: float, y: float, margin: float = 0.0) -> TerrainSurface | None:
        """The surface a foot coming from above lands on at (x, y), or None for nothing there.

        Among the faces whose vertical projection contains (x, y) (at least ``margin`` [m]
        inside), the highest one at (x, y) (a block on the ground hides the ground under it).
        """
        x, y = float(x), float(y)
        if not (np.isfinite(x) and np.isfinite(y)):
            raise InvalidInputError(f"surface_at({x}, {y}): expected finite coordinates [m].")
        best, best_z = None, -np.inf
        for surface in self.surfaces:
            if surface.contains_xy(x, y, margin):
                z = float(surface.height_at(x, y))
                if z > best_z + 1e-12:
                    best, best_z = surface, z
        return best

    def height_at(self, x: float, y: float) -> float | None:
        """Terrain height [m] at (x, y): that of :meth:`surface_at`, None over nothing."""
        surface = self.surface_at(x, y)
        return None if surface is None else float(surface.height_at(x, y))

    def summary(self) -> str:
        """Multi-line text: the surfaces with pose, size, tilt and friction."""
        lines = [f"{self.name}: {self.description}".rstrip(": ")]
        for s in self.surfaces:
            lines.append(
                f"  {s.name:16s} centre {np.round(s.position, 3).tolist()} m, size "
                f"{np.round(s.size, 3).tolist()} m, tilt {s.tilt_deg:.1f} deg, mu {s.mu:g}"
            )
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"Terrain({self.name!r}, {len(self.surfaces)} surfaces, {len(self.boxes)} boxes, "
            f"{len(self.footholds)} footholds)"
        )

    # ----------------------------------------------------------------- constructors
    @classmethod
    def flat(
        cls, mu: float = 1.0, size: float = 20.0, thickness: float = 0.1, center=(0.0, 0.0)
    ) -> Terrain:
        """Flat ground: one horizontal ``size`` x ``size`` face at z = 0 (drawn as a slab).

        Args:
            mu: Friction coefficient.
            size: Side of the square face [m].
            thickness: Slab thickness drawn below z = 0 [m].
            center: (x, y) centre of the face [m].
        """
        _positive("Terrain.flat size", size)
        _positive("Terrain.flat thickness", thickness)
        cx, cy = _finite_array("Terrain.flat center", center, (2,))
        ground = TerrainSurface("ground", [cx, cy, 0.0], np.eye(3), [size, size], mu)
        box = TerrainBox(
            [cx, cy, -0.5 * thickness], np.eye(3), [size, size, thickness], GROUND_COLOR, "ground"
        )
        return cls([ground], [box], (), "flat", f"flat ground {size:g} x {size:g} m, mu = {mu:g}")

    @classmethod
    def tilted_course(
        cls,
        n_rows: int = 4,
        block_size: float = 0.4,
        tilt_deg: float = 15.0,
        mu: float = 0.4,
        layer_height: float = 0.15,
        levels: Sequence[int] | None = None,
        tilts: Sequence[tuple[tuple[float, float], tuple[float, float]]] | None = None,
        start_x: float = 0.2,
        block_thickness: float = 0.15,
        ground_margin: float = 1.0,
    ) -> Terrain:
        """Rows of tilted cinder blocks, modelled on the DRC terrain the paper adapts (Sec. IV-B).

        Geometry (defaults; x is the walking direction, y to the left, z up, ground at z = 0):

        * ``n_rows = 4`` rows along x, each of **two columns**: a left block (centre y = +0.2 m)
          for the left foot and a right block (y = -0.2 m) for the right foot. Each block's top
          face is **0.4 x 0.4 m** (a 16 x 16 in square, two 8 x 16 in cinder blocks side by
          side), rows adjacent (no gap): row k spans x in [0.2 + 0.4 k, 0.6 + 0.4 k] m, centre
          x = 0.4 + 0.4 k m.
        * Heights: the top-face centre of row k is ``layer_height * levels[k]`` with layers of
          0.15 m and levels ``1, 2, 2, 1`` (repeating ``1, 2, 2, 1`` for more rows): up one
          layer, up a second, level, down one (0.15, 0.30, 0.30, 0.15 m).
        * Tilts: every top face is tilted by ``tilt_deg = 15`` deg, about y (pitch) or about x
          (roll), in alternating directions, in a checkerboard: block (row k, column c; c = 0
          left, 1 right) takes entry ``(k + c) mod 4`` of the cycle pitch +15, roll +15,
          pitch -15, roll -15 [deg]. The face rotation is ``Rz(0) Ry(pitch) Rx(roll)``: pitch > 0
          tilts the normal towards +x (the face slopes down in the walking direction), roll > 0
          tilts it towards -y (the face rises towards +y, the robot's left). Row by row
          (left, right): (pitch +15, roll +15), (roll +15, pitch -15), (pitch -15, roll -15),
          (roll -15, pitch +15).
        * Friction ``mu = 0.4`` on every face (the paper's value), ground included.
        * Drawing: each block is a ``block_size x block_size x block_thickness`` box (0.15 m)
          with its top face on the surface, on an axis-aligned pedestal from the ground to just
          below the face's lowest corner (hidden inside the block). The ground slab (0.1 m thick,
          top at z = 0) extends ``ground_margin`` = 1 m before and after the course and 1 m to
          each side.

        Args:
            n_rows: Number of rows (>= 1).
            block_size: Side of a block's square top face [m].
            tilt_deg: Tilt of every face [deg] (0 gives flat blocks).
            mu: Friction coefficient of every face.
            layer_height: Height of one layer [m].
            levels: Layers under each row (n_rows integers >= 0); default ``1, 2, 2, 1, ...``.
            tilts: Per row ``((left roll, left pitch), (right roll, right pitch))`` [deg];
                overrides the checkerboard (and ``tilt_deg``).
            start_x: x of the first row's near edge [m] (the robot starts around x = 0).
            block_thickness: Drawn thickness of the tilted blocks [m].
            ground_margin: Ground extent beyond the course [m].

        Returns:
            The terrain; footholds: row by row, the left block (left foot) then the right block
            (right foot).
        """
        if int(n_rows) != n_rows or n_rows < 1:
            raise InvalidInputError(f"n_rows = {n_rows}; expected an integer >= 1 (default 4).")
        n_rows = int(n_rows)
        for label, value in (
            ("block_size", block_size),
            ("layer_height", layer_height),
            ("block_thickness", block_thickness),
            ("ground_margin", ground_margin),
        ):
            _positive(f"Terrain.tilted_course {label}", value)
        if not np.isfinite(tilt_deg) or abs(tilt_deg) >= 60:
            raise InvalidInputError(
                f"tilt_deg = {tilt_deg}; expected a finite angle below 60 deg (paper: 15)."
            )
        if levels is None:
            levels = [(1, 2, 2, 1)[k % 4] for k in range(n_rows)]
        levels = list(levels)
        if len(levels) != n_rows or any(int(v) != v or v < 0 for v in levels):
            raise InvalidInputError(
                f"levels = {levels}; expected {n_rows} integers >= 0 (layers under each row)."
            )
        tilt_text = f"tilted {tilt_deg:g} deg (pitch/roll checkerboard)"
        if tilts is not None:
            tilt_text = "custom tilts"
        else:
            cycle = [(0.0, tilt_deg), (tilt_deg, 0.0), (0.0, -tilt_deg), (-tilt_deg, 0.0)]
            tilts = [(cycle[k % 4], cycle[(k + 1) % 4]) for k in range(n_rows)]
        try:
            tilts = np.array(tilts, dtype=float)
        except (TypeError, ValueError) as error:
            raise InvalidInputError(
                f"tilts = {tilts!r}; expected {n_rows} rows of "
                "((left roll, left pitch), (right roll, right pitch)) [deg]."
            ) from error
        if tilts.shape != (n_rows, 2, 2):
            raise InvalidInputError(
                f"tilts has shape {tilts.shape}; expected ({n_rows}, 2, 2): per row "
                "((left roll, left pitch), (right roll, right pitch)) [deg]."
            )
        if not np.all(np.isfinite(tilts)) or np.any(np.abs(tilts) >= 60):
            raise InvalidInputError(
                f"tilts = {tilts.tolist()} deg; expected finite angles below 60 deg."
            )

        end_x = start_x + n_rows * block_size
        ground_length = end_x - start_x + 2 * ground_margin
        ground_center = [0.5 * (start_x + end_x), 0.0, 0.0]
        ground_width = 2 * block_size + 2 * ground_margin
        surfaces = [
            TerrainSurface("ground", ground_center, np.eye(3), [ground_length, ground_width], mu)
        ]
        boxes = [
            TerrainBox(
                np.array(ground_center) - [0, 0, 0.05],
                np.eye(3),
                [ground_length, ground_width, 0.1],
                GROUND_COLOR,
                "ground",
            )
        ]
        footholds = []
        for k in range(n_rows):
            x = start_x + (k + 0.5) * block_size
            z = layer_height * levels[k]
            for column, (side, y) in enumerate((("left", 0.5), ("right", -0.5))):
                roll, pitch = (float(a) for a in tilts[k, column])
                rotation = rpy_to_rotation(np.radians(roll), np.radians(pitch), 0.0)
                name = f"block_{k}_{side}"
                center = np.array([x, y * block_size, z])
                surface = TerrainSurface(name, center, rotation, [block_size, block_size], mu)
                surfaces.append(surface)
                boxes.append(
                    TerrainBox(
                        center - 0.5 * block_thickness * rotation[:, 2],
                        rotation,
                        [block_size, block_size, block_thickness],
                        TILTED_BLOCK_COLOR if (roll or pitch) else BLOCK_COLOR,
                        name,
                    )
                )
                pedestal_top = surface.points[:, 2].min() - 0.02
                if pedestal_top > 0.005:
                    footprint = (
                        block_size * min(np.cos(np.radians(roll)), np.cos(np.radians(pitch))) - 0.01
                    )
                    boxes.append(
                        TerrainBox(
                            [x, y * block_size, 0.5 * pedestal_top],
                            np.eye(3),
                            [footprint, footprint, pedestal_top],
                            PEDESTAL_COLOR,
                            None,
                        )
                    )
                footholds.append(Foothold(name, side))
        description = (
            f"{n_rows} rows x 2 blocks of {block_size:g} x {block_size:g} m, {tilt_text}, "
            f"levels {levels} x {layer_height:g} m, mu = {mu:g}"
        )
        return cls(surfaces, boxes, footholds, "tilted-course", description)

    @classmethod
    def stairs(
        cls,
        rise: float = 0.15,
        run: float = 0.3,
        n_steps: int = 4,
        width: float = 1.0,
        mu: float = 1.0,
        start_x: float | None = None,
        ground_margin: float = 1.0,
    ) -> Terrain:
        """A straight staircase going up along +x from flat ground at z = 0.

        Step k = 1..n_steps is a tread of ``run`` (along x) x ``width`` (along y) [m] at height
        ``k * rise``, spanning x in [start_x + (k-1) run, start_x + k run]; it is drawn as a
        solid box from the ground up. ``start_x`` defaults to ``run / 2``, so the first tread's
        centre is one ``run`` ahead of a robot standing at x = 0. The ground runs from
        x = -``ground_margin`` to the first riser. Footholds: the treads in order, feet
        alternating (each foot passes the other: one footstep per step).

        Args:
            rise: Step height [m] (> 0).
            run: Tread depth [m] (> 0).
            n_steps: Number of steps (>= 1).
            width: Stair width [m].
            mu: Friction coefficient of the treads and the ground.
            start_x: x of the first riser [m].
            ground_margin: Ground extent behind x = 0 [m].
        """
        for label, value in (
            ("rise", rise),
            ("run", run),
            ("width", width),
            ("ground_margin", ground_margin),
        ):
            _positive(f"Terrain.stairs {label}", value)
        if int(n_steps) != n_steps or n_steps < 1:
            raise InvalidInputError(
                f"Terrain.stairs n_steps = {n_steps}; expected an integer >= 1."
            )
        n_steps = int(n_steps)
        start_x = 0.5 * run if start_x is None else float(start_x)
        if not np.isfinite(start_x):
            raise InvalidInputError(f"Terrain.stairs start_x = {start_x}; expected a finite x [m].")
        # the ground runs from x = -ground_margin to the first riser
        x0, x1 = -ground_margin, start_x
        if x1 - x0 <= 0:
            raise InvalidInputError(
                f"Terrain.stairs start_x = {start_x} m is behind the ground start "
                f"-{ground_margin} m; expected start_x > -ground_margin."
            )
        ground_center = [0.5 * (x0 + x1), 0.0, 0.0]
        surfaces = [TerrainSurface("ground", ground_center, np.eye(3), [x1 - x0, width], mu)]
        boxes = [
            TerrainBox(
                np.array(ground_center) - [0, 0, 0.05],
                np.eye(3),
                [x1 - x0, width, 0.1],
                GROUND_COLOR,
                "ground",
            )
        ]
        footholds = []
        for k in range(1, n_steps + 1):
            x = start_x + (k - 0.5) * run
            z = k * rise
            name = f"step_{k}"
            surfaces.append(TerrainSurface(name, [x, 0.0, z], np.eye(3), [run, width], mu))
            boxes.append(
                TerrainBox([x, 0.0, 0.5 * z], np.eye(3), [run, width, z], STAIR_COLOR, name)
            )
            footholds.append(Foothold(name, None))
        description = (
            f"{n_steps} steps, rise {rise:g} m, run {run:g} m, width {width:g} m, mu = {mu:g}"
        )
        return cls(surfaces, boxes, footholds, "stairs", description)


def _positive(name: str, value) -> None:
    try:
        ok = np.isfinite(float(value)) and float(value) > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidInputError(f"{name} = {value!r}; expected a finite number > 0 [m].")
