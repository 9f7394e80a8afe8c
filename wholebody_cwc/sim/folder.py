"""Simulate a walk's output folder (what ``wholebody-cwc simulate DIR`` runs).

``plan.json`` + ``motion.npz`` (+ ``terrain.json``) in, ``sim.npz`` + ``sim.json`` out.

``terrain.json`` (written by ``wholebody-cwc walk``) holds the terrain's boxes with their μ
(:class:`~.model.GroundBox`); a folder without it is simulated on a flat floor at z = 0, which
is only accepted when every foothold of the plan lies on that floor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..exceptions import InvalidInputError, SimulationError
from .model import GroundBox

#: Files a walk's folder must hold to be simulated, and the terrain file.
INPUT_FILES = ("plan.json", "motion.npz")
TERRAIN_FILE = "terrain.json"
TERRAIN_FORMAT = "wholebody_cwc.terrain_boxes"


def terrain_json(boxes: list[GroundBox]) -> str:
    """The text of ``terrain.json`` for ``boxes``."""
    from ..fileio import dumps_json

    return dumps_json({"format": TERRAIN_FORMAT, "version": 1,
                       "boxes": [box.to_dict() for box in boxes]}) + "\n"


def load_terrain_json(path) -> list[GroundBox]:
    """Read ``terrain.json``.

    Raises:
        InvalidInputError: unreadable or malformed (the message names the fix).
    """
    from ..fileio import loads_json

    path = Path(path)
    try:
        data = loads_json(path.read_text())
    except (OSError, ValueError) as error:
        raise InvalidInputError(
            f"{path}: cannot read the terrain boxes ({error}); run `wholebody-cwc walk` again."
        ) from error
    if not isinstance(data, dict) or data.get("format") != TERRAIN_FORMAT:
        raise InvalidInputError(
            f"{path}: format = {data.get('format') if isinstance(data, dict) else data!r}; "
            f"expected {TERRAIN_FORMAT!r} (written by `wholebody-cwc walk`)."
        )
    try:
        return [GroundBox.from_dict(box) for box in data["boxes"]]
    except (KeyError, TypeError, InvalidInputError) as error:
        raise InvalidInputError(f"{path}: bad terrain box ({error}).") from error


def _check_flat(plan, folder: Path) -> None:
    for index, phase in enumerate(plan.phases):
        for contact in phase["contacts"]:
            points = np.asarray(contact["points"], float)
            normal = np.asarray(contact["normal"], float)
            if np.abs(points[:, 2]).max() > 1e-6 or abs(normal[2] - 1.0) > 1e-9:
                raise SimulationError(
                    f"{folder} has no {TERRAIN_FILE} and phase {index}'s contact "
                    f"{contact.get('name')!r} is not on the floor z = 0; run `wholebody-cwc "
                    f"walk --out {folder}` again (it writes the terrain)."
                )


def load_walk_folder(folder):
    """``(humanoid, plan, motion, boxes)`` of a walk's output folder.

    Raises:
        SimulationError: not a walk's folder (missing files; the message says what to run).
        PlanFileError, MotionFileError: a corrupt plan or motion file.
        InvalidInputError: the plan, the motion and the robot do not match.
    """
    from ..planning.plan import CentroidalPlan
    from ..robot.humanoid import Humanoid
    from ..wholebody.motion import WholeBodyMotion

    folder = Path(folder)
    if not folder.is_dir():
        raise SimulationError(
            f"{folder} is not a folder; give the output folder of `wholebody-cwc walk` "
            "(--out, default out/walk)."
        )
    missing = [name for name in INPUT_FILES if not (folder / name).is_file()]
    if missing:
        raise SimulationError(
            f"{folder} has no {', '.join(missing)}; it is not a walk's output folder: run "
            f"`wholebody-cwc walk --out {folder}` first."
        )
    plan = CentroidalPlan.load(folder / "plan.json")
    motion = WholeBodyMotion.load_npz(folder / "motion.npz")
    humanoid = Humanoid.from_name(motion.robot)
    motion.check_robot(humanoid)
    if (folder / TERRAIN_FILE).is_file():
        boxes = load_terrain_json(folder / TERRAIN_FILE)
    else:
        _check_flat(plan, folder)
        boxes = None
    return humanoid, plan, motion, boxes


def add_to_manifest(folder, names: list[str]) -> None:
    """Record files written after a walk in the folder's ``manifest.json`` (if it has one).

    The manifest is rewritten atomically with the files' sizes and SHA-256; entries of the
    same names are replaced.
    """
    from ..fileio import MANIFEST_NAME, atomic_write, dumps_json, read_manifest, sha256_of

    folder = Path(folder)
    manifest = read_manifest(folder)
    if manifest is None:
        return
    files = [entry for entry in manifest.get("files", []) if entry.get("path") not in names]
    for name in names:
        path = folder / name
        files.append({"path": name, "bytes": path.stat().st_size, "sha256": sha256_of(path)})
    manifest["files"] = files
    atomic_write(folder / MANIFEST_NAME, dumps_json(manifest) + "\n")


def simulate_folder(folder, settings=None, progress: bool = True):
    """Simulate the walk in ``folder`` and write ``sim.npz`` and ``sim.json`` there.

    Args:
        folder: A ``wholebody-cwc walk`` output folder.
        settings: :class:`~.simulation.SimulationSettings` (None: defaults).
        progress: Progress bars (dynamics and simulation).

    Returns:
        The :class:`~.simulation.SimulationResult`.
    """
    from ..fileio import check_output_file
    from .simulation import simulate

    folder = Path(folder)
    humanoid, plan, motion, boxes = load_walk_folder(folder)
    for name in ("sim.npz", "sim.json"):
        check_output_file(folder / name, "simulation file", "DIR")
    result = simulate(humanoid, plan, motion, boxes, settings=settings, progress=progress)
    result.save(folder / "sim.npz", folder / "sim.json")
    add_to_manifest(folder, ["sim.npz", "sim.json"])
    return result
