"""Whole-body motions (joint trajectories) and their Pinocchio consistency report.

A :class:`WholeBodyMotion` is a sampled trajectory of the full configuration ``q`` (free-flyer root
first, quaternion ``x y z w``, then the joint angles, Pinocchio layout) and velocity ``v``. It is
what :func:`wholebody_cwc.wholebody.tracker.track_plan` produces from a centroidal plan.

:meth:`WholeBodyMotion.consistency_report` judges a motion against the plan it should realize,
recomputing everything with Pinocchio from ``q`` and ``v`` alone (no solver internals): CoM versus
``r(t)``, centroidal angular momentum versus ``k_G(t)``, stance soles versus their footholds,
joint limits, and the swing-foot clearance.

The foot schedule (footholds and swing intervals of each foot) is recovered from the plan's
phases by :func:`foot_schedule`; the tracker uses the same function.

Units: lengths [m], times [s], angles [rad] (reported angles [deg] where named so), angular
momentum [kg m^2/s].
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError, MotionFileError
from .consistency import ConsistencyReport
from .foot_schedule import FEET, foot_schedule

#: Tolerance above which a joint is counted as beyond its position limit [rad].
JOINT_LIMIT_TOLERANCE = 1e-6
#: Tolerance on relative velocity-limit excess (|v| / limit - 1) counted as a violation.
VELOCITY_LIMIT_TOLERANCE = 1e-6
#: Keys of the NPZ file written by :meth:`WholeBodyMotion.save_npz`.
NPZ_KEYS = ("t", "q", "v", "joint_names", "robot")
#: Default robot name of a :class:`~wholebody_cwc.CwcPlanner` that was given none.
_ANONYMOUS_PLAN_ROBOTS = ("", "robot")


# --------------------------------------------------------------------------- motion
def _finite_array(name: str, value, ndim: int) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidInputError(f"{name} is not numeric ({error}).") from error
    if array.ndim != ndim:
        raise InvalidInputError(f"{name} has shape {array.shape}; expected {ndim} dimensions.")
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0].tolist()
        raise InvalidInputError(f"{name} contains NaN or infinite values (first at index {bad}).")
    return array


@dataclass(eq=False)
class WholeBodyMotion:
    """A sampled whole-body trajectory of a floating-base robot.

    Attributes:
        t: Sample times [s] (M,), strictly increasing.
        q: Configurations (M, nq), Pinocchio layout: root position [m], root quaternion
            ``x y z w``, then one angle [rad] per joint of ``joint_names``.
        v: Velocities (M, nv): root linear [m/s] and angular [rad/s] velocity in the root frame
            (Pinocchio's free-flyer convention), then joint rates [rad/s].
        joint_names: Names of the actuated joints, in ``q[7:]`` order.
        robot: Robot name (``Humanoid.name``).
        info: Producer metadata (tracking settings and timings); not written to files.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    joint_names: list
    robot: str
    info: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        """Validate shapes, finiteness, time order and unit quaternions."""
        self.t = _finite_array("WholeBodyMotion.t", self.t, 1)
        self.q = _finite_array("WholeBodyMotion.q", self.q, 2)
        self.v = _finite_array("WholeBodyMotion.v", self.v, 2)
        self.joint_names = [str(name) for name in self.joint_names]
        self.robot = str(self.robot)
        m, n = len(self.t), len(self.joint_names)
        if m < 1:
            raise InvalidInputError("WholeBodyMotion.t is empty; expected at least one sample.")
        if np.any(np.diff(self.t) <= 0):
            raise InvalidInputError("WholeBodyMotion.t must be strictly increasing [s].")
        if self.q.shape != (m, 7 + n):
            raise InvalidInputError(
                f"WholeBodyMotion.q has shape {self.q.shape}; expected ({m}, {7 + n}) = "
                f"(samples, 7 free-flyer coordinates + {n} joints)."
            )
        if self.v.shape != (m, 6 + n):
            raise InvalidInputError(
                f"WholeBodyMotion.v has shape {self.v.shape}; expected ({m}, {6 + n}) = "
                f"(samples, 6 free-flyer velocities + {n} joints)."
            )
        norms = np.linalg.norm(self.q[:, 3:7], axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-6):
            k = int(np.argmax(np.abs(norms - 1.0)))
            raise InvalidInputError(
                f"WholeBodyMotion.q[{k}, 3:7] (root quaternion x y z w) has norm {norms[k]:.6f}; "
                "expected unit quaternions."
            )

    # ------------------------------------------------------------------ properties
    @property
    def n_samples(self) -> int:
        """Number of samples M."""
        return len(self.t)

    @property
    def duration(self) -> float:
        """Duration [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def joint_positions(self) -> np.ndarray:
        """Joint angles [rad] (M, n_joints)."""
        return self.q[:, 7:]

    # ------------------------------------------------------------------ files
    def save_npz(self, path: str | Path) -> Path:
        """Write ``t, q, v, joint_names, robot`` to a NumPy ``.npz`` file (float64, exact).

        The file also holds ``provenance``: a JSON string (command, package version, git commit,
        dependency versions, time; see :func:`wholebody_cwc.fileio.provenance`). It is written
        atomically (a temporary file renamed over ``path``).

        Returns:
            The path written.
        """
        from ..fileio import atomic_path, dumps_json, provenance

        path = Path(path)
        with atomic_path(path) as temporary, open(temporary, "wb") as handle:
            np.savez(
                handle,
                t=self.t,
                q=self.q,
                v=self.v,
                joint_names=np.array(self.joint_names, dtype=str),
                robot=np.array(self.robot, dtype=str),
                provenance=np.array(dumps_json(provenance(), indent=None), dtype=str),
            )
        return path

    @classmethod
    def load_npz(cls, path: str | Path) -> WholeBodyMotion:
        """Read a file written by :meth:`save_npz`.

        The content is checked as the constructor checks it (shapes, finite values, increasing
        times, unit quaternions).

        Raises:
            MotionFileError: unreadable or corrupt file (not a zip), missing keys, or
                inconsistent content (the message names the field).
        """
        import zipfile

        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                if not hasattr(data, "files"):
                    raise MotionFileError(
                        f"{path}: a single array, not a .npz motion file; write motions with "
                        "WholeBodyMotion.save_npz."
                    )
                missing = [key for key in NPZ_KEYS if key not in data.files]
                if missing:
                    raise MotionFileError(
                        f"{path}: missing keys {missing}; a whole-body motion file has "
                        f"{list(NPZ_KEYS)}."
                    )
                content = {key: data[key] for key in NPZ_KEYS}
                if "provenance" in data.files:
                    content["provenance"] = str(data["provenance"].item())
        except MotionFileError:
            raise
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as error:
            raise MotionFileError(
                f"{path}: cannot read a .npz motion file ({type(error).__name__}: {error}); "
                "the file is corrupt or not a motion file: write it again with "
                "WholeBodyMotion.save_npz."
            ) from error
        try:
            info = {}
            if "provenance" in content:
                import json

                info["provenance"] = json.loads(content["provenance"])
            return cls(
                t=content["t"],
                q=content["q"],
                v=content["v"],
                joint_names=[str(name) for name in content["joint_names"].tolist()],
                robot=str(content["robot"].item()),
                info=info,
            )
        except (InvalidInputError, ValueError, TypeError) as error:
            raise MotionFileError(f"{path}: {error}") from error

    def csv_header(self) -> list[str]:
        """Column names of :meth:`save_csv`."""
        base = ["base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw"]
        return ["t", *base, *self.joint_names]

    def save_csv(self, path: str | Path) -> Path:
        """Write a CSV: header row, then one row per sample.

        Columns: ``t`` [s], the root pose (``base_x, base_y, base_z`` [m], quaternion
        ``base_qx, base_qy, base_qz, base_qw``), then one column per joint angle [rad], named
        after the joint. Values use ``repr`` precision (round-trip exact).

        Returns:
            The path written.
        """
        from ..fileio import atomic_path

        path = Path(path)
        with atomic_path(path) as temporary, open(temporary, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(self.csv_header())
            for time, q in zip(self.t, self.q, strict=True):
                writer.writerow([repr(float(time)), *(repr(float(x)) for x in q)])
        return path

    # ------------------------------------------------------------------ checks
    def check_robot(self, humanoid) -> None:
        """Check that this motion belongs to ``humanoid`` (name, sizes, joint names).

        Raises:
            InvalidInputError: a mismatch (the message names both sides).
        """
        if self.robot != humanoid.name:
            raise InvalidInputError(
                f"the motion is for robot {self.robot!r} but the humanoid is {humanoid.name!r}."
            )
        if self.q.shape[1] != humanoid.nq or self.v.shape[1] != humanoid.nv:
            raise InvalidInputError(
                f"the motion has nq/nv = {self.q.shape[1]}/{self.v.shape[1]} but "
                f"{humanoid.name!r} has {humanoid.nq}/{humanoid.nv}."
            )
        names = list(humanoid.model.names)[2:]
        if names != self.joint_names:
            pairs = zip(self.joint_names, names, strict=False)
            first = next(((a, b) for a, b in pairs if a != b), None)
            raise InvalidInputError(
                f"the motion's joint names do not match {humanoid.name!r}'s model (first "
                f"difference, motion vs model: {first})."
            )

    def dynamics(self, humanoid, plan, acceleration=None):
        """Momentum, contact wrench, forces, torques and own CWC margin of this motion.

        Pinocchio only (and ProxSuite's dense QP for the force split); see
        :func:`wholebody_cwc.wholebody.dynamics.motion_dynamics`.

        Args:
            humanoid: The :class:`~wholebody_cwc.Humanoid` the motion is for.
            plan: The :class:`~wholebody_cwc.CentroidalPlan` it realizes (its cones, p_w, Q_w).
            acceleration: Generalized accelerations (M, nv); None: finite differences of ``v``.

        Returns:
            A :class:`~wholebody_cwc.wholebody.dynamics.MotionDynamics`.
        """
        from .dynamics import motion_dynamics

        self.check_robot(humanoid)
        check_plan_robot(humanoid, plan)
        return motion_dynamics(self, humanoid, plan, acceleration)

    def self_collisions(self, humanoid, checker=None, stride: int = 1):
        """Self-collisions of this motion on the URDF's collision geometry (Pinocchio + coal).

        Args:
            humanoid: The :class:`~wholebody_cwc.Humanoid` the motion is for.
            checker: A :class:`~wholebody_cwc.wholebody.collision.SelfCollisionChecker` to reuse
                (loading the meshes takes 0.5-2 s); None builds one.
            stride: Check every ``stride``-th sample (1: all).

        Returns:
            A :class:`~wholebody_cwc.wholebody.collision.SelfCollisionReport`.
        """
        from .collision import SelfCollisionChecker

        self.check_robot(humanoid)
        checker = checker or SelfCollisionChecker(humanoid)
        return checker.check_motion(self, stride=stride)

    def consistency_report(self, humanoid, plan) -> ConsistencyReport:
        """Compare this motion with ``plan`` using Pinocchio on ``q`` and ``v`` only.

        Args:
            humanoid: The :class:`~wholebody_cwc.Humanoid` the motion is for.
            plan: The :class:`~wholebody_cwc.CentroidalPlan` it should realize; the motion times
                must lie within the plan's time range.

        Returns:
            The :class:`ConsistencyReport`.

        Raises:
            InvalidInputError: robot mismatch (name, mass, sizes), times outside the plan, or a
                malformed plan.
        """
        self.check_robot(humanoid)
        check_plan_robot(humanoid, plan)
        if self.t[0] < plan.t[0] - 1e-9 or self.t[-1] > plan.t[-1] + 1e-9:
            raise InvalidInputError(
                f"motion times {self.t[0]:.3f}..{self.t[-1]:.3f} s are outside the plan "
                f"[{plan.t[0]:.3f}, {plan.t[-1]:.3f}] s."
            )
        times = np.clip(self.t, plan.t[0], plan.t[-1])
        reference = plan.at(times)
        model = humanoid.model
        data = model.createData()
        m = self.n_samples
        com = np.empty((m, 3))
        k_g = np.empty((m, 3))
        sole_ids = {foot: humanoid.frame_id(humanoid.sole_frame(foot)) for foot in FEET}
        sole_poses = {foot: [] for foot in FEET}
        for j in range(m):
            momentum = pin.computeCentroidalMomentum(model, data, self.q[j], self.v[j])
            k_g[j] = momentum.angular
            com[j] = data.com[0]
            pin.framesForwardKinematics(model, data, self.q[j])
            for foot in FEET:
                sole_poses[foot].append(data.oMf[sole_ids[foot]].copy())
        com_error = np.linalg.norm(com - reference["r"], axis=1)
        momentum_error = np.linalg.norm(k_g - reference["k_G"], axis=1)

        schedule = foot_schedule(plan)
        position_error, angle_error = 0.0, 0.0
        for foot in FEET:
            for j in np.flatnonzero(schedule.in_contact(foot, times)):
                hold = schedule.foothold_at(foot, times[j])
                pose = sole_poses[foot][j]
                position_error = max(
                    position_error, float(np.linalg.norm(pose.translation - hold.position))
                )
                angle = np.linalg.norm(pin.log3(hold.rotation.T @ pose.rotation))
                angle_error = max(angle_error, float(np.degrees(angle)))

        lower = model.lowerPositionLimit[7:]
        upper = model.upperPositionLimit[7:]
        joints = self.q[:, 7:]
        excess = np.maximum(joints - upper, lower - joints)
        velocity_limit = model.velocityLimit[6:]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(velocity_limit > 0, np.abs(self.v[:, 6:]) / velocity_limit, 0.0)

        clearances = []
        local = np.hstack([humanoid.sole_vertices, np.zeros((len(humanoid.sole_vertices), 1))])
        for swing in schedule.swings:
            j = int(np.argmin(np.abs(times - swing.middle)))
            pose = sole_poses[swing.foot][j]
            lowest = float((pose.translation + local @ pose.rotation.T)[:, 2].min())
            clearances.append(lowest - max(swing.lift_off.top, swing.touch_down.top))

        return ConsistencyReport(
            robot=humanoid.name,
            n_samples=m,
            duration=self.duration,
            com_error_max=float(com_error.max()),
            com_error_rms=float(np.sqrt(np.mean(com_error**2))),
            momentum_error_rms=float(np.sqrt(np.mean(momentum_error**2))),
            momentum_error_max=float(momentum_error.max()),
            plan_momentum_rms=float(np.sqrt(np.mean(np.sum(reference["k_G"] ** 2, axis=1)))),
            stance_position_error_max=position_error,
            stance_angle_error_max=angle_error,
            joint_limit_violation_max=float(max(excess.max(initial=0.0), 0.0)),
            joint_limit_violation_count=int(np.count_nonzero(excess > JOINT_LIMIT_TOLERANCE)),
            velocity_limit_ratio_max=float(ratio.max(initial=0.0)),
            velocity_limit_violation_count=int(
                np.count_nonzero(ratio > 1.0 + VELOCITY_LIMIT_TOLERANCE)
            ),
            swing_clearance_min=float(min(clearances)) if clearances else float("nan"),
            swing_clearances=[float(c) for c in clearances],
            com_error=com_error,
            momentum_error=momentum_error,
        )


def check_plan_robot(humanoid, plan) -> None:
    """Check that ``plan`` was made for ``humanoid`` (robot name when recorded, and mass).

    Raises:
        InvalidInputError: the plan names another robot or its mass differs from the model's.
    """
    for key in ("t", "r", "rd", "k_O", "phases", "mass", "robot"):
        if not hasattr(plan, key):
            raise InvalidInputError(
                f"plan has no attribute {key!r}; expected a CentroidalPlan (got "
                f"{type(plan).__name__})."
            )
    if plan.robot not in _ANONYMOUS_PLAN_ROBOTS and plan.robot != humanoid.name:
        raise InvalidInputError(
            f"the plan is for robot {plan.robot!r} but the humanoid is {humanoid.name!r}."
        )
    if not np.isclose(plan.mass, humanoid.mass, rtol=1e-6, atol=0.0):
        raise InvalidInputError(
            f"the plan's mass {plan.mass:.4f} kg differs from {humanoid.name!r}'s "
            f"{humanoid.mass:.4f} kg; plan with the same robot."
        )
    for key in ("r", "rd", "k_O"):
        value = np.asarray(getattr(plan, key))
        if value.shape != (len(plan.t), 3) or not np.all(np.isfinite(value)):
            raise InvalidInputError(
                f"plan.{key} has shape {value.shape} or non-finite values; expected "
                f"({len(plan.t)}, 3) finite values."
            )

