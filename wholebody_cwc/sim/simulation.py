"""Execute a tracked walk in MuJoCo with the inverse-dynamics controller, and judge it.

:func:`simulate` steps MuJoCo at ``dt`` (1 ms) and runs :class:`~.controller.ControllerQP` every
``control_period`` (2 ms: 500 Hz; the torques are held in between) on the measured state
(MuJoCo → Pinocchio through the :class:`~.state_map.StateMap`). The contact switches follow
the plan's schedule (:func:`~wholebody_cwc.wholebody.foot_schedule.foot_schedule`), with
touchdown handled:

* lift-off at the planned time (the feed-forward forces are already ~0 there);
* **early contact**: a swing foot that touches the ground (normal force above
  ``contact_threshold`` of the weight) in the last ``early_contact_fraction`` of its swing
  becomes a stance foot at once (its forces are allowed, its pose held where it landed);
* **late contact**: a foot not yet on the ground at its planned touchdown keeps its swing task,
  its reference moving on along the surface normal at ``late_descent_speed`` until it touches;
* the **impact** is absorbed by the stance task's damping (the sole's velocity → 0) and the
  touchdown pose becomes the stance anchor (no pull back to the planned foothold).

The judgement (:class:`SimulationResult`): the walk **fell** when the CoM drops
``fall_drop`` below the plan's or strays ``fall_distance`` from it (the run stops there); the
base and CoM deviations from the motion and plan, each stance's slip (the largest tangential
displacement of the sole from its touchdown point), the peak torque ratio |τ| / τ_max, the peak
friction ratio (|f_t| / f_n of each stance foot's resultant ground force over μ, from
``impact_time`` after its touchdown on) and the real-time
factor (simulated time / wall time, controller included).
"""

from __future__ import annotations

import copy
import hashlib
import math
import time as _time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ..exceptions import InvalidInputError
from ..wholebody.foot_schedule import FEET
from .controller import INFINITY, ControllerGains, ControllerQP, FootContact, check_number
from .engine import load_mujoco
from .model import DEFAULT_DT, ContactOptions, SimModel, build_sim_model
from .reference import WalkReference

#: Keys of ``sim.npz`` (``t, q, v`` as in ``motion.npz``).
SIM_NPZ_KEYS = ("t", "q", "v", "tau", "foot_force", "foot_active", "foot_touching", "com",
                "joint_names", "robot")
#: Bars of the issue (docs/physics.md): stance slip [m], CoM deviation [m].
SLIP_BAR = 0.005
COM_BAR = 0.03


@dataclass(frozen=True)
class Push:
    """An external push on the robot's root body (a constant force over ``duration``).

    Attributes:
        time: Start [s].
        impulse: Impulse [N s] (3,), world axes (``force = impulse / duration``).
        duration: Duration [s].
    """

    time: float
    impulse: tuple
    duration: float = 0.1

    def __post_init__(self) -> None:
        """Validate: a finite time, a finite 3-D impulse, a duration > 0.

        Raises:
            InvalidInputError: the message names the field, its value and the fix.
        """
        try:
            impulse = np.asarray(self.impulse, float)
        except (TypeError, ValueError):
            impulse = np.full(1, np.nan)
        if impulse.shape != (3,) or not np.all(np.isfinite(impulse)):
            raise InvalidInputError(
                f"Push.impulse = {self.impulse!r}; expected 3 finite numbers [N s] (world x, y, "
                "z), e.g. (0, 20, 0) for 20 N s to the left."
            )
        object.__setattr__(self, "time", check_number(
            "Push", "time", self.time, "[s]", minimum=-np.inf,
            fix="Give the push's start on the motion's clock."))
        object.__setattr__(self, "duration", check_number(
            "Push", "duration", self.duration, "[s]", strict=True,
            fix="A push lasts some time: the force is impulse / duration (default 0.1 s)."))
        object.__setattr__(self, "impulse", tuple(float(x) for x in impulse))


@dataclass(frozen=True)
class SimulationSettings:
    """How to simulate (times [s], fractions [-], speeds [m/s], lengths [m]).

    Attributes:
        dt: MuJoCo time step.
        control_period: Controller period (a multiple of ``dt``; default 2 ms: 500 Hz, measured
            equivalent to 1 kHz on the flat walks and pushes of docs/physics.md at half the
            controller's cost).
        record_period: Sampling of ``sim.npz`` (a multiple of ``dt``).
        friction_scale: Factor on the ground's μ (the controller keeps the plan's μ).
        gains: The controller's :class:`~.controller.ControllerGains`.
        pushes: External :class:`Push` es.
        early_contact_fraction: Final fraction of a swing in which a touch counts as touchdown.
        contact_threshold: Normal force, as a fraction of the weight, that counts as a touch.
        late_descent_speed: Speed of a late foot's reference along the normal [m/s].
        fall_drop: CoM height below the plan's that counts as a fall [m].
        fall_distance: CoM distance from the plan's that counts as a fall [m].
        duration: Simulated time (None: the motion's duration) [s].
        swing_clearance: Extra height of the swing soles at mid-swing (a ``sin²`` bump on the
            motion's swing trajectory: the tracked motion clears stair noses by millimetres
            only) [m].
        impact_time: The friction ratio is not measured over this time after a touchdown
            (the impact's sliding) [s].
        step_clearance: On a swing between footholds of different heights (|Δz| > 1 cm), the
            bump grows by this fraction of |Δz| [-] ...
        step_swing_peak: ... and peaks at this fraction of the swing [-] (0.5: in the middle;
            the tracked motions lower the foot while its heel is still over the block it
            leaves: G1 tilted, 24 mm inside its edge at 77 % of the swing).
        contact: MuJoCo's contact model (:class:`~.model.ContactOptions`).
        unload_time: A foot's normal force is ramped down to zero over this time before its
            planned lift-off [s].
        settle_time: Time the robot stands at the motion's first sample before the clock
            starts (the soles sink into MuJoCo's soft contact, ~1 mm) [s].
        stop_slip: Stop the simulation as soon as a stance sole has slid farther than this
            (None: never) [m]; ``metrics["stopped_on_slip"]`` then says so. An experiment whose
            verdict is already "failed" at that slip (a push survived only with slip <= 2 cm)
            need not simulate a robot sliding about, whose controller QPs are the costliest.
        stop_com_deviation: Stop the simulation as soon as the CoM is farther than this from
            the plan's CoM in the horizontal plane (None: never) [m];
            ``metrics["stopped_on_deviation"]`` then says so. A robot pushed that far off its
            plan does not come back to its footholds (docs/physics_experiments.md measures
            it), and its controller QPs are the costliest.
        replanning: Re-plan the centroidal references in the loop
            (:class:`~.replanning.Replanning`; None: track the plan open loop). ``simulate``
            then needs ``replanner=`` (:func:`~wholebody_cwc.walk.walk_replanner`); the
            re-plans are in ``metrics["replan"]`` (:mod:`~.replanning`).
    """

    dt: float = DEFAULT_DT
    control_period: float = 2 * DEFAULT_DT
    record_period: float = 0.01
    friction_scale: float = 1.0
    gains: ControllerGains = field(default_factory=ControllerGains)
    pushes: tuple = ()
    early_contact_fraction: float = 0.3
    contact_threshold: float = 0.02
    late_descent_speed: float = 0.2
    fall_drop: float = 0.25
    fall_distance: float = 0.3
    duration: float | None = None
    settle_time: float = 0.2
    unload_time: float = 0.1
    contact: ContactOptions = field(default_factory=ContactOptions)
    impact_time: float = 0.02
    swing_clearance: float = 0.02
    step_clearance: float = 0.4
    step_swing_peak: float = 0.65
    stop_slip: float | None = None
    stop_com_deviation: float | None = None
    replanning: object | None = None

    def __post_init__(self) -> None:
        """Validate every field (units in the class docstring).

        Raises:
            InvalidInputError: the message names the field, its value and the fix.
        """
        owner = "SimulationSettings"
        positive = {"dt": "[s] (MuJoCo's step; 1 ms is the tested value)",
                    "control_period": "[s] (a multiple of dt)",
                    "record_period": "[s] (a multiple of dt)",
                    "friction_scale": "(a factor on the ground's mu)",
                    "fall_drop": "[m]", "fall_distance": "[m]", "unload_time": "[s]"}
        for name, unit in positive.items():
            object.__setattr__(self, name, check_number(owner, name, getattr(self, name),
                                                        unit, strict=True))
        for name, unit in {"late_descent_speed": "[m/s]", "settle_time": "[s]",
                           "impact_time": "[s]", "swing_clearance": "[m]"}.items():
            object.__setattr__(self, name, check_number(
                owner, name, getattr(self, name), unit,
                fix="It cannot be negative; use 0 to switch it off."))
        object.__setattr__(self, "step_clearance", check_number(
            owner, "step_clearance", self.step_clearance, "(a fraction of the step height)",
            fix="It cannot be negative; use 0 for the plain bump."))
        object.__setattr__(self, "step_swing_peak", check_number(
            owner, "step_swing_peak", self.step_swing_peak, "(a fraction of the swing)",
            minimum=0.5, maximum=0.9, fix="0.5 is the symmetric bump."))
        for name in ("early_contact_fraction", "contact_threshold"):
            object.__setattr__(self, name, check_number(
                owner, name, getattr(self, name), "(a fraction)", maximum=1.0))
        if self.stop_slip is not None:
            object.__setattr__(self, "stop_slip", check_number(
                owner, "stop_slip", self.stop_slip, "[m]", strict=True,
                fix="Pass None to never stop on slip."))
        if self.stop_com_deviation is not None:
            object.__setattr__(self, "stop_com_deviation", check_number(
                owner, "stop_com_deviation", self.stop_com_deviation, "[m]", strict=True,
                fix="Pass None to never stop on the CoM's deviation."))
        if self.duration is not None:
            object.__setattr__(self, "duration", check_number(
                owner, "duration", self.duration, "[s]", strict=True,
                fix="Pass None to simulate the whole motion."))
        if not isinstance(self.gains, ControllerGains):
            raise InvalidInputError(
                f"{owner}.gains = {self.gains!r}; expected a ControllerGains "
                "(wholebody_cwc.sim.ControllerGains(...)).")
        if not isinstance(self.contact, ContactOptions):
            raise InvalidInputError(
                f"{owner}.contact = {self.contact!r}; expected a ContactOptions "
                "(wholebody_cwc.sim.model.ContactOptions(...)).")
        if self.replanning is not None:
            from .replanning import Replanning

            if not isinstance(self.replanning, Replanning):
                raise InvalidInputError(
                    f"{owner}.replanning = {self.replanning!r}; expected a Replanning "
                    "(wholebody_cwc.sim.replanning.Replanning(...)) or None (open loop).")
        pushes = tuple(self.pushes) if isinstance(self.pushes, (list, tuple)) else None
        if pushes is None or not all(isinstance(p, Push) for p in pushes):
            raise InvalidInputError(
                f"{owner}.pushes = {self.pushes!r}; expected a tuple of Push "
                "(wholebody_cwc.sim.Push(time, impulse)).")
        object.__setattr__(self, "pushes", pushes)
        self.steps(self.control_period, "control_period")
        self.steps(self.record_period, "record_period")

    def steps(self, period: float, name: str) -> int:
        """``period / dt`` as a whole number of steps (>= 1)."""
        n = int(round(period / self.dt))
        if n < 1 or abs(n * self.dt - period) > 1e-9:
            raise InvalidInputError(
                f"SimulationSettings.{name} = {period!r} s is not a whole multiple of dt = "
                f"{self.dt} s; pick a period n * dt (e.g. {max(n, 1) * self.dt:g} s)."
            )
        return n


@dataclass
class SimulationResult:
    """A simulated walk: its trajectory (``sim.npz``) and its judgement (``sim.json``).

    Attributes:
        robot: Robot name.
        joint_names: Actuated joints, in ``q[7:]`` order.
        t: Sample times [s] (M,).
        q: Configurations (M, nq), Pinocchio layout (as ``motion.npz``).
        v: Velocities (M, nv), Pinocchio layout.
        tau: Applied joint torques [N m] (M, nv - 6), Pinocchio order.
        foot_force: Ground force on each foot [N] (M, 2, 3), world axes.
        foot_active: The controller's stance flag of each foot (M, 2).
        foot_touching: Whether each foot touches the ground (M, 2).
        com: Simulated CoM [m] (M, 3).
        metrics: The judgement (see :meth:`as_dict`).
        snapshot: The state to resume from (``simulate(..., snapshot_at=T)``; else None).
    """

    robot: str
    joint_names: list
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    foot_force: np.ndarray
    foot_active: np.ndarray
    foot_touching: np.ndarray
    com: np.ndarray
    metrics: dict
    snapshot: SimulationSnapshot | None = None

    @property
    def fell(self) -> bool:
        """Whether the robot fell."""
        return bool(self.metrics["fell"])

    @property
    def success(self) -> bool:
        """No fall, stance slip <= 5 mm, CoM within 3 cm of the plan, torques within limits."""
        m = self.metrics
        return (not m["fell"] and not m.get("stopped_on_slip")
                and not m.get("stopped_on_deviation")
                and m["stance_slip_max_m"] <= SLIP_BAR
                and m["com_deviation_max_m"] <= COM_BAR and m["torque_ratio_max"] <= 1.0 + 1e-9)

    def verdict(self) -> str:
        """One line: walked or fell, with the worst numbers."""
        m = self.metrics
        head = (f"FELL at {m['fall_time_s']:.2f} s" if m["fell"] else
                "walked" if self.success else "walked, bars missed")
        return (
            f"simulation ({self.robot}, MuJoCo): {head}; CoM dev. max "
            f"{m['com_deviation_max_m'] * 1e3:.1f} mm, base dev. max "
            f"{m['base_deviation_max_m'] * 1e3:.1f} mm, stance slip max "
            f"{m['stance_slip_max_m'] * 1e3:.2f} mm, torque {m['torque_ratio_max']:.2f}x limit, "
            f"friction {m['friction_ratio_max']:.2f} of mu, {m['real_time_factor']:.2f}x real time"
        )

    def as_dict(self) -> dict:
        """The judgement, JSON-ready (``sim.json``)."""
        return {"robot": self.robot, "success": self.success, **self.metrics}

    def save(self, npz_path, json_path=None) -> None:
        """Write ``sim.npz`` (and ``sim.json``) atomically."""
        from ..fileio import atomic_path, atomic_write, dumps_json, provenance

        with atomic_path(npz_path) as temporary, open(temporary, "wb") as handle:
            np.savez(
                handle, t=self.t, q=self.q, v=self.v, tau=self.tau, foot_force=self.foot_force,
                foot_active=self.foot_active, foot_touching=self.foot_touching, com=self.com,
                joint_names=np.array(self.joint_names, dtype=str),
                robot=np.array(self.robot, dtype=str),
                provenance=np.array(dumps_json(provenance(), indent=None), dtype=str),
            )
        if json_path is not None:
            atomic_write(json_path, dumps_json(self.as_dict()) + "\n")


#: The loop's running numbers that a :class:`SimulationSnapshot` carries (names of locals of
#: :func:`simulate`).
_LOOP_SCALARS = ("com_dev", "com_dev_time", "com_dev_xy", "base_dev", "torque_ratio",
                 "torque_time", "torque_joint", "friction_ratio", "friction_time", "iterations",
                 "pushed", "elapsed_before")


@dataclass
class SimulationSnapshot:
    """The whole state of a :func:`simulate` run at one step, to resume it from there.

    ``simulate(..., snapshot_at=T)`` stops at the first step at or after ``T`` and returns
    this in :attr:`SimulationResult.snapshot`; ``simulate(..., start=snapshot)`` runs on from
    it, e.g. once per push of a bisection, all of them pushed after ``time``. It holds copies:
    MuJoCo's ``MjData`` (``copy.copy``: ``mj_copyData``, its warm start included), the
    controller (its ProxQP solver, whose warm start is its last primal and dual solution, and
    its counters), the feet's contact states, the records so far and the running metrics.
    Every :meth:`restore` gives new copies, so one snapshot starts many runs.

    Attributes:
        time: Simulated time of the step [s].
        step: Index of the step (``t = t0 + step dt``).
        settings: The run's :class:`SimulationSettings` (a resumed run may differ in its
            ``pushes``, ``duration``, ``stop_slip`` and ``stop_com_deviation`` only).
        fingerprint: Robot, motion and model the run simulated (checked on resume).
    """

    time: float
    step: int
    settings: SimulationSettings
    fingerprint: tuple
    sim_model: SimModel
    reference: WalkReference
    data: object
    controller: ControllerQP
    feet: list
    records: dict
    scalars: dict
    statuses: dict
    loop: dict

    #: Settings a resumed run may change.
    RESUMABLE = ("pushes", "duration", "stop_slip", "stop_com_deviation")

    @classmethod
    def capture(cls, time, step, settings, fingerprint, sim_model, reference, data, controller,
                feet, records, scalars, statuses, loop) -> SimulationSnapshot:
        """Copy the loop's state (see the class docstring)."""
        snapshot = cls(time, step, settings, fingerprint, sim_model, reference, None, None, [],
                       {}, dict(scalars), dict(statuses), {})
        snapshot._store(data, controller, feet, records, loop)
        return snapshot

    def _store(self, data, controller, feet, records, loop) -> None:
        self.data = copy.copy(data)
        self.controller = _copy_controller(controller)
        self.feet = [state.copy() for state in feet]
        self.records = {key: list(values) for key, values in records.items()}
        self.loop = {key: copy.copy(value) for key, value in loop.items()}

    def restore(self) -> tuple:
        """New copies ``(data, controller, feet, records, scalars, statuses, loop)``."""
        return (copy.copy(self.data), _copy_controller(self.controller),
                [state.copy() for state in self.feet],
                {key: list(values) for key, values in self.records.items()},
                dict(self.scalars), dict(self.statuses),
                {key: copy.copy(value) for key, value in self.loop.items()})

    def check(self, settings: SimulationSettings, fingerprint: tuple, sim_model) -> None:
        """Refuse to resume a run with another robot, motion, model or settings.

        Raises:
            InvalidInputError: the message says what differs.
        """
        if fingerprint != self.fingerprint:
            raise InvalidInputError(
                "simulate(start=snapshot): the snapshot was taken of another robot or motion "
                f"({self.fingerprint[:3]} against {fingerprint[:3]}); take it of this walk.")
        if sim_model is not None and sim_model is not self.sim_model:
            raise InvalidInputError(
                "simulate(start=snapshot): sim_model is not the model the snapshot was taken "
                "with; pass that one (or None).")
        keep = {name: getattr(self.settings, name) for name in self.RESUMABLE}
        if replace(settings, **keep) != self.settings:
            raise InvalidInputError(
                "simulate(start=snapshot): the settings differ from the snapshot's in more "
                f"than {', '.join(self.RESUMABLE)}; use the snapshot's settings.")
        early = [p.time for p in settings.pushes if p.time < self.time - 1e-9]
        if early:
            raise InvalidInputError(
                f"simulate(start=snapshot): a push starts at {early[0]:g} s, before the "
                f"snapshot's time {self.time:g} s; take the snapshot at or before the push.")


def _copy_controller(controller: ControllerQP) -> ControllerQP:
    """A deep copy of the controller sharing its robot and Pinocchio model (read-only)."""
    memo = {id(controller.humanoid): controller.humanoid, id(controller.model): controller.model}
    return copy.deepcopy(controller, memo)


def _fingerprint(humanoid, motion, sim_model) -> tuple:
    """What a snapshot was taken of: robot, motion (its samples' hash), model, dt."""
    digest = hashlib.sha1(np.ascontiguousarray(motion.q).tobytes())
    digest.update(np.ascontiguousarray(motion.t).tobytes())
    return (humanoid.name, len(motion.t), float(motion.t[-1]), digest.hexdigest(),
            float(sim_model.model.opt.timestep))


class _FootState:
    """The contact state machine of one foot (module docstring)."""

    def __init__(self, foot: str, schedule, pose, contact_threshold: float):
        self.foot = foot
        self.schedule = schedule
        self.active = True
        hold = schedule.footholds[foot][0]
        self.hold = hold
        self.anchor_position = pose.translation.copy()
        self.anchor_rotation = pose.rotation.copy()
        self.threshold = contact_threshold
        self.slip = 0.0
        self.slips: list[float] = []
        self.late = 0.0
        self.early = 0.0
        self._mu_value = 1.0
        self.last_hold = schedule.footholds[foot][-1]
        self.touchdown_time = -np.inf

    def copy(self) -> _FootState:
        """A copy sharing the schedule and its footholds (compared by identity)."""
        state = copy.copy(self)
        state.slips = list(self.slips)
        state.anchor_position = self.anchor_position.copy()
        state.anchor_rotation = self.anchor_rotation.copy()
        return state

    def _swing_at(self, time: float):
        for swing in self.schedule.swings:
            if swing.foot == self.foot and swing.start - 1e-9 <= time <= swing.end + 1e-9:
                return swing
        return None

    def update(self, time: float, pose, normal_force: float, fraction: float) -> None:
        planned = self.schedule.foothold_at(self.foot, time)
        touching = normal_force > self.threshold
        if self.active:
            if time > self.hold.end + 1e-9:
                self.active = False  # planned lift-off
                self.slips.append(self.slip)
            return
        target = planned
        if target is None:
            swing = self._swing_at(time)
            if swing is None or not touching:
                return
            if time < swing.end - fraction * swing.duration:
                return  # a scuff early in the swing
            target = swing.touch_down
            self.early = max(self.early, swing.end - time)
        elif not touching:
            self.late = max(self.late, time - target.start)
            return
        self.active = True
        self.hold = target
        self.touchdown_time = time
        self.anchor_position = pose.translation.copy()
        self.anchor_rotation = pose.rotation.copy()
        self.slip = 0.0

    def contact(self, time: float, unload_time: float, unload_force: float) -> FootContact:
        """The foot's contact for the controller.

        Its normal force is ramped down to 0 over the last ``unload_time`` [s] before a planned
        lift-off (``unload_force`` [N] per corner at the start of the ramp).
        """
        rotation = self.hold.rotation
        limit = INFINITY
        remaining = self.hold.end - time
        if self.active and remaining < unload_time and self.hold is not self.last_hold:
            limit = unload_force * max(remaining, 0.0) / unload_time
        return FootContact(self.active, rotation[:, 2], rotation[:, :2].T,
                           float(self._mu_value), self.anchor_position, self.anchor_rotation,
                           limit)

    def track_slip(self, pose) -> None:
        if self.active:
            normal = self.hold.rotation[:, 2]
            d = pose.translation - self.anchor_position
            d -= (d @ normal) * normal
            self.slip = max(self.slip, math.sqrt(float(d @ d)))


def _foot_mu(plan) -> dict:
    """μ of every contact name of the plan."""
    return {c["name"]: float(c["mu"]) for phase in plan.phases for c in phase["contacts"]}


def simulate(humanoid, plan, motion, boxes=None, dynamics=None,
             settings: SimulationSettings | None = None, progress: bool = False,
             sim_model: SimModel | None = None, replanner=None, *,
             snapshot_at: float | None = None,
             start: SimulationSnapshot | None = None) -> SimulationResult:
    """Simulate the walk ``motion`` (realizing ``plan``) in MuJoCo; see the module docstring.

    Args:
        humanoid: The :class:`~wholebody_cwc.Humanoid`.
        plan: The :class:`~wholebody_cwc.CentroidalPlan`.
        motion: The :class:`~wholebody_cwc.WholeBodyMotion` (the whole-body tracker's output).
        boxes: The terrain as :class:`~.model.GroundBox` es (None: flat floor at z = 0).
        dynamics: The motion's :class:`~wholebody_cwc.wholebody.dynamics.MotionDynamics`
            (None: computed).
        settings: :class:`SimulationSettings`.
        progress: Show a progress bar.
        sim_model: A model already built (must match ``settings.dt`` and friction).
        replanner: The :class:`~wholebody_cwc.planning.receding.RecedingHorizonPlanner` of
            ``plan`` (needed with ``settings.replanning``;
            :func:`~wholebody_cwc.walk.walk_replanner`).
        snapshot_at: Stop at the first step at or after this time [s] (on the motion's clock)
            and return the state there in ``result.snapshot`` (:class:`SimulationSnapshot`).
        start: Resume a run from its :class:`SimulationSnapshot` (same robot, motion, model
            and settings, but for the pushes after the snapshot, the duration and the stops):
            the result is that of the whole run from the motion's start (up to ProxQP's
            rounding, which also makes two whole runs differ: ~1e-5 in q after a walk).

    Returns:
        The :class:`SimulationResult`.

    Raises:
        InvalidInputError: mismatched robot, motion and plan, or bad settings.
    """
    mujoco = load_mujoco()
    import pinocchio as pin

    settings = settings or SimulationSettings()
    control_every = settings.steps(settings.control_period, "control_period")
    record_every = settings.steps(settings.record_period, "record_period")
    if settings.replanning is not None and (start is not None or snapshot_at is not None):
        raise InvalidInputError(
            "simulate: re-planning (settings.replanning) cannot resume from or stop at a "
            "snapshot (the snapshot does not hold the re-planner's state); simulate the walk "
            "from its start."
        )
    if start is not None:
        model_sim = start.sim_model
        start.check(settings, _fingerprint(humanoid, motion, model_sim), sim_model)
        reference = start.reference
    else:
        reference = WalkReference(humanoid, plan, motion, dynamics)
        model_sim = sim_model or build_sim_model(humanoid, boxes, settings.dt,
                                                 settings.friction_scale, settings.contact)
    loop_replanner = None
    if settings.replanning is not None:
        from .replanning import LoopReplanner

        loop_replanner = LoopReplanner(replanner, settings.replanning, humanoid, plan)
    mj, smap = model_sim.model, model_sim.state_map
    data = model_sim.make_data(motion.q[0], motion.v[0])
    controller = ControllerQP(humanoid, reference.torso, settings.gains)
    pmodel, pdata = controller.model, controller.data
    pin.framesForwardKinematics(pmodel, pdata, motion.q[0])
    mus = _foot_mu(plan)
    feet = []
    for i, foot in enumerate(FEET):
        state = _FootState(foot, reference.schedule, pdata.oMf[controller.sole_ids[i]],
                           settings.contact_threshold * controller.weight)
        feet.append(state)
    actuator_index = model_sim.actuator_joints - 6
    effort = model_sim.effort_limit
    duration = reference.duration if settings.duration is None else float(settings.duration)
    n_settle = int(round(settings.settle_time / settings.dt))
    n_steps = int(round(duration / settings.dt))
    t0 = float(motion.t[0])
    weight = controller.weight
    unload_force = weight / controller.k

    records = {key: [] for key in ("t", "q", "v", "tau", "foot_force", "foot_active",
                                   "foot_touching", "com")}
    com_dev = base_dev = com_dev_xy = 0.0
    com_dev_time = 0.0
    torque_ratio = friction_ratio = 0.0
    friction_time = torque_time = torque_joint = None
    fell, fall_time = False, None
    stopped_on_slip = stopped_on_deviation = False
    statuses: dict[str, int] = {}
    iterations = 0
    elapsed_before = 0.0
    tau = np.zeros(humanoid.nv - 6)
    foot_force = np.zeros((2, 3))
    touching = [False, False]
    q, v = motion.q[0].copy(), motion.v[0].copy()
    push_body = model_sim.root_body
    pushed = False
    first = -n_settle
    snapshot = None
    snapshot_step = (None if snapshot_at is None else
                     max(int(math.ceil((float(snapshot_at) - float(motion.t[0])) / settings.dt
                                       - 1e-9)), 0))
    if snapshot_step is not None and not (
            math.isfinite(float(snapshot_at)) and snapshot_step <= n_steps
            and (start is None or snapshot_step >= start.step)):
        raise InvalidInputError(
            f"simulate(snapshot_at={snapshot_at!r}): expected a time [s] within the simulated "
            f"span, {t0 if start is None else start.time:g} to {t0 + n_steps * settings.dt:g} s.")
    if start is not None:
        data, controller, feet, records, scalars, statuses, loop = start.restore()
        (com_dev, com_dev_time, com_dev_xy, base_dev, torque_ratio, torque_time, torque_joint,
         friction_ratio, friction_time, iterations, pushed, elapsed_before) = (
            scalars[name] for name in _LOOP_SCALARS)
        tau, foot_force, touching, q, v = (loop[name] for name in ("tau", "foot_force",
                                                                    "touching", "q", "v"))
        pdata = controller.data
        first = start.step

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_steps, desc=f"simulation ({humanoid.name})", unit="ms",
                   leave=False, mininterval=0.5)
    if start is None:
        # load the controller's compiled kernel (numba's disk cache) before the clock starts
        q, v = smap.to_pinocchio(data.qpos, data.qvel)
        controller.build(q, v, reference.at(t0), [
            state.contact(t0, settings.unload_time, unload_force) for state in feet])
    wall = _time.perf_counter()
    # the ground's force on a foot: the external force on its body (only the soles touch the
    # ground, and pushes act on the root), world axes
    foot_bodies = []
    for foot in FEET:
        bodies = {int(mj.geom_bodyid[g]) for g in model_sim.foot_geoms[foot]}
        if len(bodies) != 1:
            raise InvalidInputError(
                f"the {foot} foot's contact geoms lie on {len(bodies)} bodies; expected one "
                "(build the model with build_sim_model).")
        foot_bodies.append(bodies.pop())
    sole_ids = controller.sole_ids
    pushes = [(push.time, push.time + push.duration,
               np.asarray(push.impulse, float) / push.duration) for push in settings.pushes]
    dt = settings.dt
    for step in range(first, n_steps + 1):
        t = t0 + max(step, 0) * dt
        if step == snapshot_step:
            snapshot = SimulationSnapshot.capture(
                t, step, settings, _fingerprint(humanoid, motion, model_sim), model_sim,
                reference, data, controller, feet, records,
                {**{name: value for name, value in locals().items() if name in _LOOP_SCALARS},
                 "elapsed_before": elapsed_before + _time.perf_counter() - wall},
                statuses, {"tau": tau, "foot_force": foot_force, "touching": touching,
                           "q": q, "v": v})
            break
        control = step % control_every == 0
        record = step >= 0 and step % record_every == 0
        if control or record:
            mujoco.mj_rnePostConstraint(mj, data)  # cfrc_ext: the contact forces on the bodies
            foot_force = data.cfrc_ext[foot_bodies, 3:]
            q, v = smap.to_pinocchio(data.qpos, data.qvel)
        if control:
            controller.kinematics(q, v)
            for i, state in enumerate(feet):
                pose = pdata.oMf[sole_ids[i]]
                normal_force = float(foot_force[i] @ state.hold.rotation[:, 2])
                touching[i] = normal_force > state.threshold
                state.update(t, pose, normal_force, settings.early_contact_fraction)
                state._mu_value = mus.get(state.hold.name, 1.0)
                state.track_slip(pose)
            ref = _swing_reference(reference.at(t, reuse=True), feet, t, settings)
            if loop_replanner is not None and step >= 0:
                loop_replanner.step(t, q, v, ref)  # the newest plan's centroidal references
            out = controller.step(q, v, ref, [
                state.contact(t, settings.unload_time, unload_force) for state in feet],
                update_kinematics=False)
            tau = out.tau
            statuses[out.status] = statuses.get(out.status, 0) + 1
            iterations += out.iterations
            data.ctrl[:] = tau[actuator_index]
            com = controller.com
            offset = com - ref.com
            deviation = float(np.sqrt(offset @ offset))
            if deviation > com_dev:
                com_dev, com_dev_time = deviation, t
            deviation_xy = math.hypot(offset[0], offset[1])
            com_dev_xy = max(com_dev_xy, deviation_xy)
            if (settings.stop_com_deviation is not None
                    and deviation_xy > settings.stop_com_deviation):
                stopped_on_deviation = True
            offset = q[:3] - ref.base_position
            base_dev = max(base_dev, float(np.sqrt(offset @ offset)))
            for i, state in enumerate(feet):
                if not state.active or t - state.touchdown_time < settings.impact_time:
                    continue
                normal = state.hold.rotation[:, 2]
                fn = float(foot_force[i] @ normal)
                if fn > 0.05 * weight:
                    tangential = foot_force[i] - fn * normal
                    ft = float(np.sqrt(tangential @ tangential))
                    ratio = ft / fn / (state._mu_value * settings.friction_scale)
                    if ratio > friction_ratio:
                        friction_ratio, friction_time = ratio, t
            planned, distance = ref.com, deviation
            if loop_replanner is not None and step >= 0:  # judged against the nominal plan
                planned = loop_replanner.nominal_com
                distance = float(np.linalg.norm(com - planned))
            if com[2] < planned[2] - settings.fall_drop or distance > settings.fall_distance:
                fell, fall_time = True, t
            if settings.stop_slip is not None and any(
                    state.active and state.slip > settings.stop_slip for state in feet):
                stopped_on_slip = True
        stopped = stopped_on_slip or stopped_on_deviation
        if record or ((fell or stopped) and step >= 0):
            records["t"].append(t)
            records["q"].append(q)
            records["v"].append(v)
            records["tau"].append(tau.copy())
            records["foot_force"].append(foot_force)
            records["foot_active"].append([s.active for s in feet])
            records["foot_touching"].append(list(touching))
            records["com"].append(controller.com.copy())
        if fell or stopped or step == n_steps:
            break
        if step < 0:
            com_dev = base_dev = friction_ratio = com_dev_xy = 0.0
            for i, state in enumerate(feet):
                state.slip = 0.0
                state.anchor_position = pdata.oMf[sole_ids[i]].translation.copy()
        # ---- pushes
        if pushes:
            force = np.zeros(3)
            for start, end, value in pushes:
                if start <= t < end:
                    force += value
            if pushed or force.any():
                data.xfrc_applied[push_body, :3] = force
                pushed = bool(force.any())
        mujoco.mj_step(mj, data)
        if control:
            ratios = np.abs(data.actuator_force) / effort
            worst = int(np.argmax(ratios))
            if ratios[worst] > torque_ratio:
                torque_ratio, torque_time, torque_joint = float(ratios[worst]), t, worst
        if bar is not None and step % 100 == 0:
            bar.update(100)
    elapsed = elapsed_before + _time.perf_counter() - wall
    if bar is not None:
        bar.close()
    for state in feet:
        if state.active:
            state.slips.append(state.slip)
    slips = {foot: max(state.slips, default=0.0) for foot, state in zip(FEET, feet, strict=True)}
    simulated = records["t"][-1] - t0 if records["t"] else 0.0
    metrics = {
        "fell": fell,
        "fall_time_s": fall_time,
        "stopped_on_slip": stopped_on_slip,
        "stopped_on_deviation": stopped_on_deviation,
        "simulated_s": simulated,
        "duration_s": duration,
        "com_deviation_max_m": com_dev,
        "com_deviation_horizontal_max_m": com_dev_xy,
        "com_deviation_time_s": com_dev_time,
        "base_deviation_max_m": base_dev,
        "stance_slip_max_m": max(slips.values()),
        "stance_slip_m": slips,
        "stance_slips_m": {foot: state.slips for foot, state in zip(FEET, feet, strict=True)},
        "torque_ratio_max": torque_ratio,
        "torque_ratio_time_s": torque_time,
        "torque_ratio_joint": None if torque_joint is None else
        motion.joint_names[int(model_sim.actuator_joints[torque_joint]) - 6],
        "friction_ratio_max": friction_ratio,
        "friction_ratio_time_s": friction_time,
        "late_touchdown_max_s": max(state.late for state in feet),
        "early_touchdown_max_s": max(state.early for state in feet),
        "real_time_factor": simulated / elapsed if elapsed > 0 else float("inf"),
        "wall_time_s": elapsed,
        "settings": {**{k: v for k, v in asdict(settings).items() if k not in (
                         "gains", "pushes", "replanning")},
                     "replanning": (None if settings.replanning is None
                                    else asdict(settings.replanning)),
                     "contact": asdict(settings.contact),
                     "pushes": [asdict(p) for p in settings.pushes],
                     "gains": asdict(settings.gains)},
        "controller": {"solver": "proxsuite.proxqp.dense (warm-started)",
                       "solves": controller.solves, "iterations": iterations,
                       "cold_restarts": controller.cold_restarts,
                       "relaxed_joint_limits": controller.relaxed_limits,
                       "status_counts": statuses,
                       "variables": controller.n, "equalities": controller.n_eq,
                       "inequalities": controller.n_in},
    }
    if loop_replanner is not None:
        metrics["replan"] = loop_replanner.summary()
    return SimulationResult(
        robot=humanoid.name, joint_names=list(motion.joint_names),
        t=np.array(records["t"]), q=np.array(records["q"]), v=np.array(records["v"]),
        tau=np.array(records["tau"]), foot_force=np.array(records["foot_force"]),
        foot_active=np.array(records["foot_active"], bool),
        foot_touching=np.array(records["foot_touching"], bool), com=np.array(records["com"]),
        metrics=metrics, snapshot=snapshot,
    )


#: A swing between footholds whose heights differ by more than this is a step [m].
STEP_HEIGHT = 0.01


def _swing_bump(swing, time: float, settings) -> tuple[float, float, float]:
    """Height [m], rate [m/s] and acceleration [m/s^2] of the swing sole's extra clearance.

    ``h sin²(π s^k)``, ``s = (t - t_0) / T``: zero height and rate at lift-off and touchdown,
    the peak at ``s = 0.5^(1/k)``. On level ground ``h`` = ``swing_clearance``, ``k = 1``; on a
    step of height Δz, ``h`` grows by ``step_clearance |Δz|`` and ``k`` puts the peak at
    ``step_swing_peak`` (late: the foot is still high when its heel leaves the block's edge).
    """
    height = settings.swing_clearance
    exponent = 1.0
    step = abs(float(swing.touch_down.position[2] - swing.lift_off.position[2]))
    if step > STEP_HEIGHT:
        height += settings.step_clearance * step
        exponent = math.log(0.5) / math.log(settings.step_swing_peak)
    if height <= 0:
        return 0.0, 0.0, 0.0
    duration = swing.duration
    phase = min(max((time - swing.start) / duration, 0.0), 1.0)
    if phase <= 0.0 or phase >= 1.0:
        return 0.0, 0.0, 0.0
    k = exponent
    u = phase**k
    angle = 2.0 * math.pi * u
    value = 0.5 * (1.0 - math.cos(angle))  # sin²(π u)
    du = k * phase ** (k - 1.0)
    ddu = k * (k - 1.0) * phase ** (k - 2.0) if k != 1.0 else 0.0
    first = math.pi * math.sin(angle) * du  # d/ds
    second = math.pi * math.sin(angle) * ddu + 2.0 * math.pi**2 * math.cos(angle) * du * du
    return height * value, height * first / duration, height * second / duration**2


def _swing_reference(ref, feet, time: float, settings):
    """The swing soles' references, adjusted (in place).

    * during a planned swing: the motion's sole raised along world z by :func:`_swing_bump`;
    * a late foot (not on the ground at its planned touchdown): its reference moves on along the
      surface normal into the ground at ``late_descent_speed`` [m/s].
    """
    speed = settings.late_descent_speed
    for i, state in enumerate(feet):
        if state.active:
            continue
        hold = state.schedule.foothold_at(state.foot, time)
        if hold is None:
            swing = state._swing_at(time)
            if swing is None:
                continue
            height, rate, acceleration = _swing_bump(swing, time, settings)
            ref.sole_position[i, 2] += height
            ref.sole_velocity[i, 2] += rate
            ref.sole_acceleration[i, 2] += acceleration
            continue
        normal = hold.rotation[:, 2]
        late = time - hold.start
        ref.sole_position[i] = hold.position - speed * late * normal
        ref.sole_rotation[i] = hold.rotation
        ref.sole_velocity[i] = np.r_[-speed * normal, 0.0, 0.0, 0.0]
        ref.sole_acceleration[i] = 0.0
    return ref
