"""Registry of humanoid descriptions: one TOML file per robot in the ``robots/`` folder.

A description names the URDF inside example-robot-data, the nominal posture, the sole frames and
the sole rectangle. Add a robot by writing one such file (see ``robots/talos.toml``), or skip the
registry and call :meth:`wholebody_cwc.Humanoid.from_urdf`.
"""

from __future__ import annotations

import importlib.metadata
import math
import tomllib
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from ..exceptions import RobotFileError, RobotNotFoundError


@cache
def example_robot_data_share() -> Path:
    """Share folder of example-robot-data (``.../cmeel.prefix/share``), for ``package_dirs``.

    example-robot-data 6.x ships data only; its location is read from the distribution metadata.

    Raises:
        RobotFileError: example-robot-data is not installed.
    """
    try:
        distribution = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as error:
        raise RobotFileError(
            "example-robot-data is not installed; install it with `pip install example-robot-data`."
        ) from error
    for file in distribution.files or ():
        if str(file).endswith("share/example-robot-data/package.xml"):
            return Path(distribution.locate_file(file)).parent.parent
    raise RobotFileError("example-robot-data is installed but its package.xml was not found.")


def robots_directory() -> Path:
    """Folder holding the robot TOML files (installed copy first, then the source checkout)."""
    here = Path(__file__).resolve().parent.parent  # the wholebody_cwc package folder
    for candidate in (here / "robots", here.parent / "robots"):
        if candidate.is_dir():
            return candidate
    raise RobotFileError(f"no robots/ folder next to {here}; reinstall wholebody_cwc.")


@dataclass(frozen=True)
class AddedFrame:
    """A frame to add to the Pinocchio model (e.g. a sole frame the URDF lacks).

    Attributes:
        name: New frame name.
        parent: Existing frame (a link) it is attached to.
        translation: Position in the parent frame [m].
    """

    name: str
    parent: str
    translation: tuple[float, float, float]


@dataclass(frozen=True)
class RobotDescription:
    """Everything needed to load a humanoid and its contacts.

    Attributes:
        name: Registry key (``"talos"``).
        title: Human-readable name.
        urdf_path: Absolute URDF path.
        srdf_path: Absolute SRDF path, or None.
        package_dirs: Folders to resolve ``package://`` URIs.
        reference_posture: SRDF reference configuration name, or None.
        joint_posture: Joint angles [rad] of the nominal posture (others 0), used without SRDF.
        walking_posture: Joint angles [rad] that replace the nominal posture's in the
            whole-body tracker's posture targets (``[posture.walking]``: upper-body joints, e.g.
            the arms held off the thighs); :attr:`Humanoid.q_walking`.
        left_sole_frame: Frame of the left sole (contact plane, x forward, z up).
        right_sole_frame: Frame of the right sole.
        sole_length: Sole rectangle size along the sole x axis [m].
        sole_width: Sole rectangle size along the sole y axis [m].
        sole_center: Rectangle centre in the sole frame [m].
        added_frames: Frames added to the model at load time.
        source: File the description was read from, or None.
    """

    name: str
    title: str
    urdf_path: Path
    srdf_path: Path | None
    package_dirs: tuple[Path, ...]
    reference_posture: str | None
    joint_posture: dict[str, float] = field(default_factory=dict)
    walking_posture: dict[str, float] = field(default_factory=dict)
    left_sole_frame: str = "left_sole"
    right_sole_frame: str = "right_sole"
    sole_length: float = 0.2
    sole_width: float = 0.1
    sole_center: tuple[float, float] = (0.0, 0.0)
    added_frames: tuple[AddedFrame, ...] = ()
    source: Path | None = None

    def __post_init__(self) -> None:
        """Check the soles: positive finite sizes, two different frames."""
        where = f"robot {self.name!r}" + (f" ({self.source})" if self.source else "")
        for label in ("sole_length", "sole_width"):
            value = getattr(self, label)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value > 0
            ):
                raise RobotFileError(
                    f"{where}: {label} = {value!r} m; expected a finite size > 0 [m] (e.g. "
                    "0.2 x 0.1 m for an adult-size humanoid)."
                )
        if self.left_sole_frame == self.right_sole_frame:
            raise RobotFileError(
                f"{where}: left and right soles are the same frame {self.left_sole_frame!r}; "
                "give each foot its own sole frame."
            )


def robot_names() -> list[str]:
    """Names of the robots in the registry, sorted."""
    return sorted(path.stem for path in robots_directory().glob("*.toml"))


def load_robot_description(name: str) -> RobotDescription:
    """Read ``robots/<name>.toml``.

    Raises:
        RobotNotFoundError: unknown name (the message lists the known ones).
        RobotFileError: malformed file or missing URDF/SRDF.
    """
    path = robots_directory() / f"{name}.toml"
    if not path.is_file():
        raise RobotNotFoundError(
            f"unknown robot {name!r}; known robots: {', '.join(robot_names())}. "
            f"Add one by writing {robots_directory()}/{name}.toml or use Humanoid.from_urdf()."
        )
    return parse_robot_file(path)


def parse_robot_file(path: Path) -> RobotDescription:
    """Parse and validate one robot TOML file (format: see ``robots/talos.toml``)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise RobotFileError(f"{path}: not valid TOML ({error}).") from error

    def require(table: dict, key: str, kind, where: str):
        if key not in table:
            raise RobotFileError(f"{path}: missing key {where}{key!r}.")
        value = table[key]
        if not isinstance(value, kind) or isinstance(value, bool):
            raise RobotFileError(
                f"{path}: {where}{key} = {value!r} has type {type(value).__name__}; expected "
                f"{getattr(kind, '__name__', kind)}."
            )
        return value

    share = example_robot_data_share()
    data_root = share / "example-robot-data"
    urdf_path = data_root / require(data, "urdf", str, "")
    if not urdf_path.is_file():
        raise RobotFileError(f"{path}: URDF {urdf_path} does not exist.")
    srdf_path = None
    if "srdf" in data:
        srdf_path = data_root / require(data, "srdf", str, "")
        if not srdf_path.is_file():
            raise RobotFileError(f"{path}: SRDF {srdf_path} does not exist.")
    posture = data.get("posture", {})
    reference = posture.get("reference")
    joints = posture.get("joints", {})
    if reference is None and not joints:
        raise RobotFileError(
            f"{path}: [posture] needs `reference` (SRDF) or a [posture.joints] table."
        )
    if reference is not None and srdf_path is None:
        raise RobotFileError(f"{path}: posture.reference = {reference!r} needs an `srdf` file.")
    walking = posture.get("walking", {})
    if not isinstance(walking, dict):
        raise RobotFileError(
            f"{path}: posture.walking = {walking!r}; expected a table of joint = angle [rad]."
        )
    for table, items in (("joints", joints), ("walking", walking)):
        for joint, angle in items.items():
            if not isinstance(angle, (int, float)) or isinstance(angle, bool):
                raise RobotFileError(
                    f"{path}: posture.{table}.{joint} = {angle!r}; expected radians."
                )
    soles = require(data, "soles", dict, "")
    length = float(require(soles, "length", (int, float), "soles."))
    width = float(require(soles, "width", (int, float), "soles."))
    if length <= 0 or width <= 0:
        raise RobotFileError(f"{path}: sole length {length} and width {width} must be > 0 [m].")
    center = soles.get("center", [0.0, 0.0])
    if not (isinstance(center, list) and len(center) == 2):
        raise RobotFileError(f"{path}: soles.center = {center!r}; expected [x, y] in metres.")
    added = []
    for frame_name, spec in soles.get("add_frames", {}).items():
        translation = spec.get("translation")
        if "parent" not in spec or not (isinstance(translation, list) and len(translation) == 3):
            raise RobotFileError(
                f'{path}: soles.add_frames.{frame_name} needs parent = "link" and '
                "translation = [x, y, z] [m]."
            )
        added.append(AddedFrame(frame_name, spec["parent"], tuple(float(v) for v in translation)))
    return RobotDescription(
        name=require(data, "name", str, ""),
        title=data.get("title", data["name"]),
        urdf_path=urdf_path,
        srdf_path=srdf_path,
        package_dirs=(share,),
        reference_posture=reference,
        joint_posture={k: float(v) for k, v in joints.items()},
        walking_posture={k: float(v) for k, v in walking.items()},
        left_sole_frame=require(soles, "left_frame", str, "soles."),
        right_sole_frame=require(soles, "right_frame", str, "soles."),
        sole_length=length,
        sole_width=width,
        sole_center=(float(center[0]), float(center[1])),
        added_frames=tuple(added),
        source=path,
    )
