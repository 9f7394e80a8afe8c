"""The main job: footsteps on a terrain → centroidal plan → whole-body motion → animation.

:func:`run_walk` is what ``wholebody-cwc walk`` runs. It writes ``plan.json`` (the plan file),
``motion.npz`` (and ``motion.csv``), ``walk.html`` (offline Meshcat animation) and
``figures/*.png`` to the output folder and returns every intermediate result with the time each
stage took.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .contact.schedule import ContactSchedule, GaitTiming
from .exceptions import InvalidInputError
from .fileio import OutputFolder, check_output_folder
from .planning.planner import CwcPlanner, region_of_kind
from .planning.problem import BoundaryConditions
from .planning.weights import CwcWeights
from .robot.humanoid import Humanoid

TERRAINS = ("flat", "tilted", "stairs")
#: Nominal CoM height of Talos [m], the robot the paper-size terrains are made for.
TALOS_COM_HEIGHT = 0.877
PLANNERS = ("cwc", "zmp")
#: Default number of footsteps on flat ground (the tilted course and the stairs use all theirs).
DEFAULT_FLAT_STEPS = 6
#: Files a walk writes into its output folder (an earlier walk's files not written again are
#: removed when a walk commits, e.g. ``walk.html`` after ``--no-html``).
#: c_k of the walk's momentum re-plans (the linearized k̇_G's change): the plan's k̇ is then one
#: the whole body can follow at the touchdowns (docs/whole_body.md).
WALK_MOMENTUM_RATE_CHANGE = 0.1
#: c_s of the walk's momentum re-plans: holds the plan's k_G to the momentum the body makes by
#: itself (docs/whole_body.md).
WALK_MOMENTUM_WEIGHT = 30.0
#: Momentum-task weight of the tracker on ZMP plans (TrackingWeights.momentum is 5e5).
ZMP_MOMENTUM_WEIGHT = 5e4
WALK_FILES = ("plan.json", "motion.npz", "motion.csv", "walk.html", "figures/*.png",
              "terrain.json", "sim.npz", "sim.json")


@dataclass
class WalkResult:
    """Everything a walk produced.

    Attributes:
        robot: The humanoid.
        terrain: The terrain.
        schedule: Contact schedule.
        plan: Centroidal plan.
        evaluation: Contact forces and friction check of the plan (TrajectoryEvaluation).
        motion: Whole-body motion (WholeBodyMotion).
        report: Pinocchio consistency report of the motion against the plan.
        paths: Written files by kind.
        stage_times: Wall time of every stage [s].
        warnings: Low-margin warnings of the plan (one line a phase; empty when none).
        dynamics: What the motion needs (momentum, wrench, own CWC margin, torques;
            :class:`~wholebody_cwc.wholebody.dynamics.MotionDynamics`), or None.
        simulation: The motion executed in MuJoCo
            (:class:`~wholebody_cwc.sim.simulation.SimulationResult`), or None.
    """

    robot: Humanoid
    terrain: object
    schedule: ContactSchedule
    plan: object
    evaluation: object
    motion: object
    report: object
    paths: dict = field(default_factory=dict)
    stage_times: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    dynamics: object = None
    simulation: object = None

    def summary(self) -> str:
        """Short text: knots, solve time, margin, friction, tracking errors, stage times."""
        plan, ev, rep = self.plan, self.evaluation, self.report
        violations = int(np.count_nonzero(ev.friction_violation))
        lines = [
            f"robot {self.robot.name}, terrain {getattr(self.terrain, 'name', '?')}, "
            f"planner {plan.planner}: {plan.n_knots} knots, {len(plan.phases)} phases, "
            f"{plan.duration:.2f} s",
            f"  solve      {plan.solver['name']} {plan.solver['status']} in "
            f"{plan.solver['solve_time_s']:.3f} s",
            f"  margin     min {plan.margin.min():.2f}, mean {plan.margin.mean():.2f} (eq. 8)",
            f"  friction   {violations} knots with a force outside its friction cone",
            f"  tracking   CoM max {rep.com_error_max * 1e3:.3f} mm, stance soles max "
            f"{rep.stance_position_error_max * 1e3:.3f} mm / {rep.stance_angle_error_max:.3f} deg, "
            f"k_G RMS error {rep.momentum_error_rms:.3f} kg m^2/s",
            *([f"  whole-body {self.dynamics.summary_line()}"] if self.dynamics else []),
            *([f"  {self.simulation.verdict()}"] if self.simulation else []),
            "  stages     " + ", ".join(f"{k} {v:.2f} s" for k, v in self.stage_times.items()),
        ]
        lines[3:3] = [f"  WARNING    low margin: {line}" for line in self.warnings]
        if self.paths:
            lines.append("  wrote      " + ", ".join(str(p) for p in self.paths.values()))
        return "\n".join(lines)


#: The paper's tilted course (:meth:`Terrain.tilted_course` defaults: 0.4 m blocks, 0.15 m layers,
#: 15 deg tilts) is sized for Talos: nominal CoM height 0.877 m, ankle roll range ±30 deg.
PAPER_COURSE_COM_HEIGHT = 0.877
PAPER_COURSE_TILT_DEG = 15.0
#: Measured tilted courses of the registry robots: name → (scale of the paper course's lengths,
#: tilt [deg]); see :func:`tilted_course_size` for how G1's was found.
MEASURED_TILTED_COURSES = {"talos": (1.0, 15.0), "g1": (0.5, 3.0)}


def ankle_roll_limit_deg(robot: Humanoid) -> float | None:
    """Smallest ankle-roll limit of the robot's two legs [deg] (None if it has no ankle roll).

    The ankle-roll joint of a leg: the 1-DoF joint closest to the sole (on the sole frame's
    kinematic chain) whose axis, at the nominal posture, lies within 25 deg of the sole's x axis.
    Its limit is the smaller of ``-lower`` and ``upper``.
    """
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    q = robot.q_nominal
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    limits = []
    for foot in ("left", "right"):
        frame = robot.frame_id(robot.sole_frame(foot))
        sole_x = data.oMf[frame].rotation[:, 0]
        for joint in reversed(list(model.supports[model.frames[frame].parentJoint])):
            if model.joints[joint].nq != 1 or model.joints[joint].nv != 1:
                continue
            jacobian = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
            axis = jacobian[3:, model.joints[joint].idx_v]
            norm = float(np.linalg.norm(axis))
            if norm > 0 and abs(axis @ sole_x) > np.cos(np.radians(25.0)) * norm:
                index = model.joints[joint].idx_q
                limits.append(
                    min(-model.lowerPositionLimit[index], model.upperPositionLimit[index])
                )
                break
    return float(np.degrees(min(limits))) if limits else None


def tilted_course_size(robot: Humanoid | None) -> tuple[float, float]:
    """``(scale, tilt_deg)`` of the tilted course for ``robot``.

    The course's lengths (block size, layer height, start, drawn block thickness) are the paper's
    times ``scale``; every face is tilted by ``tilt_deg``.

    * Talos (and ``robot=None``): the paper's course, ``(1.0, 15.0)``.
    * Other robots not in :data:`MEASURED_TILTED_COURSES`, a first guess: sizes scaled by the
      nominal CoM height ratio ``h / 0.877`` (at most 1, to the hundredth) and the tilt at most
      half the robot's ankle-roll range (Talos: 15 deg of ±30 deg), the paper's 15 deg otherwise.
    * G1 (h = 0.676 m, legs ~0.6 m, ankle roll ±15 deg, 0.17 x 0.05 m soles), measured:
      ``(0.5, 3.0)``: 0.2 m blocks, 0.075 m layers, 3 deg tilts. On the first-guess course
      (scale 0.77: 0.31 m blocks, 0.116 m layers, 7.5 deg) the stance soles' kinematic CoM
      regions do not intersect in the double supports between rows (phase 2: 0.9 mm thin;
      phases 10 and 14: 19 and 30 mm apart): G1's nominal legs are nearly straight (hip-ankle
      0.628 m of at most 0.656 m; Talos 0.641 of 0.705 m), so its CoM reach is ~0.6 of Talos's,
      not 0.77. At scale 0.6 (0.24 m blocks) they intersect only from ~5 deg on, and the plans
      track 6 mm (7.5 deg) to 18 mm (10 deg) off, or not at all (15 deg: infeasible IK step in
      phase 7). At scale 0.5 (0.2 m blocks; the smallest square the sole fits on with 1 cm
      margins is 0.19 m) the regions are at least 15 mm thick at any tilt, and the CWC plan
      (``kinematic`` region) tracks within 0.4 mm up to 3.5 deg, 0.85 mm at 4 deg, 1.2-1.4 mm at
      5 deg, ~11 mm at 7.5 deg (scale 0.55 at 3 deg: 1.2 mm). So the limit is not the ankle-roll
      range but the tracking of the plan's angular momentum: on tilted soles the CWC plan needs
      more of it (|k_G| up to 10 kg m^2/s at 7.5 deg, 2 on flat blocks), which the 100 Hz
      whole-body tracker reproduces only with abrupt arm and waist motion whose linearization
      errors exceed 1 mm (without the momentum task, scale 0.6 at 15 deg tracks within 0.2 mm;
      at 400 Hz, 7.5 deg within 0.6 mm). 3 deg keeps a margin to the bar.
    """
    if robot is None:
        return MEASURED_TILTED_COURSES["talos"]
    if robot.name in MEASURED_TILTED_COURSES:
        return MEASURED_TILTED_COURSES[robot.name]
    scale = min(1.0, round(robot.nominal_com_height / PAPER_COURSE_COM_HEIGHT, 2))
    roll = ankle_roll_limit_deg(robot)
    tilt = PAPER_COURSE_TILT_DEG
    if roll is not None:
        tilt = min(tilt, round(0.5 * roll, 1))
    return scale, tilt


def make_terrain(name: str, robot: Humanoid | str | None = None):
    """Terrain by name: ``flat`` (μ = 1), ``tilted`` (μ = 0.4), ``stairs``.

    ``stairs`` are 0.15 m rises and 0.3 m treads (Talos); for a smaller robot (nominal CoM height
    h < 0.877 m) the rises are ``0.85 * 0.15 * h / 0.877`` m and the treads
    ``max(0.3 h / 0.877, sole length + 0.08)`` m (G1: 0.098 x 0.25 m, measured to track within
    0.1 mm; its 0.15 m rises are infeasible).

    ``tilted`` is the paper's course (Talos-size) scaled to ``robot`` by
    :func:`tilted_course_size` (``robot=None``: the paper's course): block size, layer height,
    start and block thickness times the scale, faces tilted by the robot's tilt (G1: 0.2 m blocks,
    0.075 m layers, 3 deg). Friction, rows and levels are the paper's.
    """
    from .contact.terrain import Terrain

    if name == "flat":
        return Terrain.flat(mu=1.0)
    if name == "tilted":
        if isinstance(robot, str):
            robot = Humanoid.from_name(robot)
        scale, tilt = tilted_course_size(robot)
        if scale == 1.0 and tilt == PAPER_COURSE_TILT_DEG:
            return Terrain.tilted_course()
        return Terrain.tilted_course(
            block_size=0.4 * scale,
            layer_height=0.15 * scale,
            start_x=0.2 * scale,
            block_thickness=0.15 * scale,
            tilt_deg=tilt,
        )
    if name == "stairs":
        if robot is None:
            return Terrain.stairs()
        if isinstance(robot, str):
            robot = Humanoid.from_name(robot)
        scale = min(1.0, robot.nominal_com_height / TALOS_COM_HEIGHT)
        if scale == 1.0:
            return Terrain.stairs()
        # smaller robots: lower rises, treads still 8 cm longer than the sole (G1: 0.098 x 0.25 m)
        run = max(0.3 * scale, robot.description.sole_length + 0.08)
        return Terrain.stairs(rise=round(0.15 * scale * 0.85, 3), run=round(run, 3))
    raise InvalidInputError(f"unknown terrain {name!r}; choose one of {', '.join(TERRAINS)}.")


def _timing(terrain_name: str) -> GaitTiming:
    if terrain_name == "flat":
        return GaitTiming()
    # slower steps on blocks and stairs (as paper-tilted)
    return GaitTiming(
        dt=0.025,
        initial_double_support=1.0,
        single_support=0.9,
        double_support=0.45,
        final_double_support=1.0,
    )


def walk_schedule(terrain: str, robot: Humanoid, steps: int | None = None):
    """The walk's terrain, initial soles and contact schedule: ``(terrain, left, right, schedule)``.

    Footsteps from :func:`footstep_plan.footsteps_for_terrain` on :func:`make_terrain`'s course,
    timed by the terrain's gait (slower steps on blocks and stairs); ``steps`` footsteps (None:
    6 on flat ground, every foothold elsewhere).
    """
    from .contact.footsteps import footsteps_for_terrain

    ground = make_terrain(terrain, robot)
    if steps is None and terrain == "flat":
        steps = DEFAULT_FLAT_STEPS
    left, right, footsteps = footsteps_for_terrain(ground, robot, steps)
    return ground, left, right, ContactSchedule.from_footsteps(
        left, right, footsteps, _timing(terrain)
    )


def builtin_course_tilts(robot: Humanoid) -> list[tuple[str, np.ndarray]]:
    """The distinct ``(foot, tilt)`` of the tilted soles of every built-in course.

    What ``wholebody-cwc regions`` explores and caches next to the flat polytopes, so planning the
    built-in courses explores nothing (:func:`~wholebody_cwc.regions.derived.derived_regions`).
    """
    from .regions.derived import TILT_MATCH_TOLERANCE, schedule_tilts

    out: list[tuple[str, np.ndarray]] = []
    for terrain in TERRAINS:
        for foot, tilt in schedule_tilts(walk_schedule(terrain, robot)[3]):
            if not any(
                f == foot and np.max(np.abs(t - tilt)) <= TILT_MATCH_TOLERANCE for f, t in out
            ):
                out.append((foot, tilt))
    return out


#: Friction-pyramid edges of a walk whose soles are all level: the paper's square pyramid.
LEVEL_FRICTION_EDGES = 4
#: Friction-pyramid edges of a walk with a tilted sole (the tangential load of a tilted stance
#: is where the square pyramid's ``mu/√2`` costs margin; docs/whole_body.md).
TILTED_FRICTION_EDGES = 8


def default_friction_edges(schedule: ContactSchedule) -> int:
    """The walk's default friction-pyramid edges for ``schedule``.

    :data:`TILTED_FRICTION_EDGES` (8) if any stance sole's normal is off the vertical (a stance
    on a tilted face needs tangential force to hold the robot against gravity: on a 15 deg face
    with mu = 0.4 the 4-edge pyramid's ``mu/√2 = 0.283`` leaves 0.015 of the normal force
    against ``tan 15° = 0.268``, and Talos's plan kept a margin of 7.6 where 8 edges give
    17.8), else :data:`LEVEL_FRICTION_EDGES` (4, the paper's).
    """
    tilted = any(contact.is_tilted for phase in schedule.phases for contact in phase.contacts)
    return TILTED_FRICTION_EDGES if tilted else LEVEL_FRICTION_EDGES


def walk_replanner(humanoid, plan, terrain: str, steps: int | None, region: str = "derived",
                   objective: str = "robust", replanning=None):
    """The :class:`RecedingHorizonPlanner` of a built-in walk's plan (as ``run_walk`` plans it).

    Rebuilds the walk's :class:`~wholebody_cwc.CwcPlanner` (the schedule of
    :func:`walk_schedule`, the CoM regions, the objective) and checks that
    ``plan`` is on its schedule.

    Args:
        humanoid: The :class:`~wholebody_cwc.Humanoid`.
        plan: The walk's CWC :class:`~wholebody_cwc.CentroidalPlan` (e.g. from ``plan.json``).
        terrain: The built-in terrain (``flat``, ``tilted``, ``stairs``).
        steps: Footsteps (None: the terrain's default).
        region: CoM region kind (polytopes: ``derived`` or ``paper-box``).
        objective: ``robust`` or ``paper``.
        replanning: The :class:`~.sim.replanning.Replanning` settings (horizon, terminal,
            momentum bound; None: the defaults).

    Raises:
        InvalidInputError: a ZMP plan, or a plan that is not on the walk's schedule.
    """
    from .planning.receding import RecedingHorizonPlanner
    from .sim.replanning import Replanning
    from .wholebody.dynamics import plan_pyramid

    replanning = replanning or Replanning()
    if getattr(plan, "planner", None) != "cwc":
        raise InvalidInputError(
            f"plan of planner {getattr(plan, 'planner', None)!r}; re-planning needs a CWC plan "
            "(the ZMP baseline has no receding-horizon re-planner): use a cwc walk.")
    _, _, _, schedule = walk_schedule(terrain, humanoid, steps)
    if schedule.n_knots != plan.n_knots or not np.allclose(schedule.t, plan.t):
        raise InvalidInputError(
            f"the {terrain} walk of {steps} steps has {schedule.n_knots} knots, the plan "
            f"{plan.n_knots}; give the terrain and steps the plan was made for.")
    n_edges, kind = plan_pyramid(plan)  # the plan's friction pyramid (8 edges on tilted soles)
    planner = CwcPlanner(schedule, humanoid.mass, humanoid.name,
                         regions=region_of_kind(region, "derived"),
                         nominal_com_height=humanoid.nominal_com_height, objective=objective,
                         margin_lower_bound=plan.extra.get("margin_lower_bound", 0.0),
                         n_edges=n_edges, pyramid=kind)
    return RecedingHorizonPlanner(planner, plan, replanning.horizon,
                                  terminal=replanning.terminal,
                                  momentum_bound=replanning.momentum_bound)


def walk_plan_weights(objective: str = "robust", momentum_passes: int = 1):
    """The walk's CWC weights: ``(first plan, momentum re-plans)`` (:class:`CwcWeights`).

    The first plan is the default robust one (its smallest margin is then the re-plans' floor,
    so the walk keeps the margins of docs/formulation.md's table); with the robust objective
    the momentum re-plans also smooth the linearized k̇_G (c_k =
    :data:`WALK_MOMENTUM_RATE_CHANGE`) and weigh the momentum term by
    :data:`WALK_MOMENTUM_WEIGHT`. Otherwise both are ``CwcWeights.defaults(objective)``.
    """
    weights = CwcWeights.defaults(objective)
    if objective != "robust" or not momentum_passes:
        return weights, weights
    return weights, replace(weights, momentum_rate_change=WALK_MOMENTUM_RATE_CHANGE,
                            momentum=WALK_MOMENTUM_WEIGHT)


def run_walk(
    robot: str | Humanoid = "talos",
    terrain: str = "flat",
    steps: int | None = None,
    planner: str = "cwc",
    region: str | None = None,
    solver: str | None = None,
    out: str | Path | None = "out/walk",
    html: bool = True,
    progress: bool = True,
    objective: str = "robust",
    margin_floor: float = 0.0,
    warn_margin: float | None = None,
    footsteps=None,
    command: list[str] | None = None,
    momentum_passes: int = 1,
    simulate: bool = False,
    sim_settings=None,
    friction_edges: int | None = None,
    com_height_floor: float | None = None,
) -> WalkResult:
    """Plan and track a walk, and write its files.

    Args:
        robot: Registry name (``talos``, ``g1``) or a :class:`Humanoid`.
        terrain: ``flat``, ``tilted`` (scaled to the robot, see :func:`make_terrain`) or
            ``stairs``.
        steps: Number of footsteps (flat default 6; other terrains: all their footholds).
        planner: ``cwc`` or ``zmp``.
        region: CoM region of the CWC planner (a name of ``planner.REGION_NAMES``, or
            ``polytope`` / ``ellipsoid``: that kind of the default region); None: ``derived``
            (the robot's kinematic CoM region ∩ a gait box) on every course.
        solver: QP backend of the CWC planner (None: its default for the region kind).
        objective: ``robust`` (default: the smallest margin first, a centred, level, calm CoM)
            or ``paper`` (eq. 23 exactly); see :class:`~wholebody_cwc.CwcWeights`.
        margin_floor: ε_min [wrench norm] every knot of the CWC plan must reach (0: the CWC
            criterion, eq. 4); an unreachable floor raises :class:`PlanningError` naming the
            phase.
        warn_margin: Margin at or below which the plan's knots are reported in
            ``result.warnings`` (None: 1 % of the robot's weight m|g| [N]).
        footsteps: The user's course instead of a built-in terrain: a course file path (TOML or
            JSON: terrain surfaces, footsteps, friction, per-step durations; docs/terrain.md)
            or a :class:`~wholebody_cwc.contact.course.Course`. ``terrain`` and ``steps`` are
            then not used (``steps`` must stay None).
        friction_edges: Edges n_e of each contact point's linearized friction cone (Fig. 2;
            the inner pyramid, >= 3): the CWC's generators and the margins of either planner.
            None (default): :func:`default_friction_edges`, 4 (the paper's square pyramid,
            ``mu/√2`` along the sole's axes) where every sole is level, 8 (``0.92 mu`` in every
            direction, twice the generators) on a course with a tilted sole.
        com_height_floor: The CWC plan's CoM at least this fraction of the nominal CoM height
            above the mean stance-sole height (:class:`CwcPlanner`; e.g. 0.9 keeps Talos out of
            a deep squat on the stairs for 4 % of the smallest margin). None: the kinematics
            alone.
        momentum_passes: CWC re-plans about the momentum the body makes by itself
            (:func:`~wholebody_cwc.momentum_consistent_plan`; 0: the plain plan, whose k_G the
            whole body does not realize). With ``objective="robust"`` the walk's plans also
            the re-plans smooth k̇_G (``momentum_rate_change`` =
            :data:`WALK_MOMENTUM_RATE_CHANGE`) and weigh the momentum term more (``momentum`` =
            :data:`WALK_MOMENTUM_WEIGHT`), keeping the first plan's smallest margin as a floor
            (:func:`walk_plan_weights`).
        out: Output folder, or None to write nothing.
        html: Write the Meshcat animation (loads meshes, the slowest stage).
        progress: Progress bar over the tracking.
        command: Command recorded in the manifest and the files' provenance (default
            ``sys.argv``).
        simulate: Execute the motion in MuJoCo with the inverse-dynamics controller
            (:func:`wholebody_cwc.sim.simulate`) and write ``sim.npz`` / ``sim.json`` (the
            command ``wholebody-cwc walk`` does by default; ``--no-sim`` skips it).
        sim_settings: :class:`~wholebody_cwc.sim.SimulationSettings` (None: defaults).

    The output folder is written as a unit (:class:`~wholebody_cwc.fileio.OutputFolder`):
    the files appear, with ``manifest.json`` last, only when the whole walk succeeded; a failed
    or interrupted walk leaves the folder as it was. A second walk into a folder that a running
    walk is writing refuses at once.

    Returns:
        A :class:`WalkResult`.

    Raises:
        OutputPathError: ``out`` cannot be written (checked before any work).
        InvalidInputError: an unknown robot, terrain, planner, region or a bad ``steps``.
    """
    from .planning.evaluation import evaluate_plan
    from .planning.zmp_baseline import plan_zmp
    from .wholebody.natural_momentum import momentum_consistent_plan
    from .wholebody.tracker import TrackingWeights, track_plan

    if planner not in PLANNERS:
        raise InvalidInputError(
            f"planner = {planner!r}; choose one of {', '.join(PLANNERS)}."
        )
    if not isinstance(terrain, str) or terrain not in TERRAINS:
        raise InvalidInputError(f"terrain = {terrain!r}; choose one of {', '.join(TERRAINS)}.")
    if steps is not None and (
        isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1
    ):
        raise InvalidInputError(
            f"steps = {steps!r}; expected a whole number of footsteps >= 1 (or None: the "
            "terrain's default)."
        )
    if out is not None:
        out = check_output_folder(out)
    times: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        times[name] = times.get(name, 0.0) + now - clock
        clock = now

    humanoid = robot if isinstance(robot, Humanoid) else Humanoid.from_name(robot)
    if footsteps is not None:
        from .contact.course import Course, load_course
        from .contact.terrain import Terrain

        if steps is not None:
            raise InvalidInputError(
                f"steps = {steps} with a course file: the file gives the footsteps; drop steps."
            )
        course = footsteps if isinstance(footsteps, Course) else load_course(footsteps, humanoid)
        schedule = course.schedule()
        left, right = course.initial_left, course.initial_right
        ground = course.terrain or Terrain.flat()
    else:
        ground, left, right, schedule = walk_schedule(terrain, humanoid, steps)
    initial_com = humanoid.nominal_com_over(left, right)
    if friction_edges is None:
        friction_edges = default_friction_edges(schedule)
    elif isinstance(friction_edges, bool) or not isinstance(friction_edges, (int, np.integer)) \
            or friction_edges < 3:
        raise InvalidInputError(
            f"friction_edges = {friction_edges!r}; expected a whole number >= 3 (4: the paper's "
            "square pyramid, 8 for tilted soles) or None (4 on level soles, 8 if one is tilted)."
        )
    lap("loading")

    default_region = "derived"
    region = region_of_kind(region or default_region, default_region)
    warnings = []
    if planner == "cwc":
        cwc = CwcPlanner(
            schedule,
            humanoid.mass,
            humanoid.name,
            regions=region,
            nominal_com_height=humanoid.nominal_com_height,
            objective=objective,
            margin_lower_bound=margin_floor,
            n_edges=friction_edges,
            com_height_floor=com_height_floor,
        )
        lap("cones")
        # the walk ends at rest, centred over the final stance at the nominal CoM height
        final_com = schedule.phases[-1].support_center + [0.0, 0.0, humanoid.nominal_com_height]
        if not cwc.regions[-1].contains(final_com, 0.0):
            final_com = None  # outside the last phase's region: left free
        weights, replan_weights = walk_plan_weights(objective, momentum_passes)
        boundary = BoundaryConditions(initial_com=initial_com, final_com=final_com)
        plan = cwc.plan(boundary, weights=weights, solver=solver)
        if momentum_passes:
            lap("solve")
            plan = momentum_consistent_plan(
                cwc, humanoid, boundary, weights=weights, solver=solver, passes=momentum_passes,
                replan_weights=replan_weights, first_plan=plan,
            )
            lap("momentum re-plan")
        warnings = cwc.low_margin_warnings(plan, warn_margin)
    else:
        plan = plan_zmp(
            schedule,
            humanoid.mass,
            humanoid.nominal_com_height,
            humanoid.name,
            initial_com=initial_com,
            n_edges=friction_edges,
        )
    lap("solve")
    evaluation = evaluate_plan(plan)
    lap("evaluation")
    # a ZMP plan does not plan k_G (it is 0 by construction): tracking that hard only makes the
    # arms cancel the legs' momentum (Talos arm_left_2_joint 1.47x its limit at 5e5)
    tracking = TrackingWeights(momentum=ZMP_MOMENTUM_WEIGHT) if planner == "zmp" else None
    motion = track_plan(humanoid, plan, weights=tracking, progress=progress)
    report = motion.consistency_report(humanoid, plan)
    lap("tracking")
    dynamics = motion.dynamics(humanoid, plan)
    lap("dynamics")
    from .sim.model import ground_boxes

    boxes = ground_boxes(ground, min(c.mu for p in schedule.phases for c in p.contacts))
    simulation = None
    if simulate:
        from .sim.simulation import simulate as run_simulation

        simulation = run_simulation(humanoid, plan, motion, boxes, dynamics, sim_settings,
                                    progress=progress)
        lap("simulation")

    result = WalkResult(humanoid, ground, schedule, plan, evaluation, motion, report,
                        warnings=warnings, dynamics=dynamics, simulation=simulation)
    if out is not None:
        from .fileio import atomic_write
        from .sim.folder import terrain_json

        with OutputFolder(out, owned=WALK_FILES, command=command) as folder:
            atomic_write(folder.path("terrain.json"), terrain_json(boxes))
            if simulation is not None:
                simulation.save(folder.path("sim.npz"), folder.path("sim.json"))
            plan.save(folder.path("plan.json"))
            motion.save_npz(folder.path("motion.npz"))
            motion.save_csv(folder.path("motion.csv"))
            figures = _figures(plan, folder, dynamics)
            lap("files")
            if html:
                _export_html(humanoid, plan, ground, evaluation, motion, folder.path("walk.html"),
                             simulation)
                lap("export")
        result.paths["plan"] = folder.final("plan.json")
        result.paths["motion"] = folder.final("motion.npz")
        if simulation is not None:
            result.paths["simulation"] = folder.final("sim.json")
        result.paths.update({key: folder.final(name) for key, name in figures.items()})
        if html:
            result.paths["html"] = folder.final("walk.html")
        result.paths["manifest"] = folder.manifest_path
    result.stage_times = times
    return result


def _figures(plan, folder: OutputFolder, dynamics=None) -> dict:
    """Write the walk's figures into ``folder``; returns ``{kind: name in the folder}``."""
    from .viz.plots import plot_com, plot_margins, plot_momentum

    footsteps = []
    seen = set()
    for phase in plan.phases:
        for contact in phase["contacts"]:
            if contact["name"] not in seen:
                seen.add(contact["name"])
                footsteps.append(np.array(contact["points"]))
    names = {"com_figure": "figures/com.png", "margin_figure": "figures/margin.png"}
    plot_com({plan.planner: plan}, folder.path(names["com_figure"]), footsteps)
    plot_margins(
        {plan.planner: plan}, folder.path(names["margin_figure"]),
        whole_body=None if dynamics is None else {f"{plan.planner}, whole body": dynamics},
    )
    if plan.planner == "cwc":
        names["momentum_figure"] = "figures/momentum.png"
        plot_momentum(plan, folder.path(names["momentum_figure"]))
    return names


def _scene(humanoid, plan, terrain, evaluation, motion, host: str | None = None,
           simulation=None):
    """A :class:`MotionViewer` with the walk's scene and animation (the simulated robot too).

    See :func:`~wholebody_cwc.viz.walk_scene.walk_scene`.

    ``host=None``: recorded in-process for the offline page (no server, no socket); otherwise a
    live Meshcat server listening on ``host`` only.
    """
    from .viz.scene import terrain_scene_boxes
    from .viz.walk_scene import walk_scene

    return walk_scene(humanoid, plan, terrain_scene_boxes(terrain), evaluation, motion,
                      simulation, host=host)


def _export_html(humanoid, plan, terrain, evaluation, motion, path: Path,
                 simulation=None) -> Path:
    viewer = _scene(humanoid, plan, terrain, evaluation, motion, simulation=simulation)
    try:
        return viewer.save_html(path)
    finally:
        viewer.close()


def simulate_walk_folder(folder, settings=None, progress: bool = True, html: bool = True):
    """What ``wholebody-cwc simulate DIR`` runs: simulate a walk's folder, re-write its page.

    :func:`~wholebody_cwc.sim.folder.simulate_folder` writes ``sim.npz`` and ``sim.json``;
    then, when ``html`` and the folder has a ``walk.html``, the page is re-written with the
    simulated robot (:func:`~wholebody_cwc.viz.walk_scene.walk_scene`; atomically) and recorded
    in the folder's manifest.

    Args:
        folder: A ``wholebody-cwc walk`` output folder.
        settings: :class:`~wholebody_cwc.sim.SimulationSettings` (None: defaults).
        progress: Progress bars.
        html: Re-write ``walk.html`` (if the folder has one).

    Returns:
        The :class:`~wholebody_cwc.sim.simulation.SimulationResult`.
    """
    from .fileio import check_output_file
    from .planning.evaluation import evaluate_plan
    from .sim.folder import add_to_manifest, load_walk_folder, simulate_folder
    from .viz.walk_scene import ground_scene_boxes, write_walk_html

    folder = Path(folder)
    page = folder / "walk.html"
    html = html and page.is_file()
    if html:
        check_output_file(page, "animation file", "DIR")
    simulation = simulate_folder(folder, settings, progress=progress)
    if html:
        humanoid, plan, motion, boxes = load_walk_folder(folder)
        if boxes is None:  # no terrain.json: the flat floor the simulation used
            from .contact.terrain import Terrain
            from .sim.model import ground_boxes

            boxes = ground_boxes(Terrain.flat())
        write_walk_html(humanoid, plan, ground_scene_boxes(boxes), evaluate_plan(plan), motion,
                        page, simulation)
        add_to_manifest(folder, ["walk.html"])
    return simulation


def show_live(result: WalkResult, wait: bool = True, host: str = "127.0.0.1"):
    """Show a walk in a live Meshcat viewer (prints its URL; the animation loops on request).

    Args:
        result: A :class:`WalkResult`.
        wait: Block until Enter (or Ctrl-C), then stop the server; False returns the running
            :class:`~wholebody_cwc.viz.viewer.MotionViewer` (call ``close()`` when done).
        host: Address the server listens on (default 127.0.0.1: this machine only; ``0.0.0.0``
            serves every interface).
    """
    viewer = _scene(
        result.robot, result.plan, result.terrain, result.evaluation, result.motion, host=host,
        simulation=result.simulation,
    )
    print(f"live viewer: {viewer.viewer.url()} (press Enter to stop)")
    if not wait:
        return viewer
    try:
        input()
    except (KeyboardInterrupt, EOFError):
        pass
    finally:
        viewer.close()
    return None
