"""Whole-body inverse kinematics of a centroidal plan with PlaCo (the paper's last stage).

:func:`track_plan` turns a :class:`~wholebody_cwc.CentroidalPlan` (CoM ``r(t)``, centroidal
angular momentum ``k_G(t)``, footholds with timing) into joint trajectories by running one
``placo.KinematicsSolver`` step per sample:

* **hard** (QP equality constraints): the CoM on ``r(t)``; every stance sole at its foothold
  (full 6-D pose, tilted surfaces included); joint position limits and velocity limits
  (inequalities);
* **soft** (weighted least squares, see :class:`TrackingWeights`): each swing sole on a smooth
  trajectory (:class:`SwingParameters`), the centroidal angular momentum on ``k_G(t)``, the
  trunk upright with its yaw following the feet, the posture toward the nominal one (arms
  heavier), and a velocity regularization.

Every soft task is written at the *velocity* level so its weight does not depend on the sampling
rate: PlaCo solves for the configuration step ``Δq = v Δt``, and its momentum task is
``A_G(q) Δq / Δt = k_G`` already; the other tasks get PlaCo weight ``w / Δt²`` and the posture and
trunk tasks target a partial step ``Δt / τ`` of their error (a first-order pull with time constant
``τ = TrackingWeights.posture_time_constant``), so that they compete with the momentum task as
``w |v - e/τ|²`` whatever Δt is.

The robot is loaded into PlaCo from the URDF *text* with its visual and collision elements removed
(milliseconds, no mesh lookup, no ``ROS_PACKAGE_PATH``) and with any sole frames the robot
description adds (G1) injected as massless links on fixed joints at the same offset from their
parent link, so PlaCo and Pinocchio (:class:`~wholebody_cwc.Humanoid`) have the same frames, joint
order and inertias (checked at load).

Velocities ``v`` are second-order finite differences of ``q`` (``pinocchio.difference``) on the
sample grid, not the solver's backward-difference velocity; the momentum task targets ``k_G`` at
the middle of each step, where its backward difference is second-order accurate.
"""

from __future__ import annotations

import re
import time
import xml.etree.ElementTree as ElementTree
from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError, PlanningError, RobotFileError
from .foot_schedule import (
    FEET,
    FootSchedule,
    Swing,
    contact_switch_times,
    foot_schedule,
    piecewise_between,
)
from .motion import WholeBodyMotion, check_plan_robot

#: Sampling rate used when ``rate_hz`` is None [Hz].
DEFAULT_RATE_HZ = 100.0
#: Joints whose name matches this pattern get the (heavier) arm posture weight.
ARM_JOINT_PATTERN = re.compile(r"arm|shoulder|elbow|wrist|hand|gripper")


@dataclass(frozen=True)
class TrackingWeights:
    """Weights of the soft tasks, as velocity-level costs (independent of the sampling rate).

    Each soft task adds ``weight * |error|²`` to the per-step cost, with the errors expressed as
    velocities (see the module docstring).

    Attributes:
        posture: Legs, torso and head toward the nominal posture [1/(rad/s)²]: cost
            ``w |q̇ - (q_nominal - q)/τ|²`` over those joints.
        arm_posture: Same for the arm joints (names matching :data:`ARM_JOINT_PATTERN`)
            [1/(rad/s)²]; heavier, so that the momentum task does not fling the arms out.
        trunk_orientation: Root body (pelvis) and torso (the link carrying the arms) upright,
            their yaw following the feet [1/(rad/s)²]: ``w |ω - log(R_des Rᵀ)/τ|²``.
        momentum: Centroidal angular momentum on the plan's ``k_G(t)`` [1/(rad/s)²]:
            ``w |(A_G(q) v - k_G) / I_ref|²`` with the reference inertia ``I_ref = m h²``
            [kg m²] (mass times nominal CoM height squared: 69.4 kg m² for Talos, 15.3 for G1),
            so the momentum error counts as an equivalent whole-body rate and one default suits
            robots of any size. Ignored when tracking with ``momentum=False``.
        swing_foot: Swing sole on its trajectory, position [1/(m/s)²] and orientation
            [1/(rad/s)²] (full error correction at every step); the orientation's weight at
            lift-off and touch-down.
        swing_orientation_mid: The swing sole's orientation weight at mid-swing
            [1/(rad/s)²]; it follows ``w_mid + (swing_foot - w_mid) cos(π u)^16`` over the
            normalized swing time u (:func:`swing_orientation_weight`), so the sole leaves and
            lands in its foothold's orientation but the ankle is not held to the slerped
            orientation in between
            (on Talos's tilted course, holding it drove the swing ankle pitch into its limit
            at mid-swing and the whole body, arms at their velocity limits, made up for it).
        regularization: All velocities toward zero [1/(rad/s)²] (keeps the QP well posed).
        posture_time_constant: τ of the posture and trunk pulls [s] (> 0).
    """

    posture: float = 10.0
    arm_posture: float = 10.0
    trunk_orientation: float = 1000.0
    momentum: float = 5e5
    swing_foot: float = 1e5
    swing_orientation_mid: float = 1e3
    regularization: float = 1e-3
    posture_time_constant: float = 0.3

    def __post_init__(self) -> None:
        """Check that the weights are finite and non-negative and τ is positive."""
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value < 0:
                raise InvalidInputError(f"TrackingWeights.{name} = {value}; expected >= 0.")
        if self.posture_time_constant <= 0:
            raise InvalidInputError(
                f"TrackingWeights.posture_time_constant = {self.posture_time_constant} s; "
                "expected > 0."
            )


@dataclass(frozen=True)
class SwingParameters:
    """Shape of the swing-sole trajectory.

    Horizontal position and orientation follow the quintic ``s(u) = 10u³ - 15u⁴ + 6u⁵`` of the
    normalized swing time u ∈ [0, 1] (zero velocity and acceleration at lift-off and touch-down;
    orientation slerped from the lift-off to the landing surface's sole orientation). The height is
    ``z0 + (z1 - z0) s(u) + A·16u²(1 - u)²`` (zero vertical velocity at both ends), with A set so
    that the sole origin passes ``clearance`` above the higher of the two footholds at mid-swing.

    Attributes:
        clearance: Height of the swing-sole origin at mid-swing above the highest point of the
            lift-off and touch-down contact polygons [m] (> 0).
    """

    clearance: float = 0.05

    def __post_init__(self) -> None:
        """Check that the clearance is positive and finite."""
        if not np.isfinite(self.clearance) or self.clearance <= 0:
            raise InvalidInputError(
                f"SwingParameters.clearance = {self.clearance} m; expected > 0 (e.g. 0.05)."
            )


# --------------------------------------------------------------------------- trajectories
def _quintic(u: np.ndarray) -> np.ndarray:
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def swing_trajectory(swing: Swing, times: np.ndarray, params: SwingParameters):
    """Swing-sole poses at ``times`` within ``[swing.start, swing.end]``.

    Args:
        swing: The swing (footholds and interval).
        times: Times [s] (K,).
        params: Trajectory shape.

    Returns:
        ``(positions (K, 3) [m], rotations (K, 3, 3))`` of the sole frame in world.
    """
    u = np.clip((np.asarray(times, float) - swing.start) / swing.duration, 0.0, 1.0)
    s = _quintic(u)
    p0, p1 = swing.lift_off.position, swing.touch_down.position
    positions = p0 + np.outer(s, p1 - p0)
    apex = max(swing.lift_off.top, swing.touch_down.top) + params.clearance
    lift = apex - 0.5 * (p0[2] + p1[2])
    positions[:, 2] += lift * 16.0 * u**2 * (1.0 - u) ** 2
    r0 = swing.lift_off.rotation
    delta = pin.log3(r0.T @ swing.touch_down.rotation)
    rotations = np.array([r0 @ pin.exp3(si * delta) for si in s])
    return positions, rotations


def swing_orientation_weight(u: float, full: float, mid: float) -> float:
    """The swing sole's orientation weight at normalized swing time ``u`` [1/(rad/s)²].

    ``mid + (full - mid) cos(π u)^16``: ``full`` at lift-off and touch-down (u = 0, 1), ``mid``
    at mid-swing, and within a tenth of ``full - mid`` of ``mid`` for u in [1/6, 5/6]. ``u``
    outside (0, 1) or NaN (in contact) gives ``full``.
    """
    if not np.isfinite(u) or u <= 0.0 or u >= 1.0:
        return float(full)
    return float(mid + (full - mid) * np.cos(np.pi * u) ** 16)


def _yaw(rotation: np.ndarray) -> float:
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def _rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _mean_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(a) + np.sin(b), np.cos(a) + np.cos(b))


def time_grid(plan_times: np.ndarray, rate_hz: float) -> np.ndarray:
    """Sample times: every knot interval split into ``ceil(Δt · rate_hz)`` equal steps [s].

    Every plan knot is a sample, so the motion can be judged at the knots.
    """
    times = [float(plan_times[0])]
    for a, b in zip(plan_times[:-1], plan_times[1:], strict=True):
        n = max(1, int(np.ceil((b - a) * rate_hz - 1e-9)))
        times.extend(np.linspace(a, b, n + 1)[1:].tolist())
    return np.array(times)


def finite_difference_velocities(
    model: pin.Model, t: np.ndarray, q: np.ndarray, breaks=()
) -> np.ndarray:
    """Velocities (M, nv) from configurations (M, nq) by second-order finite differences.

    Interior samples use the non-uniform central formula on ``pinocchio.difference`` of the two
    neighbouring steps; the first and last samples the second-order one-sided formula (a single
    step for two samples). The root velocity is in the root frame (Pinocchio's convention).

    Args:
        model: The Pinocchio model.
        t: Sample times [s] (M,).
        q: Configurations (M, nq).
        breaks: Times [s] where the acceleration jumps (the plan's contact switches): no
            difference crosses them (each piece between breaks is differenced on its own, a
            sample on a break takes the one-sided value of the piece that ends there). Across
            such a kink the central formula is only first-order accurate, and its error,
            differenced once more, shows as a spurious acceleration at every touchdown.
    """
    if len(breaks):
        return piecewise_between(t, breaks, lambda first, last: finite_difference_velocities(
            model, t[first:last + 1], q[first:last + 1]))
    m = len(t)
    v = np.zeros((m, model.nv))
    if m < 2:
        return v
    steps = np.array([pin.difference(model, q[j], q[j + 1]) for j in range(m - 1)])
    h = np.diff(t)
    rates = steps / h[:, None]
    if m == 2:
        v[:] = rates[0]
        return v
    hb, hf = h[:-1, None], h[1:, None]
    v[1:-1] = (hf * rates[:-1] + hb * rates[1:]) / (hb + hf)
    v[0] = rates[0] - h[0] * (rates[1] - rates[0]) / (h[0] + h[1])
    v[-1] = rates[-1] + h[-1] * (rates[-1] - rates[-2]) / (h[-1] + h[-2])
    return v


# --------------------------------------------------------------------------- PlaCo robot
def placo_urdf_text(humanoid) -> str:
    """The robot's URDF without visual/collision elements, with the description's added frames.

    Each :class:`~wholebody_cwc.robot.description.AddedFrame` becomes a massless link attached to
    its parent link by a fixed joint at the same translation, so PlaCo has the same sole frames as
    the Pinocchio model.
    """
    root = ElementTree.parse(humanoid.description.urdf_path).getroot()
    links = {link.get("name") for link in root.findall("link")}
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for frame in humanoid.description.added_frames:
        if frame.name in links:
            continue
        if frame.parent not in links:
            raise RobotFileError(
                f"added frame {frame.name!r}: parent {frame.parent!r} is not a link of "
                f"{humanoid.description.urdf_path}; PlaCo needs a link as parent."
            )
        ElementTree.SubElement(root, "link", name=frame.name)
        joint = ElementTree.SubElement(root, "joint", name=f"{frame.name}_fixed", type="fixed")
        ElementTree.SubElement(joint, "parent", link=frame.parent)
        ElementTree.SubElement(joint, "child", link=frame.name)
        ElementTree.SubElement(
            joint, "origin", xyz=" ".join(repr(float(x)) for x in frame.translation), rpy="0 0 0"
        )
    return ElementTree.tostring(root, encoding="unicode")


def load_placo_robot(humanoid):
    """A ``placo.RobotWrapper`` of ``humanoid`` (no meshes), checked against its Pinocchio model.

    Raises:
        RobotFileError: PlaCo cannot load the URDF, or its model differs from the humanoid's.
    """
    import placo

    try:
        robot = placo.RobotWrapper(
            str(humanoid.description.urdf_path), 0, placo_urdf_text(humanoid)
        )
    except Exception as error:  # PlaCo raises RuntimeError on URDF problems
        raise RobotFileError(
            f"PlaCo cannot load {humanoid.description.urdf_path}: {error}"
        ) from error
    model = robot.model
    if list(model.names) != list(humanoid.model.names) or model.nq != humanoid.nq:
        raise RobotFileError(
            f"PlaCo's model of {humanoid.name!r} has other joints than Pinocchio's "
            f"({model.nq} vs {humanoid.nq} coordinates)."
        )
    for foot in FEET:
        if not model.existFrame(humanoid.sole_frame(foot)):
            raise RobotFileError(f"PlaCo's model lacks the sole frame {humanoid.sole_frame(foot)}.")
    if abs(pin.computeTotalMass(model) - humanoid.mass) > 1e-9 * humanoid.mass:
        raise RobotFileError(f"PlaCo's model of {humanoid.name!r} has another mass.")
    return robot


def trunk_frames(model: pin.Model) -> list[str]:
    """Frames of the trunk orientation task: the root body and the link carrying the arms."""
    frames = []
    root_body = next(
        f.name for f in model.frames if f.parentJoint == 1 and f.type == pin.FrameType.BODY
    )
    frames.append(root_body)
    arms = [j for j in range(2, model.njoints) if ARM_JOINT_PATTERN.search(model.names[j])]
    if arms:
        parent = model.parents[arms[0]]
        if parent > 1:
            torso = next(
                (
                    f.name
                    for f in model.frames
                    if f.parentJoint == parent and f.type == pin.FrameType.BODY
                ),
                None,
            )
            if torso is not None and torso not in frames:
                frames.append(torso)
    return frames


# --------------------------------------------------------------------------- tracking
class _Targets:
    """All task targets on the sample grid, precomputed (vectorized) before the IK loop."""

    def __init__(self, humanoid, plan, schedule: FootSchedule, times, swing: SwingParameters):
        self.r = plan.at(times)["r"]
        self.k_mid = plan.at(0.5 * (times[1:] + times[:-1]))["k_G"]
        m = len(times)
        self.contact = {}
        self.position = {}
        self.rotation = {}
        self.swing_phase = {}  # normalized swing time u in (0, 1), NaN in contact
        for foot in FEET:
            contact = schedule.in_contact(foot, times)
            position = np.empty((m, 3))
            rotation = np.empty((m, 3, 3))
            for hold in schedule.footholds[foot]:
                inside = (times >= hold.start - 1e-9) & (times <= hold.end + 1e-9)
                position[inside] = hold.position
                rotation[inside] = hold.rotation
            phase = np.full(m, np.nan)
            for item in schedule.swings:
                if item.foot != foot:
                    continue
                inside = (times > item.start + 1e-9) & (times < item.end - 1e-9)
                if np.any(inside):
                    position[inside], rotation[inside] = swing_trajectory(
                        item, times[inside], swing
                    )
                    phase[inside] = (times[inside] - item.start) / (item.end - item.start)
            self.swing_phase[foot] = phase
            self.contact[foot] = contact
            self.position[foot] = position
            self.rotation[foot] = rotation
        self.yaw = _mean_angle(
            np.arctan2(self.rotation["left"][:, 1, 0], self.rotation["left"][:, 0, 0]),
            np.arctan2(self.rotation["right"][:, 1, 0], self.rotation["right"][:, 0, 0]),
        )
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        self.yaw_rotation = np.zeros((m, 3, 3))
        self.yaw_rotation[:, 0, 0], self.yaw_rotation[:, 0, 1] = c, -s
        self.yaw_rotation[:, 1, 0], self.yaw_rotation[:, 1, 1] = s, c
        self.yaw_rotation[:, 2, 2] = 1.0
        self.transform = {}
        for foot in FEET:
            transform = np.zeros((m, 4, 4))
            transform[:, :3, :3] = self.rotation[foot]
            transform[:, :3, 3] = self.position[foot]
            transform[:, 3, 3] = 1.0
            self.transform[foot] = transform

    def sole_pose(self, foot: str, j: int) -> np.ndarray:
        return self.transform[foot][j]


def _swing_errors(humanoid, targets: _Targets, q: np.ndarray) -> tuple[float, float]:
    """Max swing-sole deviation from its reference trajectory: position [m], angle [deg]."""
    model = humanoid.model
    data = model.createData()
    position, angle = 0.0, 0.0
    for foot in FEET:
        frame = humanoid.frame_id(humanoid.sole_frame(foot))
        for j in np.flatnonzero(~targets.contact[foot]):
            pin.framesForwardKinematics(model, data, q[j])
            pose = data.oMf[frame]
            position = max(
                position, float(np.linalg.norm(pose.translation - targets.position[foot][j]))
            )
            rotation = targets.rotation[foot][j].T @ pose.rotation
            angle = max(angle, float(np.degrees(np.linalg.norm(pin.log3(rotation)))))
    return position, angle


def _initial_configuration(humanoid, schedule: FootSchedule) -> np.ndarray:
    """Nominal posture moved rigidly (yaw + translation) onto the plan's initial stance."""
    q = humanoid.q_walking.copy()
    nominal = [humanoid.sole_pose(q, foot) for foot in FEET]
    initial = [schedule.footholds[foot][0] for foot in FEET]
    yaw_nominal = _mean_angle(
        np.array([_yaw(nominal[0].rotation)]), np.array([_yaw(nominal[1].rotation)])
    )[0]
    yaw_initial = _mean_angle(
        np.array([_yaw(initial[0].rotation)]), np.array([_yaw(initial[1].rotation)])
    )[0]
    rotation = _rotation_z(yaw_initial - yaw_nominal)
    middle_nominal = 0.5 * (nominal[0].translation + nominal[1].translation)
    middle_initial = 0.5 * (initial[0].position + initial[1].position)
    move = pin.SE3(rotation, middle_initial - rotation @ middle_nominal)
    base = move * pin.XYZQUATToSE3(q[:7])
    q[:7] = pin.SE3ToXYZQUAT(base)
    return q


def track_plan(
    humanoid,
    plan,
    rate_hz: float | None = None,
    weights: TrackingWeights | None = None,
    swing: SwingParameters | None = None,
    momentum: bool = True,
    progress: bool = True,
    warm_start_iterations: int = 500,
) -> WholeBodyMotion:
    """Track a centroidal plan with whole-body inverse kinematics (PlaCo).

    Args:
        humanoid: The :class:`~wholebody_cwc.Humanoid` the plan is for.
        plan: The :class:`~wholebody_cwc.CentroidalPlan`.
        rate_hz: Minimum sampling rate [Hz]; every knot interval Δt is split into
            ``ceil(Δt · rate_hz)`` equal IK steps, so every plan knot is a sample (25 ms knots at
            100 Hz give 3 steps, 120 Hz). None: :data:`DEFAULT_RATE_HZ`; a rate at or below the
            knot rate tracks at the knots only.
        weights: Soft-task weights (default :class:`TrackingWeights`).
        swing: Swing trajectory shape (default :class:`SwingParameters`).
        momentum: Track the plan's centroidal angular momentum ``k_G(t)`` (soft task); False
            leaves the momentum to whatever the other tasks produce.
        progress: Show a tqdm progress bar over the IK steps.
        warm_start_iterations: Max IK iterations at ``t = 0`` before tracking (from the nominal
            posture placed on the initial stance, until the step is below 1e-10).

    Returns:
        The :class:`~wholebody_cwc.wholebody.motion.WholeBodyMotion`; ``info`` records the
        settings, the wall time and the real-time factor.

    Raises:
        InvalidInputError: bad rate, plan for another robot, or a plan without stance at its
            start and end.
        PlanningError: the initial stance is out of reach or an IK step is infeasible (names the
            time and phase).
    """
    import placo
    from tqdm import tqdm

    weights = weights if weights is not None else TrackingWeights()
    swing = swing if swing is not None else SwingParameters()
    if not isinstance(weights, TrackingWeights) or not isinstance(swing, SwingParameters):
        raise InvalidInputError(
            "weights must be a TrackingWeights and swing a SwingParameters instance."
        )
    rate = DEFAULT_RATE_HZ if rate_hz is None else rate_hz
    if isinstance(rate, bool) or not np.isfinite(rate) or rate <= 0:
        raise InvalidInputError(f"rate_hz = {rate_hz}; expected a positive rate [Hz] or None.")
    check_plan_robot(humanoid, plan)
    start_clock = time.perf_counter()
    schedule = foot_schedule(plan)
    times = time_grid(np.asarray(plan.t, float), float(rate))
    targets = _Targets(humanoid, plan, schedule, times, swing)
    robot = load_placo_robot(humanoid)
    model = robot.model
    joint_names = list(model.names)[2:]
    q_nominal = humanoid.q_walking  # the nominal posture, arms as for walking
    arm_names = [name for name in joint_names if ARM_JOINT_PATTERN.search(name)]
    body_names = [name for name in joint_names if name not in arm_names]

    def index_q(names):
        return np.array([model.joints[model.getJointId(n)].idx_q for n in names], dtype=int)

    groups = []  # (task, label, joint names, their indices in q, nominal angles, weight)
    solver = placo.KinematicsSolver(robot)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(False)
    for label, names, weight in (
        ("posture", body_names, weights.posture),
        ("arm_posture", arm_names, weights.arm_posture),
    ):
        if names:
            task = solver.add_joints_task()
            idx = index_q(names)
            task.set_joints(dict(zip(names, q_nominal[idx].tolist(), strict=True)))
            groups.append((task, label, names, idx, q_nominal[idx].copy(), weight))
    robot.state.q = _initial_configuration(humanoid, schedule)
    robot.update_kinematics()
    trunks = []  # (task, frame, nominal rotation relative to the nominal yaw)
    nominal_data = humanoid.model.createData()
    pin.framesForwardKinematics(humanoid.model, nominal_data, q_nominal)
    nominal_yaw = _mean_angle(
        np.array([_yaw(humanoid.sole_pose(q_nominal, "left").rotation)]),
        np.array([_yaw(humanoid.sole_pose(q_nominal, "right").rotation)]),
    )[0]
    for frame in trunk_frames(model):
        rotation = nominal_data.oMf[humanoid.model.getFrameId(frame)].rotation
        local = _rotation_z(-nominal_yaw) @ rotation
        task = solver.add_orientation_task(frame, _rotation_z(targets.yaw[0]) @ local)
        trunks.append((task, frame, local))
    com_task = solver.add_com_task(targets.r[0])
    com_task.configure("com", "hard", 1.0)
    feet = {}
    for foot in FEET:
        feet[foot] = solver.add_frame_task(humanoid.sole_frame(foot), targets.sole_pose(foot, 0))
        feet[foot].configure(f"{foot}_sole", "hard", 1.0, 1.0)
    regularization = solver.add_regularization_task(weights.regularization)

    def configure(dt: float) -> None:
        scale = 1.0 / dt**2
        for task, label, _, _, _, weight in groups:
            task.configure(label, "soft", weight * scale)
        for task, frame, _ in trunks:
            task.configure(f"trunk_{frame}", "soft", weights.trunk_orientation * scale)
        regularization.configure("regularization", "soft", weights.regularization * scale)

    # ---- warm start at t = 0: full-error targets, no momentum, no velocity limits.
    solver.dt = float(times[1] - times[0]) if len(times) > 1 else 0.01
    configure(solver.dt)
    iterations = 0
    try:
        while iterations < warm_start_iterations:
            iterations += 1
            step = float(np.abs(solver.solve(True)).max())
            robot.update_kinematics()
            if step < 1e-10:
                break
    except RuntimeError as error:
        raise PlanningError(
            f"whole-body IK failed while reaching the initial stance of the plan ({error}).",
            phase=0,
            knot=0,
            cause="the initial CoM or footholds are out of the robot's reach",
        ) from error
    com_error = float(np.linalg.norm(robot.com_world() - targets.r[0]))
    sole_error = max(
        float(
            np.linalg.norm(
                robot.get_T_world_frame(humanoid.sole_frame(f))[:3, 3] - targets.position[f][0]
            )
        )
        for f in FEET
    )
    if com_error > 1e-6 or sole_error > 1e-6:
        raise PlanningError(
            f"whole-body IK cannot reach the plan's initial stance: CoM error "
            f"{com_error * 1e3:.3f} mm, sole error {sole_error * 1e3:.3f} mm after {iterations} "
            "iterations.",
            phase=0,
            knot=0,
            cause="the initial CoM is out of reach of the initial footholds",
        )

    # ---- tracking
    momentum_task = None
    if momentum:
        momentum_task = solver.add_centroidal_momentum_task(targets.k_mid[0])
        momentum_task.mask.set_axises("xyz")
        reference_inertia = humanoid.mass * humanoid.nominal_com_height**2
        momentum_task.configure("momentum", "soft", weights.momentum / reference_inertia**2)
    solver.enable_velocity_limits(True)
    m = len(times)
    q_out = np.empty((m, model.nq))
    q_out[0] = robot.state.q.copy()
    contact_state = {foot: True for foot in FEET}
    last_dt = None
    tau = weights.posture_time_constant
    loop_clock = time.perf_counter()
    loop_cpu = time.process_time()
    bar = tqdm(
        total=m - 1,
        disable=not progress,
        desc=f"whole-body IK ({humanoid.name})",
        unit="step",
        leave=False,
    )
    try:
        for j in range(1, m):
            dt = float(times[j] - times[j - 1])
            if last_dt is None or abs(dt - last_dt) > 1e-12:
                solver.dt = dt
                configure(dt)
                last_dt = dt
            gain = min(1.0, dt / tau)
            q = robot.state.q
            for task, _, names, idx, nominal, _ in groups:
                current = q[idx]
                target = (current + gain * (nominal - current)).tolist()
                task.set_joints(dict(zip(names, target, strict=True)))
            rotation_yaw = targets.yaw_rotation[j]
            for task, frame, local in trunks:
                current = robot.get_T_world_frame(frame)[:3, :3]
                error = pin.log3(rotation_yaw @ local @ current.T)
                task.R_world_frame = pin.exp3(gain * error) @ current
            com_task.target_world = targets.r[j]
            for foot in FEET:
                feet[foot].T_world_frame = targets.transform[foot][j]
                contact = bool(targets.contact[foot][j])
                if contact and not contact_state[foot]:
                    feet[foot].configure(f"{foot}_sole", "hard", 1.0, 1.0)
                elif not contact:
                    orientation = swing_orientation_weight(
                        targets.swing_phase[foot][j], weights.swing_foot,
                        weights.swing_orientation_mid)
                    feet[foot].configure(f"{foot}_sole", "soft", weights.swing_foot / dt**2,
                                         orientation / dt**2)
                contact_state[foot] = contact
            if momentum_task is not None:
                momentum_task.L_world = targets.k_mid[j - 1]
            solver.solve(True)
            robot.update_kinematics()
            q_out[j] = robot.state.q.copy()
            bar.update()
    except RuntimeError as error:
        knot = int(np.searchsorted(plan.t, times[j] - 1e-9))
        phase = int(plan.phase[min(knot, len(plan.t) - 1)])
        raise PlanningError(
            f"whole-body IK step at t = {times[j]:.3f} s (phase {phase}) failed: {error}",
            phase=phase,
            knot=knot,
            cause="a CoM or foot target out of reach, or joint/velocity limits too tight",
        ) from error
    finally:
        bar.close()
    loop_time = time.perf_counter() - loop_clock
    loop_cpu = time.process_time() - loop_cpu
    total_time = time.perf_counter() - start_clock

    # PlaCo and Pinocchio share the URDF, joint order and layout (checked at load).
    v_out = finite_difference_velocities(humanoid.model, times, q_out, contact_switch_times(plan))
    duration = float(times[-1] - times[0])
    swing_position, swing_angle = _swing_errors(humanoid, targets, q_out)
    return WholeBodyMotion(
        t=times,
        q=q_out,
        v=v_out,
        joint_names=joint_names,
        robot=humanoid.name,
        info={
            "tracker": "placo.KinematicsSolver",
            "rate_hz": float(rate),
            "effective_rate_hz": (m - 1) / duration if duration > 0 else float("nan"),
            "n_steps": m - 1,
            "momentum_task": bool(momentum),
            "weights": asdict(weights),
            "swing": asdict(swing),
            "warm_start_iterations": iterations,
            "tracking_time_s": loop_time,
            "total_time_s": total_time,
            "tracking_cpu_time_s": loop_cpu,
            "realtime_factor": duration / loop_time if loop_time > 0 else float("inf"),
            "realtime_factor_cpu": duration / loop_cpu if loop_cpu > 0 else float("inf"),
            "swing_position_error_max": swing_position,
            "swing_angle_error_max_deg": swing_angle,
            "trunk_frames": [frame for _, frame, _ in trunks],
            "arm_joints": arm_names,
            "velocity": "second-order finite differences of q (pinocchio.difference), "
            "piecewise between the contact switches",
        },
    )
