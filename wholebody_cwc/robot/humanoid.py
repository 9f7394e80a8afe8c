"""Humanoid model from its URDF with Pinocchio: mass, sole frames, CoM and centroidal momentum."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..contact.surface import ContactSurface
from ..exceptions import FrameNotFoundError, InvalidInputError, RobotFileError
from .description import AddedFrame, RobotDescription, load_robot_description

#: Foot names used throughout the package.
FEET = ("left", "right")


class Humanoid:
    """A floating-base humanoid (Pinocchio model, free-flyer root, quaternion ``x y z w``).

    Only the kinematic/inertial model is loaded (milliseconds); meshes are loaded on demand by
    :meth:`load_geometry` for visualization.

    Attributes:
        description: The robot description it was built from.
        model: The Pinocchio model (with any added sole frames).
        data: A Pinocchio data object for ``model``.
        mass: Total mass m [kg].
        q_nominal: Nominal configuration (nq,) with both soles flat on z = 0, centred on the origin.
        q_walking: ``q_nominal`` with the description's ``[posture.walking]`` angles: the
            whole-body tracker's posture targets (the arms off the thighs; the soles unmoved).
    """

    def __init__(self, description: RobotDescription):
        """Load the model of ``description`` (see :meth:`from_name` and :meth:`from_urdf`)."""
        self.description = description
        try:
            self.model = pin.buildModelFromUrdf(
                str(description.urdf_path), pin.JointModelFreeFlyer()
            )
        except Exception as error:  # pinocchio raises ValueError/RuntimeError on bad URDFs
            raise RobotFileError(
                f"Pinocchio cannot read URDF {description.urdf_path}: {error}"
            ) from error
        for frame in description.added_frames:
            self._add_frame(frame)
        for foot in FEET:
            self.frame_id(self.sole_frame(foot))
        self.data = self.model.createData()
        self.mass = float(pin.computeTotalMass(self.model))
        self.q_nominal = self._nominal_configuration()
        self.q_walking = self._walking_configuration()

    # ----------------------------------------------------------------- constructors
    @classmethod
    def from_name(cls, name: str) -> Humanoid:
        """Load a robot of the registry (``"talos"``, ``"g1"``; see ``robots/``)."""
        return cls(load_robot_description(name))

    @classmethod
    def from_urdf(
        cls,
        urdf_path: str | Path,
        left_sole_frame: str,
        right_sole_frame: str,
        sole_length: float,
        sole_width: float,
        *,
        sole_center: tuple[float, float] = (0.0, 0.0),
        package_dirs: tuple[str | Path, ...] = (),
        srdf_path: str | Path | None = None,
        reference_posture: str | None = None,
        joint_posture: dict[str, float] | None = None,
        added_frames: tuple[AddedFrame, ...] = (),
        name: str | None = None,
    ) -> Humanoid:
        """Load any humanoid from its URDF, without a registry file.

        Args:
            urdf_path: URDF file.
            left_sole_frame: Left sole frame (on the contact plane, z up, x forward).
            right_sole_frame: Right sole frame.
            sole_length: Sole rectangle size along the sole x axis [m].
            sole_width: Sole rectangle size along the sole y axis [m].
            sole_center: Rectangle centre in the sole frame [m].
            package_dirs: Folders resolving ``package://`` URIs (for meshes).
            srdf_path: SRDF with reference configurations, optional.
            reference_posture: Name of the SRDF reference configuration to use as nominal.
            joint_posture: Joint angles [rad] of the nominal posture when there is no SRDF.
            added_frames: Frames to add to the model (e.g. sole frames the URDF lacks).
            name: Robot name (defaults to the URDF stem).
        """
        urdf_path = Path(urdf_path)
        if not urdf_path.is_file():
            raise RobotFileError(f"URDF {urdf_path} does not exist.")
        if reference_posture is not None and srdf_path is None:
            raise InvalidInputError(f"reference_posture={reference_posture!r} needs srdf_path.")
        description = RobotDescription(
            name=name or urdf_path.stem,
            title=name or urdf_path.stem,
            urdf_path=urdf_path,
            srdf_path=Path(srdf_path) if srdf_path else None,
            package_dirs=tuple(Path(p) for p in package_dirs),
            reference_posture=reference_posture,
            joint_posture=dict(joint_posture or {}),
            left_sole_frame=left_sole_frame,
            right_sole_frame=right_sole_frame,
            sole_length=float(sole_length),
            sole_width=float(sole_width),
            sole_center=tuple(sole_center),
            added_frames=tuple(added_frames),
        )
        if not (sole_length > 0 and sole_width > 0):
            raise InvalidInputError(
                f"sole size {sole_length} x {sole_width} m; expected positive length and width."
            )
        return cls(description)

    # ----------------------------------------------------------------- properties
    @property
    def name(self) -> str:
        """Robot name."""
        return self.description.name

    @property
    def nq(self) -> int:
        """Configuration size (7 for the free flyer + joints)."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Velocity size (6 + joints)."""
        return self.model.nv

    @property
    def frame_names(self) -> list[str]:
        """All frame names of the model."""
        return [frame.name for frame in self.model.frames]

    def sole_frame(self, foot: str) -> str:
        """Sole frame name of ``foot`` (``"left"`` or ``"right"``)."""
        if foot not in FEET:
            raise InvalidInputError(f"foot = {foot!r}; expected one of {FEET}.")
        return (
            self.description.left_sole_frame
            if foot == "left"
            else self.description.right_sole_frame
        )

    def frame_id(self, frame: str) -> int:
        """Pinocchio id of ``frame``.

        Raises:
            FrameNotFoundError: the frame does not exist (the message lists the frames).
        """
        if not self.model.existFrame(frame):
            raise FrameNotFoundError(
                f"frame {frame!r} is not in the model of {self.name!r}; frames: "
                f"{', '.join(self.frame_names)}."
            )
        return self.model.getFrameId(frame)

    @property
    def sole_vertices(self) -> np.ndarray:
        """Sole rectangle corners in the sole frame [m], (4, 2), counter-clockwise."""
        d = self.description
        hx, hy = 0.5 * d.sole_length, 0.5 * d.sole_width
        cx, cy = d.sole_center
        return np.array(
            [[cx + hx, cy + hy], [cx - hx, cy + hy], [cx - hx, cy - hy], [cx + hx, cy - hy]]
        )

    # ----------------------------------------------------------------- kinematics
    def _check_q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,) or not np.all(np.isfinite(q)):
            raise InvalidInputError(
                f"q has shape {q.shape} (finite: {bool(np.all(np.isfinite(q)))}); expected "
                f"({self.nq},) finite values for {self.name!r}."
            )
        return q

    def sole_pose(self, q, foot: str) -> pin.SE3:
        """World pose of the sole frame of ``foot`` at configuration ``q`` (positions [m])."""
        q = self._check_q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame_id(self.sole_frame(foot))].copy()

    def sole_corners(self, q, foot: str) -> np.ndarray:
        """World positions of the sole rectangle corners [m], (4, 3)."""
        pose = self.sole_pose(q, foot)
        local = np.hstack([self.sole_vertices, np.zeros((4, 1))])
        return pose.translation + local @ pose.rotation.T

    def sole_contact(self, q, foot: str, mu: float) -> ContactSurface:
        """The sole of ``foot`` at ``q`` as a :class:`ContactSurface` with friction ``mu``."""
        pose = self.sole_pose(q, foot)
        return ContactSurface(
            f"{foot}_sole", pose.translation, pose.rotation, self.sole_vertices, mu
        )

    def com(self, q) -> np.ndarray:
        """Centre of mass r in world [m], (3,)."""
        return pin.centerOfMass(self.model, self.data, self._check_q(q)).copy()

    def centroidal_momentum(self, q, v) -> np.ndarray:
        """Centroidal momentum ``(m ṙ, k_G)`` at (q, v), world-aligned axes, (6,).

        Linear momentum [kg m/s] first, then the angular momentum about the CoM [kg m^2/s]
        (``pinocchio.computeCentroidalMomentum``).
        """
        q = self._check_q(q)
        v = np.asarray(v, dtype=float)
        if v.shape != (self.nv,) or not np.all(np.isfinite(v)):
            raise InvalidInputError(f"v has shape {v.shape}; expected ({self.nv},) finite values.")
        return np.array(pin.computeCentroidalMomentum(self.model, self.data, q, v).vector)

    def angular_momentum_about_origin(self, q, v) -> np.ndarray:
        """Angular momentum about the world origin ``k_O = k_G + m r × ṙ`` [kg m^2/s] (eq. 12)."""
        h = self.centroidal_momentum(q, v)
        return h[3:] + np.cross(self.data.com[0], h[:3])

    @property
    def nominal_com(self) -> np.ndarray:
        """CoM at the nominal configuration [m] (soles on z = 0)."""
        return self.com(self.q_nominal)

    def nominal_com_over(self, left: ContactSurface, right: ContactSurface) -> np.ndarray:
        """The nominal CoM moved with the stance: over the middle of ``left`` and ``right`` [m].

        The nominal CoM's offset from the middle of the nominal soles' centres is kept.
        """
        q = self.q_nominal
        middle = 0.5 * (
            self.sole_contact(q, "left", 1.0).center + self.sole_contact(q, "right", 1.0).center
        )
        return self.nominal_com + 0.5 * (left.center + right.center) - middle

    @property
    def nominal_com_height(self) -> float:
        """CoM height above the soles at the nominal configuration [m]."""
        return float(self.nominal_com[2])

    def summary(self) -> str:
        """Multi-line human-readable summary (mass, sizes, soles, nominal CoM)."""
        d = self.description
        com = self.nominal_com
        lines = [
            f"{d.title} ({self.name})",
            f"  URDF            {d.urdf_path}",
            f"  mass            {self.mass:.3f} kg",
            f"  nq / nv         {self.nq} / {self.nv}",
            f"  soles           {d.left_sole_frame}, {d.right_sole_frame}: "
            f"{d.sole_length:.4f} x {d.sole_width:.4f} m",
            f"  nominal CoM     [{com[0]:+.4f}, {com[1]:+.4f}, {com[2]:+.4f}] m",
        ]
        for foot in FEET:
            p = self.sole_pose(self.q_nominal, foot).translation
            lines.append(f"  {foot:5s} sole      [{p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f}] m")
        return "\n".join(lines)

    # ----------------------------------------------------------------- geometry
    def load_geometry(self, kind: str = "visual") -> pin.GeometryModel:
        """Load the visual or collision geometry (meshes; slow, for visualization only).

        Args:
            kind: ``"visual"`` or ``"collision"``.
        """
        kinds = {"visual": pin.GeometryType.VISUAL, "collision": pin.GeometryType.COLLISION}
        if kind not in kinds:
            raise InvalidInputError(f"kind = {kind!r}; expected one of {tuple(kinds)}.")
        return pin.buildGeomFromUrdf(
            self.model,
            str(self.description.urdf_path),
            kinds[kind],
            package_dirs=[str(p) for p in self.description.package_dirs],
        )

    def with_sole(self, length: float, width: float, center=(0.0, 0.0)) -> Humanoid:
        """A copy of this humanoid with another sole rectangle [m]."""
        return Humanoid(
            replace(
                self.description, sole_length=length, sole_width=width, sole_center=tuple(center)
            )
        )

    # ----------------------------------------------------------------- internals
    def _add_frame(self, frame: AddedFrame) -> None:
        parent_id = self.frame_id(frame.parent)
        parent = self.model.frames[parent_id]
        placement = parent.placement * pin.SE3(np.eye(3), np.array(frame.translation))
        self.model.addFrame(
            pin.Frame(frame.name, parent.parentJoint, parent_id, placement, pin.FrameType.OP_FRAME)
        )

    def _nominal_configuration(self) -> np.ndarray:
        d = self.description
        if d.reference_posture is not None:
            pin.loadReferenceConfigurations(self.model, str(d.srdf_path), False)
            keys = [k.key() for k in self.model.referenceConfigurations]
            if d.reference_posture not in keys:
                raise RobotFileError(
                    f"reference posture {d.reference_posture!r} is not in {d.srdf_path}; "
                    f"available: {', '.join(keys)}."
                )
            q = np.array(self.model.referenceConfigurations[d.reference_posture], dtype=float)
        else:
            q = pin.neutral(self.model)
            for joint, angle in d.joint_posture.items():
                if not self.model.existJointName(joint):
                    raise RobotFileError(
                        f"posture joint {joint!r} is not in {self.name!r}; joints: "
                        f"{', '.join(self.model.names[1:])}."
                    )
                q[self.model.joints[self.model.getJointId(joint)].idx_q] = angle
        # Level the soles (rotate the root by the inverse mean sole rotation), then put their
        # midpoint on the origin at z = 0.
        q[3:7] = [0.0, 0.0, 0.0, 1.0]
        q[:3] = 0.0
        pin.framesForwardKinematics(self.model, self.data, q)
        rotation = self.data.oMf[self.frame_id(d.left_sole_frame)].rotation
        q[3:7] = pin.Quaternion(rotation.T).coeffs()
        pin.framesForwardKinematics(self.model, self.data, q)
        corners = np.vstack([self._corners_no_fk(foot) for foot in FEET])
        middle = np.array([corners[:, 0].mean(), corners[:, 1].mean(), corners[:, 2].mean()])
        q[:3] = -middle
        return q

    def _walking_configuration(self) -> np.ndarray:
        """``q_nominal`` with the description's ``walking_posture`` angles (soles unmoved)."""
        q = self.q_nominal.copy()
        walking = self.description.walking_posture
        if not walking:
            return q
        for joint, angle in walking.items():
            if not self.model.existJointName(joint):
                raise RobotFileError(
                    f"posture.walking joint {joint!r} is not in {self.name!r}; joints: "
                    f"{', '.join(self.model.names[1:])}."
                )
            index = self.model.joints[self.model.getJointId(joint)].idx_q
            low, high = self.model.lowerPositionLimit[index], self.model.upperPositionLimit[index]
            if not low <= angle <= high:
                raise RobotFileError(
                    f"posture.walking.{joint} = {angle} rad is outside its limits "
                    f"[{low:.3f}, {high:.3f}] rad."
                )
            q[index] = angle
        for foot in FEET:
            moved = self.sole_pose(q, foot).translation - self.sole_pose(
                self.q_nominal, foot).translation
            if np.linalg.norm(moved) > 1e-9:
                raise RobotFileError(
                    f"posture.walking moves the {foot} sole by {np.linalg.norm(moved):.3g} m; "
                    "it may only set joints that do not carry a sole (arms, torso, head)."
                )
        return q

    def _corners_no_fk(self, foot: str) -> np.ndarray:
        pose = self.data.oMf[self.frame_id(self.sole_frame(foot))]
        local = np.hstack([self.sole_vertices, np.zeros((4, 1))])
        return pose.translation + local @ pose.rotation.T


def sole_rectangle_from_collision(humanoid: Humanoid, foot: str, plane_tolerance: float = 0.005):
    """Derive a sole rectangle from the foot collision geometry.

    Collects, in the sole frame, the collision-mesh vertices and the bottom points of collision
    spheres attached to the sole's parent joint, keeps those within ``plane_tolerance`` [m] of the
    lowest one, and returns their axis-aligned bounding box.

    Returns:
        (length, width, center, plane_height): sizes [m], rectangle centre (2,) [m] and the height
        of the lowest point above the sole frame [m].
    """
    import coal

    geometry = humanoid.load_geometry("collision")
    model = humanoid.model
    sole_id = humanoid.frame_id(humanoid.sole_frame(foot))
    joint = model.frames[sole_id].parentJoint
    joint_to_sole = model.frames[sole_id].placement.inverse()  # sole <- joint
    points = []
    for obj in geometry.geometryObjects:
        if obj.parentJoint != joint:
            continue
        placement = joint_to_sole * obj.placement
        shape = obj.geometry
        if isinstance(shape, coal.Sphere):
            bottom = placement.translation - np.array([0.0, 0.0, shape.radius])
            points.append(bottom[None, :])
        elif hasattr(shape, "num_vertices"):
            vertices = np.array([shape.vertices(i) for i in range(shape.num_vertices)])
            points.append(vertices @ placement.rotation.T + placement.translation)
    if not points:
        raise RobotFileError(
            f"no collision geometry found on the {foot} foot of {humanoid.name!r}."
        )
    cloud = np.vstack(points)
    bottom = cloud[cloud[:, 2] <= cloud[:, 2].min() + plane_tolerance]
    low, high = bottom[:, :2].min(axis=0), bottom[:, :2].max(axis=0)
    return (
        float(high[0] - low[0]),
        float(high[1] - low[1]),
        0.5 * (low + high),
        float(cloud[:, 2].min()),
    )
