"""A user's course in one file: terrain surfaces, footsteps, friction and timing.

A *course file* is a footsteps file (:mod:`wholebody_cwc.contact.footsteps`, same schema, same
format name and version) with three optional additions, so that ``wholebody-cwc walk
--footsteps FILE`` (or ``run_walk(footsteps=FILE)``) runs the whole pipeline on it:

* ``[terrain]``: the surfaces to stand on (each also drawn as a box), and whether flat ground
  lies at z = 0 around them;
* ``[timing]``: the :class:`~wholebody_cwc.GaitTiming` of the walk (knot spacing and phase
  durations [s]);
* per step, ``single_support`` / ``double_support`` [s] (this step's swing, and the double
  support after it), and ``surface = NAME`` (with optional ``xy``) to put the sole on a face
  instead of giving its pose.

Schema of the additions (TOML; JSON takes the same keys; SI units, angles in radians)::

    [terrain]
    ground = true                        # flat ground at z = 0 (default true)
    ground_mu = 1.0                      # its friction (default: the top-level mu, else 1)
    [[terrain.surfaces]]
    name = "stone_1"                     # unique
    position = [0.6, 0.085, 0.1]         # centre of the face [m]
    rpy = [0.1745, 0.0, 0.0]             # or rotation = 3x3 (rows); default horizontal
    size = [0.3, 0.25]                   # length along the face's x, width along its y [m]
    mu = 0.5                             # default: the top-level mu, else 1
    thickness = 0.1                      # drawn box height [m] (default: down to z = 0)

    [timing]                             # GaitTiming fields, all optional
    dt = 0.025
    initial_double_support = 1.6
    single_support = 0.6
    double_support = 0.3
    final_double_support = 1.6

    [[steps]]
    foot = "left"
    surface = "stone_1"                  # the sole on this face, centred above xy
    xy = [0.6, 0.085]                    # default: the face's centre
    single_support = 0.8                 # this step's single support [s] (default: timing's)
    double_support = 0.4                 # the double support after it (the last: the final one)

With a ``[terrain]`` every sole (the initial ones included) must stand on one of its faces
(:func:`~wholebody_cwc.contact.footsteps.check_sole_on_terrain`); a step with ``surface``
and an explicit ``position`` is an error (give one or the other).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import GeometryError
from .footsteps import (
    FootstepFileError,
    file_vector,
    footsteps_from_dict,
    positive_number,
    read_file,
    rotation_of,
    sole_on_surface,
)
from .schedule import ContactSchedule, Footstep, GaitTiming
from .surface import ContactSurface
from .terrain import BLOCK_COLOR, GROUND_COLOR, Terrain, TerrainBox, TerrainSurface

if TYPE_CHECKING:  # pragma: no cover - annotations only: the robot layer sits above contact
    from ..robot.humanoid import Humanoid

_TERRAIN_KEYS = {"ground", "ground_mu", "surfaces"}
_SURFACE_KEYS = {"name", "position", "rpy", "rotation", "size", "mu", "thickness"}
_STEP_TIMING_KEYS = ("single_support", "double_support")
#: Size of the flat ground face around the course [m].
GROUND_SIZE = 40.0


@dataclass
class Course:
    """A course read from a file: where to step, on what, and when.

    Attributes:
        terrain: The surfaces (None: no terrain given, footholds unchecked).
        initial_left: Left sole at the start.
        initial_right: Right sole at the start.
        footsteps: The footsteps in order.
        timing: The walk's gait timing.
        step_timing: Per footstep ``(single_support, double_support)`` [s]; None where the
            file gives no duration (``timing``'s applies).
        source: The file it was read from.
    """

    terrain: Terrain | None
    initial_left: ContactSurface
    initial_right: ContactSurface
    footsteps: list[Footstep]
    timing: GaitTiming = field(default_factory=GaitTiming)
    step_timing: list[tuple[float | None, float | None]] = field(default_factory=list)
    source: str = "course"

    def schedule(self) -> ContactSchedule:
        """The contact schedule: knots every ~``timing.dt``, each step with its own durations."""
        return ContactSchedule.from_footsteps(
            self.initial_left, self.initial_right, self.footsteps, self.timing,
            durations=self.step_timing,
        )

def _terrain(data, default_mu: float | None, source: str) -> Terrain:
    label = f"{source}: terrain"
    if not isinstance(data, dict):
        raise FootstepFileError(f"{label} = {data!r}; expected a table with 'surfaces'.")
    unknown = set(data) - _TERRAIN_KEYS
    if unknown:
        raise FootstepFileError(
            f"{label}: unknown key(s) {sorted(unknown)}; expected some of {sorted(_TERRAIN_KEYS)}."
        )
    surfaces, boxes = [], []
    ground = data.get("ground", True)
    if not isinstance(ground, bool):
        raise FootstepFileError(f"{label} ground = {ground!r}; expected true or false.")
    mu_default = 1.0 if default_mu is None else default_mu
    entries = data.get("surfaces", [])
    if not isinstance(entries, list) or (not entries and not ground):
        raise FootstepFileError(
            f"{label} surfaces = {entries!r}; expected a list of surfaces ([[terrain.surfaces]] "
            "tables), or ground = true."
        )
    for k, entry in enumerate(entries):
        where = f"{label}.surfaces[{k}]"
        if not isinstance(entry, dict):
            raise FootstepFileError(f"{where} = {entry!r}; expected a table/object.")
        unknown = set(entry) - _SURFACE_KEYS
        if unknown:
            raise FootstepFileError(
                f"{where}: unknown key(s) {sorted(unknown)}; expected some of "
                f"{sorted(_SURFACE_KEYS)}."
            )
        for key in ("name", "position", "size"):
            if key not in entry:
                raise FootstepFileError(f"{where}: missing {key!r}.")
        name = str(entry["name"])
        position = file_vector(entry["position"], (3,), f"{where} position [m]")
        size = file_vector(entry["size"], (2,), f"{where} size [m]")
        if np.any(size <= 0):
            raise FootstepFileError(
                f"{where} size = {size.tolist()} m; expected length, width > 0."
            )
        rotation = rotation_of(entry, where)
        mu = positive_number(entry.get("mu", mu_default), f"{where} mu")
        try:
            surface = TerrainSurface(name, position, rotation, size, mu)
        except (GeometryError, ValueError) as error:
            raise FootstepFileError(f"{where}: {error}") from error
        thickness = (  # default: down to the ground under the face's centre
            positive_number(entry["thickness"], f"{where} thickness [m]")
            if "thickness" in entry
            else max(0.02, float(position[2]))
        )
        center = position - 0.5 * thickness * rotation[:, 2]
        boxes.append(TerrainBox(center, rotation, [*size, thickness], BLOCK_COLOR, name))
        surfaces.append(surface)
    if ground:
        ground_mu = positive_number(data.get("ground_mu", mu_default), f"{label} ground_mu")
        surfaces.insert(0, TerrainSurface("ground", [0.0, 0.0, 0.0], np.eye(3),
                                          [GROUND_SIZE, GROUND_SIZE], ground_mu))
        boxes.insert(0, TerrainBox([0.0, 0.0, -0.05], np.eye(3),
                                   [GROUND_SIZE, GROUND_SIZE, 0.1], GROUND_COLOR, "ground"))
    try:
        return Terrain(surfaces, boxes, (), Path(source).stem,
                       f"{len(entries)} surface(s){' on flat ground' if ground else ''}")
    except ValueError as error:
        raise FootstepFileError(f"{label}: {error}") from error


def _timing(data, source: str) -> GaitTiming:
    names = [f.name for f in fields(GaitTiming)]
    if not isinstance(data, dict) or set(data) - set(names):
        extra = set(data) - set(names) if isinstance(data, dict) else data
        raise FootstepFileError(
            f"{source}: timing: unexpected {sorted(extra) if isinstance(extra, set) else extra!r};"
            f" expected some of {names} [s]."
        )
    values = {
        key: positive_number(value, f"{source}: timing.{key} [s]") for key, value in data.items()
    }
    try:
        return GaitTiming(**values)
    except ValueError as error:
        raise FootstepFileError(f"{source}: timing: {error}") from error


def course_from_dict(
    data: dict,
    robot: Humanoid,
    *,
    source: str = "course",
    plane_tolerance: float = 0.01,
    angle_tolerance_deg: float = 2.0,
) -> Course:
    """Like :func:`load_course` for an already parsed dictionary (``source`` names it)."""
    if not isinstance(data, dict):
        raise FootstepFileError(f"{source}: expected a table/object at the top level.")
    data = dict(data)
    default_mu = None
    if "mu" in data:
        default_mu = positive_number(data["mu"], f"{source}: mu")
    terrain = _terrain(data.pop("terrain"), default_mu, source) if "terrain" in data else None
    timing = _timing(data.pop("timing"), source) if "timing" in data else GaitTiming()
    steps = data.get("steps")
    step_timing = []
    if isinstance(steps, list):
        cleaned = []
        for k, entry in enumerate(steps):
            if not isinstance(entry, dict):
                cleaned.append(entry)
                continue
            entry = dict(entry)
            label = f"{source}: steps[{k}]"
            durations = tuple(
                positive_number(entry.pop(key), f"{label} {key} [s]") if key in entry else None
                for key in _STEP_TIMING_KEYS
            )
            step_timing.append(durations)
            if "surface" in entry:
                entry = _on_surface(entry, terrain, robot, label)
            elif "xy" in entry:
                raise FootstepFileError(f"{label}: 'xy' needs 'surface' (the face to stand on).")
            cleaned.append(entry)
        data["steps"] = cleaned
    left, right, footsteps = footsteps_from_dict(
        data, robot, terrain, source=source, plane_tolerance=plane_tolerance,
        angle_tolerance_deg=angle_tolerance_deg,
    )
    return Course(terrain, left, right, footsteps, timing, step_timing, source)


def _on_surface(entry: dict, terrain: Terrain | None, robot: Humanoid, label: str) -> dict:
    if terrain is None:
        raise FootstepFileError(
            f"{label}: surface = {entry['surface']!r} but the file has no [terrain]; add the "
            "surfaces or give the sole's position."
        )
    for key in ("position", "rpy", "rotation"):
        if key in entry:
            raise FootstepFileError(
                f"{label}: give either 'surface' (the sole is put on the face) or {key!r}, "
                "not both."
            )
    name = str(entry.pop("surface"))
    try:
        surface = terrain.surface(name)
    except ValueError as error:
        raise FootstepFileError(f"{label}: {error}") from error
    xy = (
        file_vector(entry.pop("xy"), (2,), f"{label} xy [m]") if "xy" in entry
        else surface.position[:2]
    )
    try:
        contact = sole_on_surface(surface, robot.sole_vertices, xy[0], xy[1],
                                  str(entry.get("name", f"{entry.get('foot', 'the')} sole")))
    except GeometryError as error:
        raise FootstepFileError(f"{label}: {error}") from error
    if np.linalg.norm(contact.center[:2] - xy) > 1e-6:
        raise FootstepFileError(
            f"{label}: a sole centred at xy = {np.round(xy, 4).tolist()} m overhangs surface "
            f"{name!r} (the nearest centre on it is {np.round(contact.center[:2], 4).tolist()} m);"
            " move xy onto the face."
        )
    entry["position"] = contact.position.tolist()
    entry["rotation"] = contact.rotation.tolist()
    entry.setdefault("mu", surface.mu)
    return entry


def load_course(
    path: str | Path,
    robot: Humanoid,
    *,
    plane_tolerance: float = 0.01,
    angle_tolerance_deg: float = 2.0,
) -> Course:
    """Read a course file (TOML or JSON by extension; schema in the module docstring).

    Raises:
        FootstepFileError: unreadable file, bad syntax, an unknown key, a bad value (the message
            names the file, the entry, the value and the fix), or a sole off its face.
    """
    path = Path(path)
    data = read_file(path, "course")
    return course_from_dict(data, robot, source=str(path), plane_tolerance=plane_tolerance,
                            angle_tolerance_deg=angle_tolerance_deg)


def save_course(path: str | Path, course: Course) -> Path:
    """Write ``course`` as a course file (TOML or JSON by extension); returns the path.

    Soles are written with their exact ``position`` and ``rotation`` (not ``surface``), the
    terrain's surfaces (not the ground, which ``ground = true`` recreates) with their rotation
    and drawn thickness, the timing and every step's durations; :func:`load_course` reads it
    back to the same schedule.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise FootstepFileError(f"{path}: use a .toml or .json extension.")

    def sole(contact: ContactSurface, foot: str | None, k: int | None) -> dict:
        out = {} if foot is None else {"foot": foot}
        out.update({"name": contact.name, "position": contact.position.tolist(),
                    "rotation": contact.rotation.tolist(), "mu": float(contact.mu)})
        if k is not None and k < len(course.step_timing):
            for key, value in zip(_STEP_TIMING_KEYS, course.step_timing[k], strict=True):
                if value is not None:
                    out[key] = float(value)
        return out

    data = {
        "format": "wholebody_cwc.footsteps",
        "version": 1,
        "timing": {f.name: float(getattr(course.timing, f.name)) for f in fields(GaitTiming)},
        "initial": {"left": sole(course.initial_left, None, None),
                    "right": sole(course.initial_right, None, None)},
        "steps": [sole(step.surface, step.foot, k) for k, step in enumerate(course.footsteps)],
    }
    if course.terrain is not None:
        names = {s.name for s in course.terrain.surfaces}
        surfaces = []
        for surface in course.terrain.surfaces:
            if surface.name == "ground" and np.allclose(surface.rotation, np.eye(3)) and np.isclose(
                surface.position[2], 0.0
            ):
                continue
            box = course.terrain.box_of(surface.name)
            entry = {"name": surface.name, "position": surface.position.tolist(),
                     "rotation": surface.rotation.tolist(), "size": surface.size.tolist(),
                     "mu": float(surface.mu)}
            if box is not None:
                entry["thickness"] = float(box.size[2])
            surfaces.append(entry)
        data["terrain"] = {"ground": "ground" in names, "surfaces": surfaces}
        if "ground" in names:
            data["terrain"]["ground_mu"] = float(course.terrain.surface("ground").mu)
    text = _toml(data) if suffix == ".toml" else json.dumps(data, indent=1) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _toml(data: dict) -> str:
    """The course dictionary as TOML (scalars, arrays, tables and arrays of tables only)."""

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    def pairs(d: dict) -> list[str]:
        return [f"{key} = {value(v)}" for key, v in d.items() if not isinstance(v, (dict, list))
                or (isinstance(v, list) and not (v and isinstance(v[0], dict)))]

    lines = [f"format = {value(data['format'])}", f"version = {data['version']}", ""]
    lines += ["[timing]", *pairs(data["timing"]), ""]
    if "terrain" in data:
        lines += ["[terrain]", *pairs(data["terrain"]), ""]
        for surface in data["terrain"]["surfaces"]:
            lines += ["[[terrain.surfaces]]", *pairs(surface), ""]
    for foot, contact in data["initial"].items():
        lines += [f"[initial.{foot}]", *pairs(contact), ""]
    for step in data["steps"]:
        lines += ["[[steps]]", *pairs(step), ""]
    return "\n".join(lines)
