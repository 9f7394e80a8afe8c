"""The paper's claims in physics: slips and pushes, CWC plans against the ZMP plan, on Dask.

The paper argues from plans: on the tilted course the ZMP plan's forces leave the friction
cone, and the CWC margin measures the disturbance a plan resists. These experiments execute
the plans in MuJoCo (:func:`wholebody_cwc.sim.simulate`, the same inverse-dynamics controller
for every plan) and measure both; docs/physics_experiments.md has the results.

Each experiment is many independent simulations, run as tasks of :func:`~.sweep.run_sweep`
(Dask; one result file a task, reruns skip finished tasks):

1. **cases**: every (robot, terrain, planner) walk is planned and tracked once
   (:func:`prepare_case`, :func:`wholebody_cwc.run_walk` into ``OUT/cases/<case>/``);
2. **slip** (:func:`slip_task`): the walk simulated on ground of friction ``mu`` (the plan and
   the controller keep the course's μ: the floor is more slippery than they were told), with
   per foot and step the slip (:func:`~.sim.slip.simulation_slips`), the peak μ_used/μ and
   falls. The μ at which a plan first fails (falls or slips > 5 mm in a step) is the
   comparable figure;
3. **push** (:func:`push_task`): a 0.1 s push on the base at a phase of the walk (mid single
   support, mid double support, just after touchdown) along a horizontal direction; the
   largest impulse survived by bisection to ``tolerance`` (1 N s), where *survived* means no
   fall, and the walk finishes on its footholds (every stance slips <= 2 cm and both soles end
   within 2 cm of the motion's last soles). The plan's CWC margin at the push time is recorded
   beside it (is the margin predictive?).

Planners (:data:`PLANNERS`): ``zmp`` (the ZMP baseline), and the CWC planner with the
polytopic (a QP) or ellipsoidal (an SOCP) CoM region, with the ``robust`` or ``paper``
objective.

Controllers of the push experiment (:data:`CONTROLLERS`, issue 19): ``open-loop`` tracks the
plan as planned; ``replan`` re-plans its centroidal references in the loop
(:mod:`~.sim.replanning`, default :class:`~.sim.replanning.Replanning`; CWC polytope plans
only: a ZMP or ellipsoid plan has no receding-horizon re-planner, those tasks are not made).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .exceptions import InvalidInputError
from .fileio import atomic_write, dumps_json, verify_manifest
from .sim.pushes import largest_survived
from .sweep import SweepTask, connect, run_sweep

#: Planner variants: name -> (``run_walk`` planner, CoM region, objective).
PLANNERS = {
    "zmp": ("zmp", None, None),
    "cwc-polytope-robust": ("cwc", "derived", "robust"),
    "cwc-polytope-paper": ("cwc", "derived", "paper"),
    "cwc-ellipsoid-robust": ("cwc", "derived-ellipsoid", "robust"),
    "cwc-ellipsoid-paper": ("cwc", "derived-ellipsoid", "paper"),
}
#: Push phases: the middle of the first single support, the middle of the double support
#: after it, and :data:`TOUCHDOWN_DELAY` after that double support began (the swing foot's
#: touchdown).
PUSH_PHASES = ("mid-single", "double", "touchdown")
TOUCHDOWN_DELAY = 0.05
#: Push bars: a survived push leaves every stance slip and the final soles within this [m].
PUSH_SLIP_LIMIT = 0.02
#: A pushed run stops, not survived, once its CoM is this far [m] from the plan's in the
#: horizontal plane (``SimulationSettings.stop_com_deviation``): docs/physics_experiments.md
#: has the measurements it is chosen from (survived pushes stay far inside it, and runs
#: past it do not finish on their footholds).
PUSH_STOP_DEVIATION = 0.15
#: ProxQP's inner-iteration cap of the push experiment's controller
#: (``ControllerGains.max_inner_iterations``; the default 1500 let a failing cold solve of a
#: robot pushed to the edge take 10 s, and one push 250 s). Walks and pushes that the
#: controller solves normally take the same iterations with either cap.
PUSH_INNER_ITERATIONS = 100
#: A slip run fails when a step slides more than this [m] (issue 18's bar) or the robot falls.
SLIP_LIMIT = 0.005
#: A slip run stops once a stance has slid this far [m] (a sliding robot's controller QPs are
#: the costliest; `stopped_on_slip` in the row).
SLIP_STOP = 0.1
KINDS = ("slip", "push")
#: Controllers of the push experiment: the plan tracked open loop, or re-planned in the loop.
CONTROLLERS = ("open-loop", "replan")


@dataclass(frozen=True)
class ExperimentConfig:
    """The size of an experiment (every combination of these is run).

    Attributes:
        robots: Robot names.
        terrains: ``flat``, ``tilted``, ``stairs``.
        planners: Names of :data:`PLANNERS`.
        steps: Footsteps per walk ({terrain: count}; a terrain not named: the walk's default).
        mus: Ground friction coefficients of the slip experiment.
        phases: Push phases (:data:`PUSH_PHASES`).
        directions: Push directions [deg] in the horizontal plane (0: forward +x, 90: left +y).
        tolerance: Bisection tolerance of the survived impulse [N s].
        controllers: Push controllers (:data:`CONTROLLERS`).
    """

    robots: tuple = ("talos", "g1")
    terrains: tuple = ("flat", "tilted", "stairs")
    planners: tuple = tuple(PLANNERS)
    steps: tuple = ()
    mus: tuple = (0.6, 0.5, 0.4, 0.3, 0.25, 0.2, 0.15, 0.1)
    phases: tuple = PUSH_PHASES
    directions: tuple = tuple(range(0, 360, 45))
    tolerance: float = 1.0
    controllers: tuple = ("open-loop",)

    def __post_init__(self) -> None:
        """Validate the names and numbers."""
        from .walk import TERRAINS

        _check_names("terrain", self.terrains, TERRAINS)
        _check_names("planner", self.planners, tuple(PLANNERS))
        _check_names("push phase", self.phases, PUSH_PHASES)
        _check_names("controller", self.controllers, CONTROLLERS)
        for mu in self.mus:
            if not (isinstance(mu, (int, float)) and math.isfinite(mu) and 0 < mu <= 2):
                raise InvalidInputError(f"friction mu = {mu!r}; expected 0 < mu <= 2.")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise InvalidInputError(
                f"tolerance = {self.tolerance!r} N s; expected a positive number.")
        from .robot.description import robot_names

        _check_names("robot", self.robots, tuple(robot_names()))

    @classmethod
    def quick(cls) -> ExperimentConfig:
        """The ``--quick`` size, minutes on 2 cores.

        Talos on flat (2 footsteps) and tilted (3), the ZMP and the robust polytope CWC
        plans, mid single support, 8 directions, μ in {0.4, 0.3, 0.2}, both push controllers
        (open loop and re-planning).
        """
        return cls(robots=("talos",), terrains=("flat", "tilted"),
                   planners=("zmp", "cwc-polytope-robust"),
                   steps=(("flat", 2), ("tilted", 3)), mus=(0.4, 0.3, 0.2),
                   phases=("mid-single",), controllers=CONTROLLERS)

    def steps_for(self, terrain: str) -> int | None:
        """Footsteps of the walk on ``terrain`` (None: the walk's default)."""
        return dict(self.steps).get(terrain)


def _check_names(what: str, names: Sequence[str], allowed: Sequence[str]) -> None:
    bad = [name for name in names if name not in allowed]
    if bad or not names:
        raise InvalidInputError(
            f"{what} {bad or 'list empty'}; expected some of {', '.join(allowed)}.")


def case_key(robot: str, terrain: str, planner: str) -> str:
    """File-safe name of a (robot, terrain, planner) walk."""
    return f"{robot}-{terrain}-{planner}"


def _case_fields(robot: str, terrain: str, planner: str) -> dict:
    kind, region, objective = PLANNERS[planner]
    return {"planner": planner, "objective": objective or "zmp", "robot": robot,
            "terrain": terrain}


# ------------------------------------------------------------------------------ tasks
def prepare_case(robot: str, terrain: str, planner: str, steps: int | None, folder: str) -> dict:
    """Plan and track one walk into ``folder`` (a sweep task; no HTML, no simulation).

    Returns:
        ``{case, planner, objective, robot, terrain, steps, duration_s, min_margin, mu_plan}``.
    """
    from .walk import run_walk

    kind, region, objective = PLANNERS[planner]
    result = run_walk(robot, terrain, steps=steps, planner=kind, region=region,
                      objective=objective or "robust", out=folder, html=False,
                      progress=False, simulate=False,
                      command=["wholebody-cwc", "experiment", "case", folder])
    plan = result.plan
    return {"case": case_key(robot, terrain, planner), **_case_fields(robot, terrain, planner),
            "steps": steps, "duration_s": float(plan.t[-1] - plan.t[0]),
            "min_margin": float(np.min(plan.margin)), "mu_plan": _plan_mu(plan)}


def _plan_mu(plan) -> float:
    """The smallest μ of the plan's contacts."""
    return float(min(c["mu"] for phase in plan.phases for c in phase["contacts"]))


@functools.lru_cache(maxsize=4)
def _load_case(folder: str):
    """``(humanoid, plan, motion, boxes, dynamics)`` of a prepared case (cached a worker)."""
    from .sim.folder import load_walk_folder

    problems = verify_manifest(folder)
    if problems:
        raise InvalidInputError(
            f"the case folder {folder} is incomplete ({problems[0]}); rerun the experiment "
            "(it prepares missing cases again).")
    humanoid, plan, motion, boxes = load_walk_folder(folder)
    return humanoid, plan, motion, boxes, motion.dynamics(humanoid, plan)


@functools.lru_cache(maxsize=8)
def _sim_model(folder: str, friction_scale: float):
    """The MuJoCo model of a prepared case's terrain at ``friction_scale`` (cached a worker)."""
    from .sim.model import build_sim_model

    humanoid, _, _, boxes, _ = _load_case(folder)
    return build_sim_model(humanoid, boxes, friction_scale=friction_scale)


def slip_task(folder: str, mu: float, robot: str, terrain: str, planner: str) -> dict:
    """Simulate a prepared walk on ground of friction ``mu`` (a sweep task).

    Returns:
        ``{planner, objective, robot, terrain, mu, mu_plan, fell, fall_time_s, max_slip_m,
        peak_friction_ratio, com_deviation_max_m, failed, slips [{foot, step, start_s, end_s,
        slip_m}]}``: ``peak_friction_ratio`` is μ_used/μ against the true ``mu``; ``failed``:
        a fall or a step slipping more than :data:`SLIP_LIMIT`.
    """
    from .sim.simulation import SimulationSettings, simulate
    from .sim.slip import simulation_slips

    humanoid, plan, motion, boxes, dynamics = _load_case(folder)
    mu_plan = _plan_mu(plan)
    settings = SimulationSettings(friction_scale=mu / mu_plan, stop_slip=SLIP_STOP)
    result = simulate(humanoid, plan, motion, boxes, dynamics, settings,
                      sim_model=_sim_model(folder, settings.friction_scale))
    slips = simulation_slips(humanoid, result)
    max_slip = max((s["slip_m"] for s in slips), default=0.0)
    metrics = result.metrics
    return {**_case_fields(robot, terrain, planner), "mu": float(mu), "mu_plan": mu_plan,
            "fell": result.fell, "fall_time_s": metrics.get("fall_time_s"),
            "stopped_on_slip": bool(metrics.get("stopped_on_slip")),
            "max_slip_m": max_slip,
            "peak_friction_ratio": float(metrics["friction_ratio_max"]),
            "com_deviation_max_m": float(metrics["com_deviation_max_m"]),
            "failed": bool(result.fell or metrics.get("stopped_on_slip")
                           or max_slip > SLIP_LIMIT), "slips": slips}


def push_times(plan) -> dict:
    """``{phase: push start [s]}`` of :data:`PUSH_PHASES` in the plan's first step."""
    phases = list(plan.phases)
    first = next((i for i, p in enumerate(phases) if p.get("kind") == "single"), None)
    if first is None or first + 1 >= len(phases):
        raise InvalidInputError(
            "the plan has no single-support phase followed by another phase to push in; "
            "plan a walk of at least 2 footsteps.")
    single, double = phases[first], phases[first + 1]
    return {
        "mid-single": 0.5 * (float(single["start"]) + float(single["end"])),
        "double": 0.5 * (float(double["start"]) + float(double["end"])),
        "touchdown": float(double["start"]) + TOUCHDOWN_DELAY,
    }


def push_outcome(humanoid, motion, result) -> dict:
    """Whether a pushed walk survived: ``{survived, fell, max_slip_m, final_sole_error_m}``.

    Survived: no fall, the simulation reached the motion's end (it stops as soon as a stance
    slides more than :data:`PUSH_SLIP_LIMIT`, ``SimulationSettings.stop_slip``, or the CoM
    strays :data:`PUSH_STOP_DEVIATION` from the plan's, ``stop_com_deviation``), every stance
    slipped at most that and both soles end within it of the motion's last soles.
    """
    from .sim.slip import simulation_slips, sole_positions

    slips = simulation_slips(humanoid, result)
    max_slip = max((s["slip_m"] for s in slips), default=0.0)
    final = sole_positions(humanoid, result.q[-1:])
    planned = sole_positions(humanoid, motion.q[-1:])
    error = max(float(np.linalg.norm(final[f][0] - planned[f][0])) for f in final)
    finished = float(result.t[-1]) >= float(motion.t[-1]) - 0.02
    survived = (not result.fell and not result.metrics.get("stopped_on_slip")
                and not result.metrics.get("stopped_on_deviation") and finished
                and max_slip <= PUSH_SLIP_LIMIT
                and error <= PUSH_SLIP_LIMIT)
    return {"survived": bool(survived), "fell": result.fell, "max_slip_m": max_slip,
            "final_sole_error_m": error}


def push_settings(stop_deviation: float | None = PUSH_STOP_DEVIATION, pushes: tuple = (),
                  replanning=None):
    """The :class:`~.sim.simulation.SimulationSettings` of the push experiment.

    Args:
        stop_deviation: ``stop_com_deviation`` [m] (None: never stop on it).
        pushes: The pushes.
        replanning: A :class:`~.sim.replanning.Replanning` (None: the open loop).
    """
    from .sim.controller import ControllerGains
    from .sim.simulation import SimulationSettings

    return SimulationSettings(pushes=pushes, stop_slip=PUSH_SLIP_LIMIT,
                              stop_com_deviation=stop_deviation, replanning=replanning,
                              gains=ControllerGains(max_inner_iterations=PUSH_INNER_ITERATIONS))


@functools.lru_cache(maxsize=4)
def push_snapshot(folder: str, phase: str):
    """The unpushed walk simulated up to the push time of ``phase`` (cached a worker).

    Returns:
        The :class:`~.sim.simulation.SimulationSnapshot` there: every push of a bisection
        starts from it (the result is that of the whole walk simulated from its start, up to
        the simulation's own run-to-run rounding: tests/test_physics_experiments.py).
    """
    from .sim.simulation import simulate

    humanoid, plan, motion, boxes, dynamics = _load_case(folder)
    settings = push_settings()
    result = simulate(humanoid, plan, motion, boxes, dynamics, settings,
                      sim_model=_sim_model(folder, settings.friction_scale),
                      snapshot_at=push_times(plan)[phase])
    return result.snapshot


def simulate_push(folder: str, phase: str, impulse, controller: str = "open-loop",
                  replanner=None, replanning=None, *, from_snapshot: bool = True,
                  stop_deviation: float | None = PUSH_STOP_DEVIATION,
                  keep_result: bool = False) -> dict:
    """Simulate a prepared walk with one 0.1 s push of ``impulse`` [N s] (3,) at ``phase``.

    Args:
        folder: The prepared case.
        phase: A push phase (:data:`PUSH_PHASES`).
        impulse: World axes [N s].
        controller: ``"open-loop"`` or ``"replan"`` (:data:`CONTROLLERS`): re-plan in the loop.
        replanner: The case's re-planner (:func:`_replanner`), with ``controller="replan"``.
        replanning: A :class:`~.sim.replanning.Replanning` (None: the default).
        from_snapshot: Start at the push time from :func:`push_snapshot` (else: simulate
            the walk from its start). Re-planning always simulates from the start (a snapshot
            does not hold the re-planner's state).
        stop_deviation: Stop when the CoM is this far from the plan's [m] (None: never). With
            re-planning none: its robot drifts up to 0.2 m from the nominal plan and recovers
            (docs/replanning.md); it falls at ``fall_distance`` (0.3 m) from the nominal plan.
        keep_result: Also return the :class:`~.sim.simulation.SimulationResult` (``result``).

    Returns:
        :func:`push_outcome` with ``push_time_s``, ``stopped_on_deviation``,
        ``com_deviation_horizontal_max_m``, ``simulated_s`` and ``wall_s`` (and ``replan``,
        ``metrics["replan"]`` without its records, and ``replan_times_s`` when re-planning).
    """
    import time as _time

    from .sim.simulation import Push, simulate

    wall = _time.perf_counter()
    humanoid, plan, motion, boxes, dynamics = _load_case(folder)
    time = push_times(plan)[phase]
    if controller != "replan":
        replanning = None
    elif replanning is None:
        from .sim.replanning import Replanning

        replanning = Replanning()
    if replanning is not None:
        from_snapshot, stop_deviation = False, None
    settings = push_settings(stop_deviation, (Push(time, tuple(float(x) for x in impulse)),),
                             replanning)
    start = push_snapshot(folder, phase) if from_snapshot else None
    result = simulate(humanoid, plan, motion, boxes, dynamics, settings,
                      sim_model=_sim_model(folder, settings.friction_scale),
                      replanner=replanner, start=start)
    metrics = result.metrics
    row = {**push_outcome(humanoid, motion, result), "push_time_s": time,
           "stopped_on_deviation": bool(metrics["stopped_on_deviation"]),
           "stopped_on_slip": bool(metrics["stopped_on_slip"]),
           "com_deviation_horizontal_max_m": float(metrics["com_deviation_horizontal_max_m"]),
           "simulated_s": float(metrics["simulated_s"]),
           "wall_s": _time.perf_counter() - wall}
    if replanning is not None:
        row["replan"] = {key: value for key, value in metrics["replan"].items()
                         if key not in ("records", "settings")}
        row["replan_times_s"] = [r["wall_time_s"] for r in metrics["replan"]["records"]]
    if keep_result:
        row["result"] = result
    return row


@functools.lru_cache(maxsize=4)
def _replanner(folder: str, terrain: str, steps: int | None, planner: str):
    """The receding-horizon re-planner of a prepared case, cached a worker.

    Its problems and knot-ipm structures are kept from one simulation of the bisection to the
    next.
    """
    from .walk import walk_replanner

    humanoid, plan, _, _, _ = _load_case(folder)
    kind, region, objective = PLANNERS[planner]
    return walk_replanner(humanoid, plan, terrain, steps, region, objective)


def replan_stats(outcomes: list[dict]) -> dict:
    """``{count, median_s, max_s, infeasible, errors}`` over the re-plans of some simulations.

    ``infeasible``: re-plans not solved (relaxed, failed or an error); ``errors``: re-plans
    that raised (caught in the loop, counted here).
    """
    times = [t for outcome in outcomes for t in outcome.get("replan_times_s", [])]
    stats = [outcome["replan"] for outcome in outcomes if outcome.get("replan")]
    return {"count": len(times),
            "median_s": float(np.median(times)) if times else None,
            "max_s": float(np.max(times)) if times else None,
            "infeasible": int(sum(s["infeasible"] for s in stats)),
            "errors": int(sum(s["status_counts"]["error"] for s in stats))}


def push_task(folder: str, phase: str, direction_deg: float, robot: str, terrain: str,
              planner: str, tolerance: float = 1.0, controller: str = "open-loop",
              steps: int | None = None) -> dict:
    """The largest impulse a prepared walk survives at ``phase`` along ``direction_deg`` (task).

    The bracket starts at a quarter of the robot's mass in N s (Talos ~ 22 N s, G1 ~ 8 N s),
    doubled while survived, then bisected to ``tolerance`` [N s]. The open loop's pushes start
    from the unpushed walk's state at the push time (:func:`push_snapshot`, simulated once a
    worker). ``controller`` (:data:`CONTROLLERS`): ``open-loop`` or ``replan`` (``steps``: the
    walk's footsteps, to rebuild its planner).

    Returns:
        ``{planner, objective, robot, terrain, controller, push_phase, direction_deg,
        survived_impulse_Ns, margin_at_push, push_time_s, tried [[impulse, survived], ...],
        simulations, stop_com_deviation_m, probes [{impulse_Ns, survived, fell,
        stopped_on_slip, stopped_on_deviation, com_deviation_horizontal_max_m, max_slip_m,
        simulated_s, wall_s}], wall_s}``: ``probes`` are the simulations of ``tried`` (their
        CoM's largest horizontal distance from the plan's [m], the simulated time [s] and the
        wall time [s]); and ``replan_stats`` (:func:`replan_stats` over the bisection's
        simulations) with ``controller="replan"``.
    """
    import time as _time

    if controller not in CONTROLLERS:
        raise InvalidInputError(
            f"controller = {controller!r}; expected one of {', '.join(CONTROLLERS)}.")
    wall = _time.perf_counter()
    humanoid, plan, _, _, _ = _load_case(folder)
    time = push_times(plan)[phase]
    angle = math.radians(direction_deg)
    direction = np.array([math.cos(angle), math.sin(angle), 0.0])
    probes = []
    replanner = (_replanner(folder, terrain, steps, planner) if controller == "replan"
                 else None)
    outcomes: list[dict] = []

    def survives(magnitude: float) -> bool:
        if magnitude <= 0:
            return True
        row = simulate_push(folder, phase, magnitude * direction, controller=controller,
                            replanner=replanner)
        outcomes.append(row)
        probes.append({"impulse_Ns": float(magnitude), **{key: row[key] for key in (
            "survived", "fell", "stopped_on_slip", "stopped_on_deviation",
            "com_deviation_horizontal_max_m", "max_slip_m", "simulated_s", "wall_s")}})
        return row["survived"]

    high = max(4.0, round(0.25 * humanoid.mass))
    survived, tried = largest_survived(survives, high, tolerance)
    row = {**_case_fields(robot, terrain, planner), "controller": controller,
           "push_phase": phase, "direction_deg": float(direction_deg),
           "survived_impulse_Ns": survived,
           "margin_at_push": float(np.interp(time, plan.t, plan.margin)),
           "push_time_s": time, "tried": tried, "simulations": len(tried),
           "stop_com_deviation_m": None if controller == "replan" else PUSH_STOP_DEVIATION,
           "probes": probes, "wall_s": _time.perf_counter() - wall}
    if controller == "replan":
        row["replan_stats"] = replan_stats(outcomes)
    return row


# ------------------------------------------------------------------------------ the sweep
def experiment_tasks(kind: str, config: ExperimentConfig, out) -> tuple[list, list]:
    """``(case tasks, experiment tasks)`` of experiment ``kind`` in folder ``out``."""
    if kind not in KINDS:
        raise InvalidInputError(f"experiment {kind!r}; expected one of {', '.join(KINDS)}.")
    out = Path(out).resolve()
    cases, tasks = [], []
    for robot in config.robots:
        for terrain in config.terrains:
            for planner in config.planners:
                key = case_key(robot, terrain, planner)
                folder = str(out / "cases" / key)
                common = {"robot": robot, "terrain": terrain, "planner": planner}
                cases.append(SweepTask(f"case-{key}", f"{__name__}:prepare_case",
                                       {**common, "steps": config.steps_for(terrain),
                                        "folder": folder}))
                if kind == "slip":
                    tasks += [SweepTask(f"slip-{key}-mu{mu:g}", f"{__name__}:slip_task",
                                        {**common, "folder": folder, "mu": float(mu)})
                              for mu in config.mus]
                else:
                    tasks += [SweepTask(f"push-{key}-{controller}-{phase}-{int(d):03d}deg",
                                        f"{__name__}:push_task",
                                        {**common, "folder": folder, "phase": phase,
                                         "direction_deg": float(d),
                                         "tolerance": float(config.tolerance),
                                         "controller": controller,
                                         "steps": config.steps_for(terrain)})
                              for controller in config.controllers
                              if controller == "open-loop" or _replannable(planner)
                              for phase in config.phases for d in config.directions]
    return cases, tasks


def run_experiment(kind: str, out, config: ExperimentConfig | None = None, *,
                   workers: int | None = None, scheduler: str | None = None,
                   client=None, progress: bool = True, figures: bool = True) -> dict:
    """Run the ``slip`` or ``push`` experiment on Dask; write ``OUT/summary.json`` and figures.

    Args:
        kind: ``slip`` or ``push``.
        out: Output folder (``cases/``, ``tasks/``, ``summary.json``, ``failures.json``,
            ``figures/``); a rerun into the same folder skips finished tasks.
        config: The :class:`ExperimentConfig` (None: the full size).
        workers: Worker processes of the local cluster (None: one a core).
        scheduler: Address of an existing Dask scheduler (``tcp://host:8786``).
        client: An existing ``distributed.Client``.
        progress: Progress bars.
        figures: Write the figures.

    Returns:
        ``{rows, failures, cases, wall_s, workers, scheduler, ran, skipped}``.
    """
    config = config or ExperimentConfig()
    cases, tasks = experiment_tasks(kind, config, out)
    out = Path(out)
    with connect(workers, scheduler, client) as client:
        case_report = run_sweep(cases, out, client=client, progress=progress,
                                description=f"{kind}: walks")
        failed = {r["key"] for r in case_report.records if r.get("status") != "ok"}
        runnable = [task for task in tasks if f"case-{_task_case(task)}" not in failed]
        report = run_sweep(runnable, out, client=client, progress=progress,
                           description=f"{kind}: simulations")
    failures = case_report.failures + report.failures
    rows = report.rows
    atomic_write(out / "summary.json", dumps_json(rows) + "\n")
    atomic_write(out / "failures.json", dumps_json(failures) + "\n")
    paths = {}
    if figures and rows:
        paths = (slip_figures if kind == "slip" else push_figures)(rows, out / "figures")
    return {"rows": rows, "failures": failures, "cases": case_report.rows,
            "wall_s": case_report.wall_s + report.wall_s, "workers": report.workers,
            "scheduler": report.scheduler, "ran": case_report.ran + report.ran,
            "skipped": case_report.skipped + report.skipped, "figures": paths}


def _replannable(planner: str) -> bool:
    """Whether a planner's plans can be re-planned in the loop (CWC with polytope regions)."""
    kind, region, _ = PLANNERS[planner]
    return kind == "cwc" and "ellipsoid" not in region


def _task_case(task: SweepTask) -> str:
    return case_key(task.params["robot"], task.params["terrain"], task.params["planner"])


# ------------------------------------------------------------------------------ analysis
def failure_mu(rows: list[dict]) -> dict:
    """``{(robot, terrain, planner): largest μ at which the walk failed (None: never)}``."""
    out: dict = {}
    for row in rows:
        key = (row["robot"], row["terrain"], row["planner"])
        out.setdefault(key, None)
        if row["failed"] and (out[key] is None or row["mu"] > out[key]):
            out[key] = row["mu"]
    return out


def rank_correlation(rows: list[dict]) -> float | None:
    """Spearman's rank correlation of the margin at the push against the survived impulse.

    Over the open-loop rows only (the margin is the plan's; a re-planning run tracks others).
    """
    from scipy.stats import spearmanr

    rows = [row for row in rows if row.get("controller", "open-loop") == "open-loop"]
    margins = [row["margin_at_push"] for row in rows]
    impulses = [row["survived_impulse_Ns"] for row in rows]
    if len(rows) < 3 or len(set(margins)) < 2 or len(set(impulses)) < 2:
        return None
    return float(spearmanr(margins, impulses).statistic)


def format_table(kind: str, rows: list[dict]) -> str:
    """The summary as a text table."""
    if kind == "slip":
        lines = [f"{'robot':6} {'terrain':7} {'planner':21} {'mu':>5} {'fell':>5} "
                 f"{'max slip mm':>11} {'mu_used/mu':>10}"]
        for row in sorted(rows, key=lambda r: (r["robot"], r["terrain"], r["planner"],
                                                -r["mu"])):
            lines.append(f"{row['robot']:6} {row['terrain']:7} {row['planner']:21} "
                         f"{row['mu']:5.2f} {str(row['fell']):>5} "
                         f"{row['max_slip_m'] * 1e3:11.1f} {row['peak_friction_ratio']:10.2f}")
        lines.append("first failing mu (fall or a step slipping > 5 mm):")
        for (robot, terrain, planner), mu in sorted(failure_mu(rows).items()):
            lines.append(f"  {robot} {terrain} {planner}: {mu if mu is not None else 'none'}")
        return "\n".join(lines)
    groups: dict = {}
    for row in rows:
        groups.setdefault((row["robot"], row["terrain"], row["push_phase"]), []).append(row)
    lines = []
    for (robot, terrain, phase), group in sorted(groups.items()):
        directions = sorted({row["direction_deg"] for row in group})
        lines.append(f"{robot} {terrain} {phase}: survived impulse [N s] by direction [deg]")
        lines.append(f"  {'planner':21} " + " ".join(f"{d:>5.0f}" for d in directions)
                     + "   margin")
        for label in sorted({_label(row) for row in group}):
            by = {row["direction_deg"]: row for row in group if _label(row) == label}
            cells = " ".join(f"{by[d]['survived_impulse_Ns']:5.1f}" if d in by else "    -"
                             for d in directions)
            margin = next(iter(by.values()))["margin_at_push"]
            lines.append(f"  {label:21} {cells}   {margin:6.2f}")
            stats = [row["replan_stats"] for row in by.values() if row.get("replan_stats")]
            if stats:
                times = [s["max_s"] for s in stats if s["max_s"] is not None]
                medians = [s["median_s"] for s in stats if s["median_s"] is not None]
                lines.append(
                    f"  {'':21} re-plans {sum(s['count'] for s in stats)}, median "
                    f"{np.median(medians) if medians else float('nan'):.3f} s, max "
                    f"{max(times, default=float('nan')):.3f} s, infeasible "
                    f"{sum(s['infeasible'] for s in stats)}, errors "
                    f"{sum(s['errors'] for s in stats)}")
    rho = rank_correlation(rows)
    lines.append("rank correlation of margin at the push against survived impulse: "
                 + (f"{rho:.2f}" if rho is not None else "n/a"))
    return "\n".join(lines)


def _label(row: dict) -> str:
    """A push row's planner, with ``+replan`` when it re-planned in the loop."""
    return row["planner"] + ("+replan" if row.get("controller") == "replan" else "")


def slip_figures(rows: list[dict], folder) -> dict:
    """``slip_per_step.png`` (slip of each step at the lowest μ) and ``slip_vs_mu.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    groups: dict = {}
    for row in rows:
        groups.setdefault((row["robot"], row["terrain"]), []).append(row)
    fig, axes = plt.subplots(1, len(groups), figsize=(5 * len(groups), 3.6), squeeze=False)
    for ax, ((robot, terrain), group) in zip(axes[0], sorted(groups.items()), strict=True):
        for planner in sorted({r["planner"] for r in group}):
            mine = sorted((r for r in group if r["planner"] == planner), key=lambda r: r["mu"])
            ax.plot([r["mu"] for r in mine], [max(r["max_slip_m"], 1e-5) * 1e3 for r in mine],
                    "o-", label=planner)
            for r in mine:
                if r["fell"]:
                    ax.plot(r["mu"], max(r["max_slip_m"], 1e-5) * 1e3, "kx", ms=9)
        ax.axhline(SLIP_LIMIT * 1e3, color="grey", ls=":", lw=1)
        ax.set(title=f"{robot}, {terrain} (x: fell)", xlabel="ground friction mu",
               ylabel="largest slip in a step [mm]", yscale="log")
        ax.legend(fontsize=7)
    fig.tight_layout()
    paths["slip_vs_mu"] = _save(fig, folder / "slip_vs_mu.png")
    fig, axes = plt.subplots(1, len(groups), figsize=(5 * len(groups), 3.6), squeeze=False)
    for ax, ((robot, terrain), group) in zip(axes[0], sorted(groups.items()), strict=True):
        mu = min(r["mu"] for r in group)
        planners = sorted({r["planner"] for r in group})
        width = 0.8 / len(planners)
        labels: list[str] = []
        for k, planner in enumerate(planners):
            row = next(r for r in group if r["planner"] == planner and r["mu"] == mu)
            names = [f"{s['foot'][0].upper()}{s['step']}" for s in row["slips"]]
            labels = names if len(names) > len(labels) else labels
            ax.bar(np.arange(len(names)) + (k - (len(planners) - 1) / 2) * width,
                   [s["slip_m"] * 1e3 for s in row["slips"]], width,
                   label=planner + (" (fell)" if row["fell"] else ""))
        ax.axhline(SLIP_LIMIT * 1e3, color="grey", ls=":", lw=1)
        ax.set_xticks(np.arange(len(labels)), labels)
        ax.set(title=f"{robot}, {terrain}, ground mu = {mu:g} (planned {group[0]['mu_plan']:g})",
               xlabel="stance, in time order (L/R foot, its step)",
               ylabel="slip in the stance [mm]")
        ax.legend(fontsize=7)
    fig.tight_layout()
    paths["slip_per_step"] = _save(fig, folder / "slip_per_step.png")
    return paths


def push_figures(rows: list[dict], folder) -> dict:
    """``push_polar.png`` (survived impulse by direction) and ``push_vs_margin.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    groups: dict = {}
    for row in rows:
        groups.setdefault((row["robot"], row["terrain"], row["push_phase"]), []).append(row)
    fig = plt.figure(figsize=(4.2 * len(groups), 4.2))
    for k, ((robot, terrain, phase), group) in enumerate(sorted(groups.items())):
        ax = fig.add_subplot(1, len(groups), k + 1, projection="polar")
        for label in sorted({_label(r) for r in group}):
            mine = sorted((r for r in group if _label(r) == label),
                          key=lambda r: r["direction_deg"])
            angles = [math.radians(r["direction_deg"]) for r in mine]
            values = [r["survived_impulse_Ns"] for r in mine]
            ax.plot(angles + angles[:1], values + values[:1], "o-", label=label)
        ax.set_title(f"{robot}, {terrain}, {phase}\nsurvived impulse [N s]", fontsize=9)
        ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.1, -0.15))
    fig.tight_layout()
    paths = {"push_polar": _save(fig, folder / "push_polar.png")}
    fig, ax = plt.subplots(figsize=(5, 3.8))
    for label in sorted({_label(r) for r in rows}):
        mine = [r for r in rows if _label(r) == label]
        ax.plot([r["margin_at_push"] for r in mine], [r["survived_impulse_Ns"] for r in mine],
                "o", alpha=0.7, label=label)
    rho = rank_correlation(rows)
    ax.set(xlabel="plan's CWC margin at the push", ylabel="survived impulse [N s]",
           title="rank correlation " + (f"{rho:.2f}" if rho is not None else "n/a"))
    ax.legend(fontsize=7)
    fig.tight_layout()
    paths["push_vs_margin"] = _save(fig, folder / "push_vs_margin.png")
    return paths


def _save(fig, path: Path) -> str:
    import io

    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=110)
    plt.close(fig)
    atomic_write(path, buffer.getvalue())
    return str(path)
