"""The main job: footsteps on a terrain → centroidal plan → whole-body motion → animation.

:func:`run_walk` is what ``wholebody-cwc walk`` runs. It writes ``plan.json`` (the plan file),
``motion.npz`` (and ``motion.csv``), ``walk.html`` (offline Meshcat animation) and
``figures/*.png`` to the output folder and returns every intermediate result with the time each
stage took.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .contact_schedule import ContactSchedule, GaitTiming
from .cwc_planner import CwcPlanner
from .cwc_problem import BoundaryConditions
from .exceptions import InvalidInputError
from .humanoid import Humanoid

TERRAINS = ("flat", "tilted", "stairs")
PLANNERS = ("cwc", "zmp")
#: Default number of footsteps on flat ground (the tilted course and the stairs use all theirs).
DEFAULT_FLAT_STEPS = 6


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
            "  stages     " + ", ".join(f"{k} {v:.2f} s" for k, v in self.stage_times.items()),
        ]
        if self.paths:
            lines.append("  wrote      " + ", ".join(str(p) for p in self.paths.values()))
        return "\n".join(lines)


def make_terrain(name: str):
    """Terrain by name: ``flat`` (μ = 1), ``tilted`` (the paper's course, μ = 0.4), ``stairs``."""
    from .terrain import Terrain

    if name == "flat":
        return Terrain.flat(mu=1.0)
    if name == "tilted":
        return Terrain.tilted_course()
    if name == "stairs":
        return Terrain.stairs()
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


def _overlay(result_plan, terrain, evaluation, motion):
    from .visualization import SceneOverlay

    cones, outlines, seen = [], [], set()
    for phase in result_plan.phases:
        for contact in phase["contacts"]:
            if contact["name"] in seen:
                continue
            seen.add(contact["name"])
            points = np.array(contact["points"])
            outlines.append(points + 0.002 * np.array(contact["normal"]))
            for point in points:
                cones.append((point, np.array(contact["normal"]), contact["mu"], 0.08))
    # forces: resultant of every contact at its centre, held per knot
    knot = np.clip(
        np.searchsorted(result_plan.t, motion.t, side="left"), 0, result_plan.n_knots - 1
    )
    forces = []
    for i in knot:
        phase = result_plan.phases[result_plan.phase[i]]
        items = []
        for c, contact in enumerate(phase["contacts"]):
            force = evaluation.contact_forces[i, c]
            if np.all(np.isfinite(force)):
                items.append((np.mean(contact["points"], axis=0), force))
        forces.append(items)
    overlay = SceneOverlay(
        boxes=terrain.to_scene_boxes(),
        com_path=result_plan.r,
        footsteps=outlines,
        friction_cones=cones,
        force_scale=5e-4,
    )
    return overlay, forces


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
) -> WalkResult:
    """Plan and track a walk, and write its files.

    Args:
        robot: Registry name (``talos``, ``g1``) or a :class:`Humanoid`.
        terrain: ``flat``, ``tilted`` or ``stairs``.
        steps: Number of footsteps (flat default 6; other terrains: all their footholds).
        planner: ``cwc`` or ``zmp``.
        region: CoM region of the CWC planner (a name of ``cwc_planner.REGION_NAMES``); None:
            ``derived``, but ``kinematic`` on the tilted course (its feet are 0.4 m apart on
            blocks of different heights, where the derived region's gait boxes over-constrain
            the transitions).
        solver: QP backend of the CWC planner (None: its default for the region kind).
        out: Output folder, or None to write nothing.
        html: Write the Meshcat animation (loads meshes, the slowest stage).
        progress: Progress bar over the tracking.

    Returns:
        A :class:`WalkResult`.
    """
    from .footstep_plan import footsteps_for_terrain
    from .trajectory_evaluation import evaluate_plan
    from .whole_body_tracker import track_plan
    from .zmp_baseline import plan_zmp

    if planner not in PLANNERS:
        raise InvalidInputError(f"unknown planner {planner!r}; choose one of {PLANNERS}.")
    times: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        times[name] = now - clock
        clock = now

    humanoid = robot if isinstance(robot, Humanoid) else Humanoid.from_name(robot)
    ground = make_terrain(terrain)
    if steps is None and terrain == "flat":
        steps = DEFAULT_FLAT_STEPS
    left, right, footsteps = footsteps_for_terrain(ground, humanoid, steps)
    schedule = ContactSchedule.from_footsteps(left, right, footsteps, _timing(terrain))
    q = humanoid.q_nominal
    nominal_middle = 0.5 * (
        humanoid.sole_contact(q, "left", 1.0).center + humanoid.sole_contact(q, "right", 1.0).center
    )
    initial_com = humanoid.nominal_com + 0.5 * (left.center + right.center) - nominal_middle
    lap("loading")

    if region is None:
        region = "kinematic" if terrain == "tilted" else "derived"
    if planner == "cwc":
        cwc = CwcPlanner(
            schedule,
            humanoid.mass,
            humanoid.name,
            regions=region,
            nominal_com_height=humanoid.nominal_com_height,
        )
        lap("cones")
        plan = cwc.plan(BoundaryConditions(initial_com=initial_com), solver=solver)
    else:
        plan = plan_zmp(
            schedule,
            humanoid.mass,
            humanoid.nominal_com_height,
            humanoid.name,
            initial_com=initial_com,
        )
    lap("solve")
    evaluation = evaluate_plan(plan)
    lap("evaluation")
    motion = track_plan(humanoid, plan, progress=progress)
    report = motion.consistency_report(humanoid, plan)
    lap("tracking")

    result = WalkResult(humanoid, ground, schedule, plan, evaluation, motion, report)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        result.paths["plan"] = plan.save(out / "plan.json")
        result.paths["motion"] = motion.save_npz(out / "motion.npz")
        motion.save_csv(out / "motion.csv")
        result.paths.update(_figures(plan, out / "figures"))
        lap("files")
        if html:
            result.paths["html"] = _export_html(
                humanoid, plan, ground, evaluation, motion, out / "walk.html"
            )
            lap("export")
    result.stage_times = times
    return result


def _figures(plan, folder: Path) -> dict:
    from .plots import plot_com, plot_margins, plot_momentum

    footsteps = []
    seen = set()
    for phase in plan.phases:
        for contact in phase["contacts"]:
            if contact["name"] not in seen:
                seen.add(contact["name"])
                footsteps.append(np.array(contact["points"]))
    paths = {
        "com_figure": plot_com({plan.planner: plan}, folder / "com.png", footsteps),
        "margin_figure": plot_margins({plan.planner: plan}, folder / "margin.png"),
    }
    if plan.planner == "cwc":
        paths["momentum_figure"] = plot_momentum(plan, folder / "momentum.png")
    return paths


def _export_html(humanoid, plan, terrain, evaluation, motion, path: Path) -> Path:
    import meshcat

    from .visualization import MotionViewer

    visual = humanoid.load_geometry("visual")
    viewer = MotionViewer(humanoid.model, visual, meshcat.Visualizer())
    try:
        overlay, forces = _overlay(plan, terrain, evaluation, motion)
        viewer.add_overlay(overlay)
        middle = plan.r.mean(axis=0)
        viewer.set_camera(position=middle + [0.5, -2.4, 0.5], target=middle + [0, 0, -0.3])
        viewer.animate(motion.t, motion.q, overlay_forces=forces, fps=30)
        return viewer.save_html(path)
    finally:
        viewer.close()
