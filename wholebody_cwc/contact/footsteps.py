"""Footsteps for a terrain: laid out along a course, or read from a TOML/JSON file.

The paper takes its footsteps from a footstep planner (Sec. IV-B, ref. [8]); here a straight
course is laid out from the terrain's footholds (:func:`footsteps_for_terrain`) or read from a
file (:func:`load_footsteps`, schema below and in ``docs/terrain.md``).

A footstep is a :class:`~wholebody_cwc.contact.schedule.Footstep` whose surface is a
:class:`~wholebody_cwc.contact.surface.ContactSurface` with the robot's sole polygon: the sole
frame lies on the terrain face (its origin in the face's plane) with the face's rotation, and the
face's friction coefficient.

Footsteps file schema (TOML or JSON, chosen by the extension ``.toml`` / ``.json``; SI units,
angles in radians)::

    format = "wholebody_cwc.footsteps"   # optional; if present must be this
    version = 1                          # optional; if present must be 1
    mu = 0.4                             # optional default friction for every sole

    [initial.left]                       # optional initial stance (default: the robot's
    position = [0.0054, 0.085, 0.0]      # nominal soles); same keys as a step, minus foot
    [initial.right]
    position = [0.0054, -0.085, 0.0]

    [[steps]]                            # in order
    foot = "left"                        # "left" or "right"
    position = [0.4054, 0.085, 0.15]     # sole-frame origin in world [m]
    rpy = [0.0, 0.2618, 0.0]             # roll, pitch, yaw [rad], R = Rz(yaw) Ry(pitch) Rx(roll)
    # rotation = [[...], [...], [...]]   # or the 3x3 sole-to-world rotation (rows); not both
    mu = 0.4                             # optional
    name = "left_on_block_0"             # optional

Neither ``rpy`` nor ``rotation``: a horizontal sole (identity). Friction of a sole: its own
``mu``, else the file's ``mu``, else (with a terrain) the face it stands on; else an error.
With a terrain, every sole must stand on a face: its centre and corners over one surface (the
one :meth:`Terrain.surface_at` finds), every corner within ``plane_tolerance`` of that face's
plane and its normal within ``angle_tolerance_deg`` of the face normal.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import GeometryError, InvalidInputError
from ..geometry.spatial import rpy_to_rotation
from ..validation import finite_array
from .schedule import FEET, Footstep
from .surface import ContactSurface
from .terrain import Terrain, TerrainSurface

if TYPE_CHECKING:  # pragma: no cover - annotations only: the robot layer sits above contact
    from ..robot.humanoid import Humanoid

FOOTSTEPS_FORMAT = "wholebody_cwc.footsteps"
FOOTSTEPS_VERSION = 1
_STEP_KEYS = {"foot", "position", "rpy", "rotation", "mu", "name"}
_TOP_KEYS = {"format", "version", "mu", "initial", "steps", "description"}


class FootstepFileError(InvalidInputError):
    """A footsteps file is unreadable, malformed, or puts a sole where there is no terrain."""


# --------------------------------------------------------------------------- placement
def sole_on_surface(
    surface: TerrainSurface,
    sole_vertices: np.ndarray,
    x: float,
    y: float,
    name: str,
    edge_margin: float = 0.0,
) -> ContactSurface:
    """The sole polygon placed on ``surface``, its centre above (x, y) (clamped inside the face).

    The sole frame gets the face's rotation; its origin lies in the face's plane, shifted so that
    the polygon's vertex centroid is the point of the face vertically below/above (x, y), moved
    inside the face (at least ``edge_margin`` [m] from its edges) if the polygon would overhang.
    The point (x, y) itself must lie on the face: a sole is never moved onto it from elsewhere.

    Args:
        surface: The terrain face.
        sole_vertices: Sole polygon in the sole frame [m] (M, 2).
        x: Desired sole-centre x [m].
        y: Desired sole-centre y [m].
        name: Name of the returned contact.
        edge_margin: Minimum distance from the polygon to the face edges [m].

    Returns:
        The :class:`ContactSurface` (friction: the face's mu).

    Raises:
        GeometryError: the sole does not fit on the face, or (x, y) is off the face.
    """
    vertices = np.asarray(sole_vertices, float)
    rotation = surface.rotation
    offset = np.array([x, y], float) - surface.position[:2]
    uv = np.linalg.solve(rotation[:2, :2], offset)
    centre = vertices.mean(axis=0)
    low = vertices.min(axis=0) - centre
    high = vertices.max(axis=0) - centre
    half = 0.5 * surface.size
    lower = -half - low + edge_margin
    upper = half - high - edge_margin
    if np.any(lower > upper + 1e-12):
        raise GeometryError(
            f"the sole ({np.ptp(vertices[:, 0]):.3f} x {np.ptp(vertices[:, 1]):.3f} m) does not "
            f"fit on surface {surface.name!r} ({surface.size[0]:.3f} x {surface.size[1]:.3f} m) "
            f"with an edge margin of {edge_margin} m; use larger blocks or a smaller margin."
        )
    outside = np.abs(uv) - half
    if np.any(outside > 1e-9):
        raise GeometryError(
            f"{name}: the requested sole centre ({x:.3f}, {y:.3f}) m is "
            f"{float(np.max(outside)):.3f} m outside surface {surface.name!r} (centred at "
            f"{np.round(surface.position, 3).tolist()} m, size "
            f"{np.round(surface.size, 3).tolist()} m); a sole is never moved onto a surface "
            "silently: request a point on the surface."
        )
    uv = np.clip(uv, lower, upper)
    position = surface.position + rotation[:, :2] @ (uv - centre)
    return ContactSurface(name, position, rotation, vertices, surface.mu)


def _nominal_centres(robot: Humanoid) -> dict[str, np.ndarray]:
    q = robot.q_nominal
    return {foot: robot.sole_contact(q, foot, 1.0).center for foot in FEET}


def _other(foot: str) -> str:
    return "right" if foot == "left" else "left"


def check_sole_on_terrain(
    contact: ContactSurface,
    terrain: Terrain,
    label: str,
    plane_tolerance: float = 0.01,
    angle_tolerance_deg: float = 2.0,
    error: type[Exception] = GeometryError,
) -> TerrainSurface:
    """Check that the sole ``contact`` stands on one face of ``terrain``; return that face.

    Raises:
        ``error`` (GeometryError by default): nothing under the sole centre, a corner over
        another face or over nothing, a corner off the face's plane by more than
        ``plane_tolerance`` [m], or the sole tilted more than ``angle_tolerance_deg`` from the
        face normal. The message says where and how to fix it.
    """
    centre = contact.center
    surface = terrain.surface_at(centre[0], centre[1])
    where = f"{label} (sole centre {np.round(centre, 4).tolist()} m)"
    if surface is None:
        nearest = min(
            terrain.surfaces,
            key=lambda s: np.linalg.norm(
                np.clip(s.local_coordinates(centre)[:2], -0.5 * s.size, 0.5 * s.size)
                - s.local_coordinates(centre)[:2]
            ),
        )
        raise error(
            f"{where} steps onto nothing: no terrain surface under (x, y) = "
            f"({centre[0]:.3f}, {centre[1]:.3f}) m. The nearest surface is {nearest.name!r} "
            f"centred at {np.round(nearest.position, 3).tolist()} m, size "
            f"{np.round(nearest.size, 3).tolist()} m; move the step onto a surface."
        )
    for k, corner in enumerate(contact.points):
        under = terrain.surface_at(corner[0], corner[1])
        if under is not surface:
            what = "nothing" if under is None else f"surface {under.name!r}"
            raise error(
                f"{where}: sole corner {k} at ({corner[0]:.3f}, {corner[1]:.3f}) m is over "
                f"{what}, not over {surface.name!r} under the sole centre: the sole overhangs "
                f"the face's edge. Move the step inside {surface.name!r} (centre "
                f"{np.round(surface.position, 3).tolist()} m, size "
                f"{np.round(surface.size, 3).tolist()} m)."
            )
    distance = (contact.points - surface.position) @ surface.normal
    worst = int(np.argmax(np.abs(distance)))
    if abs(distance[worst]) > plane_tolerance:
        expected = float(surface.height_at(centre[0], centre[1]))
        raise error(
            f"{where} is not on the plane of surface {surface.name!r}: sole corner {worst} is "
            f"{distance[worst]:+.4f} m {'above' if distance[worst] > 0 else 'below'} it "
            f"(tolerance {plane_tolerance} m); the face is at z = {expected:.4f} m under the "
            f"sole centre and has rpy = {np.round(rotation_to_rpy(surface.rotation), 4).tolist()}"
            " rad. Put the sole on the face (z and orientation)."
        )
    angle = math.degrees(math.acos(float(np.clip(contact.normal @ surface.normal, -1.0, 1.0))))
    if angle > angle_tolerance_deg:
        raise error(
            f"{where} is not on the plane of surface {surface.name!r}: its normal is "
            f"{angle:.1f} deg from the face normal (tolerance {angle_tolerance_deg} deg); use the "
            f"face's orientation, rpy = {np.round(rotation_to_rpy(surface.rotation), 4).tolist()} "
            "rad."
        )
    return surface


def rotation_to_rpy(rotation: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] with ``rotation = Rz(yaw) Ry(pitch) Rx(roll)``.

    The inverse of :func:`wholebody_cwc.geometry.spatial.rpy_to_rotation`, pitch in [-pi/2, pi/2].
    """
    r = np.asarray(rotation, float)
    pitch = -math.asin(float(np.clip(r[2, 0], -1.0, 1.0)))
    if abs(r[2, 0]) < 1.0 - 1e-12:
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: put everything into yaw
        roll = 0.0
        yaw = math.atan2(-r[0, 1], r[1, 1])
    return np.array([roll, pitch, yaw])


# --------------------------------------------------------------------------- course layout
def footsteps_for_terrain(
    terrain: Terrain,
    robot: Humanoid,
    n_steps: int | None = None,
    *,
    first_foot: str = "left",
    step_length: float = 0.2,
    stance_width: float | None = None,
    start_x: float | None = None,
    center_y: float = 0.0,
    edge_margin: float = 0.01,
    close: bool = True,
) -> tuple[ContactSurface, ContactSurface, list[Footstep]]:
    """A straight walk along +x over ``terrain``: initial stance and footsteps.

    * The initial stance: the soles side by side, polygon centres at
      ``(start_x, center_y ± stance_width / 2)``, on the surface under them (the ground).
    * Terrain with footholds (tilted course, stairs): one footstep per foothold, in order
      (``n_steps`` limits how many; None = all). A foothold that names its foot (a block of the
      left or right column) gets that foot; otherwise the feet alternate, starting with
      ``first_foot`` (on stairs, each foot passes the other). The sole's centre goes above the
      face's centre x at the foot's lateral position, moved inside the face if needed.
    * Open terrain without footholds (flat ground): ``n_steps`` footsteps of ``step_length``
      along x, feet alternating, like
      :func:`wholebody_cwc.planning.scenarios.flat_walk_footsteps`, each landing on the surface
      under it.
    * ``close``: if the last footstep leaves the trailing foot behind (another x), one more
      footstep brings it beside the leading foot (on the surface under it).

    Every sole is aligned with its face (frame origin on the face plane, rotation = face
    rotation), uses the robot's sole polygon and the face's mu, and lies entirely over its face.

    Args:
        terrain: The terrain.
        robot: Gives the sole polygon and the nominal stance.
        n_steps: Footholds to use (course) or footsteps (open terrain; required there).
        first_foot: ``"left"`` or ``"right"``.
        step_length: Step length on open terrain [m].
        stance_width: Lateral distance between the sole centres [m]; default: the robot's
            nominal stance (Talos: 0.170 m).
        start_x: x of the initial sole centres [m]; default: the nominal stance's (Talos: 0).
        center_y: y of the walking line [m].
        edge_margin: Minimum distance from a sole to its face's edges [m].
        close: Add the closing step described above.

    Returns:
        ``(initial_left, initial_right, footsteps)``.

    Raises:
        InvalidInputError: bad argument (n_steps, foot, lengths).
        GeometryError: a sole has no surface under it or does not fit on its face.
    """
    if first_foot not in FEET:
        raise InvalidInputError(f"first_foot = {first_foot!r}; expected one of {FEET}.")
    if n_steps is not None and (int(n_steps) != n_steps or n_steps < 1):
        raise InvalidInputError(f"n_steps = {n_steps}; expected an integer >= 1 or None.")
    for label, value in (("step_length", step_length), ("edge_margin", edge_margin)):
        if not np.isfinite(value) or value < 0:
            raise InvalidInputError(f"{label} = {value}; expected a finite number >= 0 [m].")
    vertices = robot.sole_vertices
    nominal = _nominal_centres(robot)
    if stance_width is None:
        stance_width = float(nominal["left"][1] - nominal["right"][1])
    if not np.isfinite(stance_width) or stance_width <= 0:
        raise InvalidInputError(f"stance_width = {stance_width}; expected > 0 [m].")
    if start_x is None:
        start_x = float(0.5 * (nominal["left"][0] + nominal["right"][0]))
    lateral = {"left": center_y + 0.5 * stance_width, "right": center_y - 0.5 * stance_width}

    def place(foot: str, x: float, surface: TerrainSurface | None, name: str) -> ContactSurface:
        y = lateral[foot]
        if surface is None:
            surface = terrain.surface_at(x, y)
            if surface is None:
                raise GeometryError(
                    f"{name}: no terrain surface under ({x:.3f}, {y:.3f}) m on terrain "
                    f"{terrain.name!r}; shorten the walk (n_steps) or extend the terrain."
                )
        contact = sole_on_surface(surface, vertices, x, y, name, edge_margin)
        check_sole_on_terrain(contact, terrain, name, plane_tolerance=1e-6)
        return contact

    where = {foot: place(foot, start_x, None, f"{foot}_sole_0") for foot in FEET}
    initial = dict(where)
    steps: list[Footstep] = []
    if terrain.footholds:
        holds = terrain.footholds
        if n_steps is not None:
            if n_steps > len(holds):
                raise InvalidInputError(
                    f"n_steps = {n_steps}, but terrain {terrain.name!r} has {len(holds)} "
                    f"footholds; use n_steps <= {len(holds)} or None (all)."
                )
            holds = holds[: int(n_steps)]
        foot = first_foot
        for k, hold in enumerate(holds, start=1):
            foot = hold.foot or foot
            surface = terrain.surface(hold.surface)
            contact = place(
                foot, float(surface.position[0]), surface, f"{foot}_sole_{k}_on_{surface.name}"
            )
            steps.append(Footstep(foot, contact))
            where[foot] = contact
            foot = _other(foot)
    else:
        if n_steps is None:
            raise InvalidInputError(
                f"terrain {terrain.name!r} has no footholds (open ground); give n_steps, the "
                "number of footsteps of step_length along x."
            )
        feet = (first_foot, _other(first_foot))
        n = int(n_steps)
        for k in range(1, n + 1):
            foot = feet[(k - 1) % 2]
            x = start_x + (min(k, n - 1) * step_length if n > 1 else 0.0)
            contact = place(foot, x, None, f"{foot}_sole_{k}")
            steps.append(Footstep(foot, contact))
            where[foot] = contact
    if close and steps:
        lead = steps[-1].foot
        trail = _other(lead)
        x_lead = float(where[lead].center[0])
        if abs(float(where[trail].center[0]) - x_lead) > 1e-6:
            k = len(steps) + 1
            contact = place(trail, x_lead, None, f"{trail}_sole_{k}")
            steps.append(Footstep(trail, contact))
    return initial["left"], initial["right"], steps


# --------------------------------------------------------------------------- files
def load_footsteps(
    path: str | Path,
    robot: Humanoid,
    terrain: Terrain | None = None,
    *,
    plane_tolerance: float = 0.01,
    angle_tolerance_deg: float = 2.0,
) -> tuple[ContactSurface, ContactSurface, list[Footstep]]:
    """Read footsteps from a TOML or JSON file (schema in the module docstring).

    Args:
        path: ``.toml`` or ``.json`` file.
        robot: Gives the sole polygon and the default initial stance.
        terrain: If given, every sole (initial ones included) must stand on a face of it.
        plane_tolerance: Max distance of a sole corner from its face's plane [m].
        angle_tolerance_deg: Max angle between a sole's normal and its face's normal [deg].

    Returns:
        ``(initial_left, initial_right, footsteps)``.

    Raises:
        FootstepFileError: unreadable file, unknown extension, bad syntax, unknown key or foot,
            a NaN or a wrong shape, a missing friction coefficient, or (with a terrain) a sole
            onto nothing, overhanging a face, or off its face's plane.
    """
    path = Path(path)
    data = read_file(path, "footsteps")
    return footsteps_from_dict(
        data,
        robot,
        terrain,
        source=str(path),
        plane_tolerance=plane_tolerance,
        angle_tolerance_deg=angle_tolerance_deg,
    )


def footsteps_from_dict(
    data: dict,
    robot: Humanoid,
    terrain: Terrain | None = None,
    *,
    source: str = "footsteps",
    plane_tolerance: float = 0.01,
    angle_tolerance_deg: float = 2.0,
) -> tuple[ContactSurface, ContactSurface, list[Footstep]]:
    """Like :func:`load_footsteps` for an already parsed dictionary (``source`` names it)."""
    if not isinstance(data, dict):
        raise FootstepFileError(f"{source}: expected a table/object at the top level.")
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise FootstepFileError(
            f"{source}: unknown top-level key(s) {sorted(unknown)}; expected some of "
            f"{sorted(_TOP_KEYS)}."
        )
    if "format" in data and data["format"] != FOOTSTEPS_FORMAT:
        raise FootstepFileError(
            f"{source}: format = {data['format']!r}; expected {FOOTSTEPS_FORMAT!r}."
        )
    if "version" in data and data["version"] != FOOTSTEPS_VERSION:
        raise FootstepFileError(
            f"{source}: version = {data['version']!r}; this wholebody_cwc reads version "
            f"{FOOTSTEPS_VERSION}."
        )
    default_mu = None
    if "mu" in data:
        default_mu = _mu(data["mu"], f"{source}: mu")
    steps_data = data.get("steps")
    if not isinstance(steps_data, list) or not steps_data:
        raise FootstepFileError(
            f"{source}: 'steps' = {steps_data!r}; expected a non-empty list of steps, each "
            "{foot, position, rpy or rotation, mu optional} ([[steps]] tables in TOML)."
        )
    vertices = robot.sole_vertices

    def build(entry, label: str, foot: str | None, name: str) -> ContactSurface:
        if not isinstance(entry, dict):
            raise FootstepFileError(f"{label} = {entry!r}; expected a table/object.")
        allowed = _STEP_KEYS if foot is None else _STEP_KEYS - {"foot"}
        unknown = set(entry) - allowed
        if unknown:
            raise FootstepFileError(
                f"{label}: unknown key(s) {sorted(unknown)}; expected some of {sorted(allowed)}."
            )
        if "position" not in entry:
            raise FootstepFileError(f"{label}: missing 'position' = [x, y, z] (sole origin, m).")
        position = file_vector(entry["position"], (3,), f"{label} position [m]")
        rotation = rotation_of(entry, label)
        name = str(entry.get("name", name))
        mu = _mu(entry["mu"], f"{label} mu") if "mu" in entry else default_mu
        contact = ContactSurface(name, position, rotation, vertices, 1.0 if mu is None else mu)
        if terrain is not None:
            surface = check_sole_on_terrain(
                contact, terrain, label, plane_tolerance, angle_tolerance_deg, FootstepFileError
            )
            if mu is None:
                contact = ContactSurface(name, position, rotation, vertices, surface.mu)
        elif mu is None:
            raise FootstepFileError(
                f"{label}: no friction coefficient: give 'mu' for the step, a top-level 'mu', "
                "or a terrain to take it from."
            )
        return contact

    initial_data = data.get("initial", {})
    if not isinstance(initial_data, dict) or set(initial_data) - set(FEET):
        raise FootstepFileError(
            f"{source}: 'initial' = {initial_data!r}; expected a table with optional 'left' and "
            "'right' soles."
        )
    initial = {}
    for foot in FEET:
        label = f"{source}: initial.{foot}"
        if foot in initial_data:
            initial[foot] = build(initial_data[foot], label, foot, f"{foot}_sole_0")
        else:
            nominal = robot.sole_contact(robot.q_nominal, foot, 1.0)
            entry = {"position": nominal.position.tolist(), "rotation": nominal.rotation.tolist()}
            initial[foot] = build(
                entry, f"{label} (the robot's nominal sole)", foot, f"{foot}_sole_0"
            )
    footsteps = []
    for k, entry in enumerate(steps_data):
        label = f"{source}: steps[{k}]"
        if not isinstance(entry, dict):
            raise FootstepFileError(f"{label} = {entry!r}; expected a table/object.")
        foot = entry.get("foot")
        if foot not in FEET:
            raise FootstepFileError(
                f"{label} foot = {foot!r}; expected 'left' or 'right'."
                + ("" if "foot" in entry else " (the key 'foot' is missing)")
            )
        footsteps.append(
            Footstep(foot, build(entry, f"{label} ({foot})", None, f"{foot}_sole_{k + 1}"))
        )
    return initial["left"], initial["right"], footsteps


def save_footsteps(
    path: str | Path,
    initial_left: ContactSurface,
    initial_right: ContactSurface,
    footsteps: Sequence[Footstep],
) -> Path:
    """Write footsteps in the file schema (TOML or JSON by extension); returns the path.

    Orientations are written as ``rotation`` (exact); every sole keeps its ``mu`` and name.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise InvalidInputError(f"{path}: use a .toml or .json extension.")

    def entry(contact: ContactSurface, foot: str | None) -> dict:
        out = {} if foot is None else {"foot": foot}
        out.update(
            {
                "name": contact.name,
                "position": contact.position.tolist(),
                "rotation": contact.rotation.tolist(),
                "mu": float(contact.mu),
            }
        )
        return out

    data = {
        "format": FOOTSTEPS_FORMAT,
        "version": FOOTSTEPS_VERSION,
        "initial": {"left": entry(initial_left, None), "right": entry(initial_right, None)},
        "steps": [entry(step.surface, step.foot) for step in footsteps],
    }
    from ..fileio import atomic_write, dumps_json

    return atomic_write(path, dumps_json(data) if suffix == ".json" else _to_toml(data))


def _to_toml(data: dict) -> str:
    def value(v) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    def table(d: dict) -> list[str]:
        return [f"{key} = {value(v)}" for key, v in d.items()]

    lines = [f"format = {value(data['format'])}", f"version = {data['version']}", ""]
    for foot, contact in data["initial"].items():
        lines += [f"[initial.{foot}]", *table(contact), ""]
    for step in data["steps"]:
        lines += ["[[steps]]", *table(step), ""]
    return "\n".join(lines)


def read_file(path: Path, what: str) -> dict:
    """The parsed TOML (``.toml``) or JSON (``.json``) file of a ``what`` (e.g. ``"course"``).

    Raises:
        FootstepFileError: unknown extension, unreadable file or bad syntax (names the file).
    """
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise FootstepFileError(
            f"{path}: unknown {what} file extension {path.suffix!r}; use .toml or .json."
        )
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise FootstepFileError(f"{path}: cannot read the {what} file ({error}).") from error
    try:
        return tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as error:
        kind = "TOML" if suffix == ".toml" else "JSON"
        raise FootstepFileError(f"{path}: not valid {kind} ({error}).") from error


def rotation_of(entry: dict, label: str) -> np.ndarray:
    """The rotation of a file entry: its ``rpy`` [rad] or ``rotation`` (rows), else identity."""
    if "rpy" in entry and "rotation" in entry:
        raise FootstepFileError(f"{label}: give either 'rpy' or 'rotation', not both.")
    if "rpy" in entry:
        return rpy_to_rotation(*file_vector(entry["rpy"], (3,), f"{label} rpy [rad]"))
    if "rotation" in entry:
        rotation = file_vector(entry["rotation"], (3, 3), f"{label} rotation")
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6) or np.linalg.det(
            rotation
        ) < 0:
            raise FootstepFileError(
                f"{label} rotation = {rotation.tolist()} is not a rotation matrix "
                "(orthonormal rows, det +1); or use rpy = [roll, pitch, yaw] [rad]."
            )
        return rotation
    return np.eye(3)


def file_vector(value, shape: tuple[int, ...], label: str) -> np.ndarray:
    """``value`` as a finite array of ``shape``, or a FootstepFileError naming ``label``."""
    return finite_array(label, value, shape, FootstepFileError)


def positive_number(value, label: str, example: str = "") -> float:
    """``value`` as a finite float > 0, or a FootstepFileError naming ``label`` and the value."""
    try:
        number = float(value)
    except (TypeError, ValueError) as error:
        raise FootstepFileError(f"{label} = {value!r}; expected a number > 0.") from error
    if isinstance(value, bool) or not np.isfinite(number) or number <= 0:
        raise FootstepFileError(f"{label} = {value!r}; expected a finite number > 0{example}.")
    return number


def _mu(value, label: str) -> float:
    return positive_number(value, label, " (e.g. 0.4)")
