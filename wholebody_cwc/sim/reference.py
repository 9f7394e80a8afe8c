"""What the controller tracks: the plan's centroidal trajectory and the motion's whole body.

:class:`WalkReference` samples, once, at the motion's sample times (100 Hz):

* from the **plan** (:meth:`CentroidalPlan.at`): the CoM r, ṙ, r̈ [m, m/s, m/s^2] and the
  centroidal angular momentum ``k_G = k_O - m r × ṙ`` [kg m^2/s] with its rate
  ``k̇_G = k̇_O - m r × r̈`` [N m] (eq. 12 differentiated);
* from the **motion** (Pinocchio forward kinematics of q, v, a with ``a = dv/dt``): the joint
  angles, rates and accelerations (posture), each sole's pose, spatial velocity and classical
  acceleration (world-aligned axes), the torso's orientation, angular velocity and angular
  acceleration;
* from the **motion's dynamics** (:meth:`WholeBodyMotion.dynamics`): the joint torques and the
  point forces at the sole corners (the feed-forward);
* from the plan's phases (:func:`~wholebody_cwc.wholebody.foot_schedule.foot_schedule`): each
  foot's footholds (surface frame, μ) and swings.

:meth:`WalkReference.at` interpolates linearly between samples (rotations along the geodesic).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError
from ..wholebody.foot_schedule import FEET, foot_schedule


def torso_frame(humanoid) -> str:
    """The torso link of ``humanoid``: the deepest body frame named ``*torso*`` (else the root).

    Talos: ``torso_2_link``; G1: ``torso_link``.
    """
    model = humanoid.model
    best, depth = None, -1
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and "torso" in frame.name:
            d = len(model.supports[frame.parentJoint])
            if d > depth:
                best, depth = frame.name, d
    if best is None:
        best = model.frames[model.getFrameId(model.names[1], pin.FrameType.JOINT)].name
    return best


@dataclass
class ReferenceSample:
    """The reference at one time (see :class:`WalkReference`; world axes, SI units)."""

    t: float
    com: np.ndarray
    com_velocity: np.ndarray
    com_acceleration: np.ndarray
    k_g: np.ndarray
    k_g_rate: np.ndarray
    joint_q: np.ndarray
    joint_v: np.ndarray
    joint_a: np.ndarray
    sole_position: np.ndarray  # (2, 3)
    sole_rotation: np.ndarray  # (2, 3, 3)
    sole_velocity: np.ndarray  # (2, 6) linear, angular
    sole_acceleration: np.ndarray  # (2, 6) classical
    torso_rotation: np.ndarray
    torso_velocity: np.ndarray
    torso_acceleration: np.ndarray
    point_forces: np.ndarray  # (2, K, 3)
    tau: np.ndarray
    base_position: np.ndarray


class WalkReference:
    """The references of a walk, sampled at the motion's times (module docstring).

    Args:
        humanoid: The :class:`~wholebody_cwc.Humanoid`.
        plan: The :class:`~wholebody_cwc.CentroidalPlan`.
        motion: The :class:`~wholebody_cwc.WholeBodyMotion` that realizes it.
        dynamics: Its :class:`~wholebody_cwc.wholebody.dynamics.MotionDynamics` (None: computed).

    Raises:
        InvalidInputError: the motion, plan and robot do not match.
    """

    def __init__(self, humanoid, plan, motion, dynamics=None):
        motion.check_robot(humanoid)
        dynamics = dynamics if dynamics is not None else motion.dynamics(humanoid, plan)
        if dynamics.n_samples != motion.n_samples:
            raise InvalidInputError(
                f"the dynamics has {dynamics.n_samples} samples but the motion "
                f"{motion.n_samples}; compute it from this motion."
            )
        self.humanoid, self.plan, self.motion = humanoid, plan, motion
        self.schedule = foot_schedule(plan)
        self.torso = torso_frame(humanoid)
        model, data = humanoid.model, humanoid.model.createData()
        t = np.clip(motion.t, plan.t[0], plan.t[-1])
        m = len(t)
        self.t = motion.t.copy()
        ref = plan.at(t)
        mass = float(plan.mass)
        self.com, self.com_velocity, self.com_acceleration = ref["r"], ref["rd"], ref["rdd"]
        self.k_g = ref["k_G"]
        self.k_g_rate = ref["k_O_dot"] - mass * np.cross(ref["r"], ref["rdd"])
        acceleration = dynamics.acceleration
        self.joint_q = motion.q[:, 7:].copy()
        self.joint_v = motion.v[:, 6:].copy()
        self.joint_a = acceleration[:, 6:].copy()
        self.base_position = motion.q[:, :3].copy()
        self.tau = dynamics.tau.copy()
        soles = [humanoid.frame_id(humanoid.sole_frame(foot)) for foot in FEET]
        torso = humanoid.frame_id(self.torso)
        frame_local = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self.sole_position = np.empty((m, 2, 3))
        self.sole_rotation = np.empty((m, 2, 3, 3))
        self.sole_velocity = np.empty((m, 2, 6))
        self.sole_acceleration = np.empty((m, 2, 6))
        self.torso_rotation = np.empty((m, 3, 3))
        self.torso_velocity = np.empty((m, 3))
        self.torso_acceleration = np.empty((m, 3))
        for j in range(m):
            pin.forwardKinematics(model, data, motion.q[j], motion.v[j], acceleration[j])
            pin.updateFramePlacements(model, data)
            for i, frame in enumerate(soles):
                pose = data.oMf[frame]
                self.sole_position[j, i] = pose.translation
                self.sole_rotation[j, i] = pose.rotation
                self.sole_velocity[j, i] = pin.getFrameVelocity(model, data, frame,
                                                                frame_local).vector
                self.sole_acceleration[j, i] = pin.getFrameClassicalAcceleration(
                    model, data, frame, frame_local).vector
            self.torso_rotation[j] = data.oMf[torso].rotation
            self.torso_velocity[j] = pin.getFrameVelocity(model, data, torso,
                                                          frame_local).angular
            self.torso_acceleration[j] = pin.getFrameClassicalAcceleration(
                model, data, torso, frame_local).angular
        self.point_forces = self._point_forces(dynamics)

    def _point_forces(self, dynamics) -> np.ndarray:
        """The dynamics' point forces per foot and sole corner (M, 2, K, 3) [N]."""
        vertices = self.humanoid.sole_vertices
        local = np.hstack([vertices, np.zeros((len(vertices), 1))])
        out = np.zeros((len(self.t), 2, len(vertices), 3))
        times = np.clip(self.t, self.plan.t[0], self.plan.t[-1])
        for j, time in enumerate(times):
            valid = np.isfinite(dynamics.point_positions[j, :, 0])
            if not np.any(valid):
                continue
            points = dynamics.point_positions[j, valid]
            forces = dynamics.point_forces[j, valid]
            for i, foot in enumerate(FEET):
                hold = self.schedule.foothold_at(foot, time)
                if hold is None:
                    continue
                corners = hold.position + local @ hold.rotation.T
                distance = np.linalg.norm(points[:, None, :] - corners[None, :, :], axis=2)
                for p in range(len(points)):
                    k = int(np.argmin(distance[p]))
                    if distance[p, k] < 1e-6:
                        out[j, i, k] += forces[p]
        return out

    @property
    def duration(self) -> float:
        """Duration of the motion [s]."""
        return float(self.t[-1] - self.t[0])

    #: The fields of :class:`ReferenceSample` that are interpolated, with their shapes.
    FIELDS = (("com", (3,)), ("com_velocity", (3,)), ("com_acceleration", (3,)),
              ("k_g", (3,)), ("k_g_rate", (3,)), ("joint_q", None), ("joint_v", None),
              ("joint_a", None), ("sole_position", (2, 3)), ("sole_rotation", (2, 3, 3)),
              ("sole_velocity", (2, 6)), ("sole_acceleration", (2, 6)),
              ("torso_rotation", (3, 3)), ("torso_velocity", (3,)),
              ("torso_acceleration", (3,)), ("point_forces", None), ("tau", None),
              ("base_position", (3,)))

    def _pack(self) -> None:
        """All sampled fields side by side in one (M, D) array (one interpolation a step)."""
        columns, self._slices, start = [], [], 0
        for name, _ in self.FIELDS:
            value = getattr(self, name)
            shape = value.shape[1:]
            size = int(np.prod(shape))
            columns.append(value.reshape(len(self.t), size))
            self._slices.append((name, slice(start, start + size), shape))
            start += size
        self._packed = np.hstack(columns)
        self._delta = np.diff(self._packed, axis=0)
        self._times = [float(x) for x in self.t]
        self._row = np.empty(start)
        self._views = [(name, self._row[part].reshape(shape))
                       for name, part, shape in self._slices]
        self._sample = ReferenceSample(t=0.0, **dict(self._views))

    def at(self, time: float, reuse: bool = False) -> ReferenceSample:
        """The reference at ``time`` [s] (clamped to the motion's time range).

        Linear interpolation between the two neighbouring samples (rotation matrices too:
        over one 10 ms sample they turn by well under a degree, the interpolated matrix is
        orthonormal to ~1e-5). ``reuse=True`` (the simulation loop) fills and returns one
        sample owned by this reference, overwritten by the next such call.
        """
        if getattr(self, "_packed", None) is None:
            self._pack()
        times = self._times
        time = float(min(max(time, times[0]), times[-1]))
        j = min(max(bisect.bisect_right(times, time) - 1, 0), len(times) - 2)
        s = (time - times[j]) / (times[j + 1] - times[j])
        if reuse:
            row = self._row
            np.multiply(self._delta[j], s, out=row)
            row += self._packed[j]
            sample = self._sample
            sample.t = time
            for name, view in self._views:
                setattr(sample, name, view)
            return sample
        row = self._packed[j] + s * self._delta[j]
        values = {name: row[part].reshape(shape) for name, part, shape in self._slices}
        return ReferenceSample(t=time, **values)
