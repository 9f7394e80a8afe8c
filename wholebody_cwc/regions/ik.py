"""PlaCo inverse kinematics used to explore and check CoM regions.

The PlaCo robot of a :class:`~wholebody_cwc.Humanoid` (geometry stripped), a CoM-only IK with one
sole fixed and only the stance leg free, and a whole-body IK with the stance soles fixed. Lengths
[m], angles [rad] (``_deg`` in degrees).
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import RobotFileError
from ..robot.humanoid import FEET, Humanoid

#: Tolerance beyond a joint position limit still counted as within it [rad].
JOINT_LIMIT_TOLERANCE = 1e-6


# ====================================================================== PlaCo wrapper
def _import_placo():
    try:
        import placo
    except ImportError as error:  # pragma: no cover - placo is a dependency
        raise RobotFileError(
            "PlaCo is needed to derive CoM regions; install it with `pip install placo==0.10.2`."
        ) from error
    return placo


class PlacoRobot:
    """PlaCo robot of a :class:`Humanoid` (geometry stripped from the URDF: loads in ms).

    PlaCo's RobotWrapper reads the URDF itself, so sole frames the description *adds* to the
    Pinocchio model (G1) are expressed as their parent link frame times the frame offset.
    """

    def __init__(self, humanoid: Humanoid):
        placo = _import_placo()
        self.humanoid = humanoid
        text = Path(humanoid.description.urdf_path).read_text()
        text = re.sub(r"<visual\b.*?</visual>", "", text, flags=re.S)
        text = re.sub(r"<collision\b.*?</collision>", "", text, flags=re.S)
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "robot.urdf"
            path.write_text(text)
            self.robot = placo.RobotWrapper(str(path), placo.Flags.ignore_collisions)
        model = humanoid.model
        if list(self.robot.model.names) != list(model.names) or self.robot.model.nq != model.nq:
            raise RobotFileError(
                f"PlaCo and Pinocchio load {humanoid.description.urdf_path} with different "
                "joints; cannot derive CoM regions."
            )
        self.root_body = next(
            frame.name
            for frame in model.frames
            if frame.parentJoint == 1 and frame.type == pin.FrameType.BODY
        )
        link_frames = set(self.robot.frame_names())
        self.sole_link: dict[str, tuple[str, pin.SE3]] = {}
        for foot in FEET:
            frame = model.frames[humanoid.frame_id(humanoid.sole_frame(foot))]
            offset = pin.SE3.Identity()  # link <- sole
            while frame.name not in link_frames:
                parent = model.frames[frame.parentFrame]
                offset = parent.placement.inverse() * frame.placement * offset
                frame = parent
            self.sole_link[foot] = (frame.name, offset)
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()

    def link_target(self, foot: str, sole_pose: pin.SE3) -> np.ndarray:
        """4x4 world pose of the sole's URDF link when the sole is at ``sole_pose``."""
        _, offset = self.sole_link[foot]
        return (sole_pose * offset.inverse()).homogeneous

    def set_q(self, q: np.ndarray) -> None:
        """Set the configuration (Pinocchio layout) and update the kinematics."""
        self.robot.state.q = np.array(q, float)
        self.robot.update_kinematics()

    @property
    def q(self) -> np.ndarray:
        """Current configuration (a copy)."""
        return self.robot.state.q.copy()

    def com(self) -> np.ndarray:
        """CoM in world [m] (3,)."""
        return np.array(self.robot.com_world())

    def within_limits(self, q: np.ndarray) -> bool:
        """Whether every joint of ``q`` is within its position limits (to 1e-6 rad)."""
        q = np.asarray(q)[7:]
        return bool(
            np.all(q >= self.lower[7:] - JOINT_LIMIT_TOLERANCE)
            and np.all(q <= self.upper[7:] + JOINT_LIMIT_TOLERANCE)
        )


class ComIk:
    """IK toward CoM targets with PlaCo; tasks and masks are configured by the caller."""

    def __init__(self, placo_robot: PlacoRobot):
        placo = _import_placo()
        self.pr = placo_robot
        self.solver = placo.KinematicsSolver(placo_robot.robot)
        self.solver.enable_joint_limits(True)
        self.solver.dt = 0.01
        self.com_task = self.solver.add_com_task(np.zeros(3))
        self.com_task.configure("com", "soft", 1.0)
        self.n_solves = 0

    def iterate(
        self,
        target: np.ndarray,
        iterations: int,
        tolerance: float,
        step_tolerance: float | None = None,
    ) -> float:
        """Up to ``iterations`` solves toward ``target``; returns the CoM error [m].

        Stops once the CoM error is below ``tolerance`` [m] and, if ``step_tolerance`` is given,
        the last step is below it (the hard tasks have settled). Returns inf if the QP failed.
        """
        placo = _import_placo()
        self.com_task.target_world = np.asarray(target, float)
        error = np.inf
        for _ in range(iterations):
            try:
                dq = self.solver.solve(True)
            except (RuntimeError, placo.QPError):
                self.pr.robot.update_kinematics()
                return np.inf
            self.pr.robot.update_kinematics()
            self.n_solves += 1
            error = float(np.linalg.norm(self.pr.com() - target))
            if error < tolerance and (
                step_tolerance is None or float(np.linalg.norm(dq)) < step_tolerance
            ):
                break
        return error

    def reach(
        self,
        start_q: np.ndarray,
        target: np.ndarray,
        step: float = 0.01,
        iterations_per_step: int = 4,
        final_iterations: int = 60,
        tolerance: float = 1e-4,
        step_tolerance: float | None = None,
    ) -> tuple[float, np.ndarray]:
        """Continuation from ``start_q`` to a CoM ``target``: ``(final CoM error [m], q)``.

        The CoM target moves from the CoM at ``start_q`` to ``target`` in steps of ``step`` [m]
        (a few solves each), then up to ``final_iterations`` solves converge.
        """
        self.pr.set_q(start_q)
        start = self.pr.com()
        target = np.asarray(target, float)
        n = max(1, int(np.ceil(np.linalg.norm(target - start) / step)))
        for k in range(1, n):
            self.iterate(start + (k / n) * (target - start), iterations_per_step, 0.0)
        error = self.iterate(target, final_iterations, tolerance, step_tolerance)
        return error, self.pr.q


def chain_joints(model: pin.Model, frame_id: int) -> list[str]:
    """Names of the 1-DoF joints between the root and a frame."""
    names = []
    joint = model.frames[frame_id].parentJoint
    while joint > 1:
        names.append(model.names[joint])
        joint = model.parents[joint]
    return names[::-1]




class WholeBodyIk:
    """Whole-body IK: stance soles fixed (hard), every joint free, CoM soft, posture regularized."""

    def __init__(
        self, humanoid: Humanoid, placo_robot: PlacoRobot, phase, pelvis_reference: str = "stance"
    ):
        self.humanoid = humanoid
        self.pr = placo_robot
        self.ik = ComIk(placo_robot)
        solver = self.ik.solver
        # start: the nominal posture placed on the (mean) stance sole pose
        poses = [pin.SE3(c.rotation, c.position) for c in phase.contacts]
        nominal = [humanoid.sole_pose(humanoid.q_nominal, f) for f in phase.feet]
        if len(poses) == 1:
            shift = poses[0] * nominal[0].inverse()
        else:
            mean_pose = pin.SE3.Interpolate(poses[0], poses[1], 0.5)
            mean_nominal = pin.SE3.Interpolate(nominal[0], nominal[1], 0.5)
            shift = mean_pose * mean_nominal.inverse()
        q = humanoid.q_nominal.copy()
        self.pr.set_q(q)
        nominal_pelvis = self.pr.robot.get_T_world_frame(self.pr.root_body)[:3, :3].copy()
        q[:7] = pin.SE3ToXYZQUAT(shift * pin.XYZQUATToSE3(q[:7]))
        self.pr.set_q(q)
        self.sole_tasks = []
        for foot, pose in zip(phase.feet, poses, strict=True):
            link, _ = self.pr.sole_link[foot]
            task = solver.add_frame_task(link, self.pr.link_target(foot, pose))
            task.configure(f"{foot}_sole", "soft", 100.0, 100.0)
            self.sole_tasks.append((f"{foot}_sole", task, link, self.pr.link_target(foot, pose)))
        # weak pull of the pelvis toward its nominal orientation relative to the (mean) stance
        # sole, as in the per-foot regions ("stance"), or toward upright in world ("upright")
        if pelvis_reference == "stance":
            reference = shift.rotation @ nominal_pelvis
        else:
            yaw = float(np.arctan2(shift.rotation[1, 0], shift.rotation[0, 0]))
            reference = pin.utils.rpyToMatrix(0.0, 0.0, yaw) @ nominal_pelvis
        solver.add_orientation_task(self.pr.root_body, reference).configure("pelvis", "soft", 1e-3)
        posture = solver.add_joints_task()
        posture.set_joints(
            {
                name: float(humanoid.q_nominal[humanoid.model.joints[j].idx_q])
                for j, name in enumerate(humanoid.model.names)
                if j > 1
            }
        )
        posture.configure("posture", "soft", 1e-7)
        solver.add_regularization_task(1e-6)
        self.ik.com_task.configure("com", "soft", 1.0)
        self.ik.iterate(self.pr.com(), 200, 0.0)  # bring the soles onto the footholds
        for name, task, _, _ in self.sole_tasks:
            task.configure(name, "hard", 1.0, 1.0)
        self.home = self.pr.q

    def sole_error(self) -> float:
        """Largest sole position [m] / orientation [rad] error at the current configuration."""
        errors = [0.0]
        for _, _, link, target in self.sole_tasks:
            current = pin.SE3(self.pr.robot.get_T_world_frame(link))
            errors.append(float(np.max(np.abs(pin.log6(pin.SE3(target).inverse() * current)))))
        return max(errors)


def pelvis_tilt_deg(placo_robot: PlacoRobot) -> float:
    """Tilt of the pelvis from upright [deg]."""
    rotation = placo_robot.robot.get_T_world_frame(placo_robot.root_body)[:3, :3]
    return float(np.degrees(np.arccos(np.clip(rotation[2, 2], -1.0, 1.0))))


