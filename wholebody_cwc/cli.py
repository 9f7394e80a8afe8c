"""Command line: ``wholebody-cwc {walk,simulate,plan,compare,experiment,regions,info,bench}``.

Without a command: ``walk``.

Exit codes: 0 success; 1 a file-system error (one line on stderr: what, where, what to do; the
output paths are checked before any work); 2 a user error (bad option value, infeasible plan,
...: one line naming the value and the fix); 130 interrupted (Ctrl-C or SIGTERM: "interrupted",
no partial output folder left, no child process). ``--debug`` (anywhere on the command line)
shows the traceback too.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
import traceback
import warnings
from pathlib import Path

from .exceptions import SolverError, WholeBodyCwcError
from .fileio import (
    check_output_file,
    check_output_folder,
    describe_os_error,
    interrupted,
    note_interrupt,
)
from .planning.planner import REGION_KINDS, REGION_NAMES


def _whole_number(text: str, minimum: int, too_small: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(too_small.format(value=value))
    return value


def _positive_int(text: str) -> int:
    return _whole_number(text, 1, "{value} must be at least 1")


def _passes(text: str) -> int:
    return _whole_number(text, 0, "{value} is negative; expected a number of passes >= 0")


def _friction_edges(text: str) -> int:
    return _whole_number(
        text, 3, "{value} edges: a friction pyramid needs at least 3 (e.g. 4 or 8)"
    )


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 < value < 1.2:
        raise argparse.ArgumentTypeError(
            f"{value} is not a fraction of the nominal CoM height in (0, 1.2) (e.g. 0.9)"
        )
    return value


def _seed(text: str) -> int:
    return _whole_number(text, 0, "{value} is negative; a seed is a whole number >= 0")


def _friction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and 0 < value <= 2):
        raise argparse.ArgumentTypeError(
            f"{value} is outside 0 < mu <= 2 (rubber on concrete is about 1)"
        )
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{value} must be a finite number > 0")
    return value


def _path(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError("the path is empty")
    return Path(text)


def _info(args) -> int:
    import numpy as np

    from .contact.wrench_cone import ContactWrenchCone
    from .robot.humanoid import Humanoid

    robot = Humanoid.from_name(args.robot)
    print(robot.summary())
    contacts = [robot.sole_contact(robot.q_nominal, foot, args.mu) for foot in ("left", "right")]
    start = time.perf_counter()
    cone = ContactWrenchCone.from_contacts(contacts)
    elapsed = time.perf_counter() - start
    weight = robot.mass * np.array([0.0, 0.0, 9.81])
    wrench = np.concatenate([weight, np.cross(robot.nominal_com, weight)])
    point = np.mean([c.center for c in contacts], axis=0)
    print(
        f"Double-support CWC (mu = {args.mu}, 4-edge inner pyramids): "
        f"{cone.generators.shape[1]} generators -> {cone.n_facets} facets in "
        f"{elapsed * 1e3:.1f} ms"
    )
    print(
        "Static margin at the nominal CoM (eq. 8, Q_w = I, p_w = middle of the soles): "
        f"{cone.margin(wrench, point):.2f}"
    )
    return 0


def _plan(args) -> int:
    from .planning.planner import CwcPlanner, region_of_kind
    from .planning.problem import BoundaryConditions
    from .planning.scenarios import get_scenario

    check_output_file(args.out, "plan file", "--out")
    scenario = get_scenario(args.scenario)
    robot = scenario.robot
    print(f"scenario {scenario.name}: {scenario.description}")
    if args.planner == "zmp":
        from .planning.zmp_baseline import plan_zmp

        plan = plan_zmp(
            scenario.schedule,
            robot.mass,
            robot.nominal_com_height,
            robot.name,
            initial_com=scenario.initial_com,
        )
    else:
        planner = CwcPlanner(
            scenario.schedule,
            robot.mass,
            robot.name,
            regions=region_of_kind(args.region or scenario.region, scenario.region),
            margin_lower_bound=scenario.margin_lower_bound
            if args.margin_floor is None
            else args.margin_floor,
            nominal_com_height=robot.nominal_com_height,
            objective=args.objective,
        )
        plan = planner.plan(
            BoundaryConditions(initial_com=scenario.initial_com), solver=args.solver
        )
        for line in planner.low_margin_warnings(plan):
            print(f"WARNING low margin: {line}", file=sys.stderr)
    print(plan.summary())
    print(f"wrote {plan.save(args.out)}")
    return 0


def _walk(args) -> int:
    from .walk import run_walk

    if args.live and args.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"warning: the live viewer will listen on {args.host}: anyone who can reach this "
            "machine can open it",
            file=sys.stderr,
        )
    result = run_walk(
        robot=args.robot,
        terrain=args.terrain,
        steps=args.steps,
        planner=args.planner,
        region=args.region,
        solver=args.solver,
        out=args.out,
        html=not args.no_html,
        progress=True,
        objective=args.objective,
        margin_floor=args.margin_floor or 0.0,
        footsteps=args.footsteps,
        command=["wholebody-cwc", *args.argv],
        momentum_passes=args.momentum_passes,
        simulate=not args.no_sim,
        friction_edges=args.friction_edges,
        com_height_floor=args.com_height_floor,
    )
    print(result.summary())
    if args.live:
        from .walk import show_live

        show_live(result, host=args.host)
    return 0


def _simulate(args) -> int:
    from .sim.simulation import Push, SimulationSettings
    from .walk import simulate_walk_folder

    settings = SimulationSettings(
        control_period=1.0 / args.control_rate,
        friction_scale=args.friction_scale,
        pushes=tuple(Push(time, impulse) for time, impulse in args.push or ()),
    )
    html = not args.no_html and (args.dir / "walk.html").is_file()
    result = simulate_walk_folder(args.dir, settings, progress=True, html=html)
    print(result.verdict())
    print(f"wrote {args.dir / 'sim.npz'}, {args.dir / 'sim.json'}"
          + (f", {args.dir / 'walk.html'} (with the simulated robot)" if html else ""))
    return 0


def _push(text: str):
    try:
        time, impulse = text.split(":")
        values = [float(x) for x in impulse.split(",")]
        time = float(time)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected TIME:IX,IY,IZ (seconds, then an impulse in N s, e.g. "
            "1.9:0,20,0)"
        ) from None
    if len(values) != 3 or not all(math.isfinite(x) for x in (time, *values)):
        raise argparse.ArgumentTypeError(f"{text!r}: expected TIME:IX,IY,IZ (4 finite numbers)")
    return time, tuple(values)


def _control_rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if value not in (1000.0, 500.0):
        raise argparse.ArgumentTypeError(f"{value:g} Hz; choose 1000 or 500")
    return value


def _regions(args) -> int:
    from .regions.cache import load_foot_regions, load_tilted_foot_regions, regenerate_regions
    from .robot.humanoid import Humanoid
    from .walk import builtin_course_tilts

    humanoid = Humanoid.from_name(args.robot)
    path = regenerate_regions(
        humanoid,
        seed=args.seed,
        n_samples=args.samples,
        progress=True,
        tilts=builtin_course_tilts(humanoid),
    )
    for region in load_foot_regions(args.robot, path).values():
        print(region.summary())
    for region in load_tilted_foot_regions(args.robot, path):
        print(region.summary())
    print(f"wrote {path}")
    return 0


def _compare(args) -> int:
    from .experiments import format_summary, run_comparison

    check_output_folder(args.out)
    summary = run_comparison(args.scenario, args.out, progress=True)
    print(format_summary(summary))
    print(f"wrote {args.out}")
    return 0


def _names(text: str) -> tuple[str, ...]:
    names = tuple(name.strip() for name in text.split(",") if name.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names nothing; give comma-separated names")
    return names


def _numbers(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in _names(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not comma-separated numbers") from None


def _experiment(args) -> int:
    from dataclasses import replace

    from .physics_experiments import ExperimentConfig, format_table, run_experiment

    check_output_folder(args.out)
    config = ExperimentConfig.quick() if args.quick else ExperimentConfig()
    changes = {key: getattr(args, key) for key in ("robots", "terrains", "planners", "mus",
                                                  "phases", "directions")
               if getattr(args, key) is not None}
    if args.controller is not None:
        changes["controllers"] = (("open-loop", "replan") if args.controller == "all"
                                  else (args.controller,))
    config = replace(config, **changes)
    result = run_experiment(args.kind, args.out, config, workers=args.workers,
                            scheduler=args.scheduler)
    print(format_table(args.kind, result["rows"]))
    for failure in result["failures"]:
        print(f"task {failure['key']} failed: {failure['error']}")
    print(f"{result['ran']} tasks run, {result['skipped']} already done, "
          f"{len(result['failures'])} failed; {result['wall_s']:.0f} s on "
          f"{result['workers']} workers ({result['scheduler']})")
    print(f"wrote {Path(args.out) / 'summary.json'}")
    return 0 if not result["failures"] else 2


def _bench(args) -> int:
    from .benchmark import SCALING_KNOTS, format_table, run_benchmarks, save_json
    from .solvers.registry import BACKENDS

    if args.json is not None:
        check_output_file(args.json, "benchmark JSON file", "--json")
    if args.solvers is not None:
        names = [name.strip() for name in args.solvers.split(",")]
        known = list(BACKENDS)
        unknown = [name for name in names if name not in known]
        if not names or unknown:
            raise SolverError(
                f"--solvers {args.solvers!r}: unknown backend(s) {unknown}; choose from "
                f"{', '.join(known)} (comma-separated)."
            )
    # ProxSuite's row takes ~100 s: not in a quick run unless asked for
    default = "knot-ipm,piqp,clarabel" if args.quick else "knot-ipm,piqp,clarabel,proxsuite"
    solvers = tuple((args.solvers or default).split(","))
    scaling = SCALING_KNOTS if not args.quick else (250, 500)
    # re-plan rows (replan-1.6s, replan-1.6s-cold): perturbed states a start time
    samples = 0 if args.no_replan else (3 if args.quick else 8)
    result = run_benchmarks(solvers, repeat=args.repeat, scaling=scaling, cvxpy=not args.no_cvxpy,
                            replan_samples=samples)
    print(format_table(result))
    if args.json:
        print(f"wrote {save_json(result, args.json)}")
    return 0


REGIONS = list(REGION_NAMES + REGION_KINDS)
SOLVER_HELP = (
    "QP backend: knot-ipm, piqp, proxsuite, clarabel (default: knot-ipm; clarabel for "
    "ellipsoids)"
)


def _margin(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (a margin, e.g. 5)") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected a finite margin >= 0 (0 is the CWC criterion, eq. 4)"
        )
    return value


def _objective_options(parser: argparse.ArgumentParser, floor_default: str) -> None:
    parser.add_argument(
        "--objective",
        default="robust",
        choices=["robust", "paper"],
        help="CWC objective: robust (the smallest margin first, a centred, level, calm CoM) or "
        "paper (eq. 23 exactly) (default: robust)",
    )
    parser.add_argument(
        "--margin-floor",
        type=_margin,
        default=None,
        metavar="X",
        help=f"every knot's CWC margin must reach X (default: {floor_default}); a plan whose "
        "smallest margin is at or below 1%% of the robot's weight prints a warning",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``wholebody-cwc``."""
    parser = argparse.ArgumentParser(
        prog="wholebody-cwc",
        description="Robust humanoid walking by convex optimization of the contact wrench cone "
        "margin (Dai & Tedrake, Humanoids 2016). Without a command: walk.",
    )
    sub = parser.add_subparsers(dest="command")

    walk = sub.add_parser("walk", help="the main job: plan, track and animate a walk (default)")
    walk.add_argument("--robot", default="talos", help="robot: talos or g1 (default: talos)")
    walk.add_argument(
        "--terrain",
        default="flat",
        choices=["flat", "tilted", "stairs"],
        help="terrain (default: flat)",
    )
    walk.add_argument(
        "--steps",
        type=_positive_int,
        default=None,
        help="number of footsteps (default: 6 on flat ground, all on the others)",
    )
    walk.add_argument(
        "--planner", default="cwc", choices=["cwc", "zmp"], help="centroidal planner (default: cwc)"
    )
    walk.add_argument(
        "--region",
        default=None,
        choices=REGIONS,
        help="CoM region of the CWC planner (default: derived, on every course)",
    )
    walk.add_argument("--solver", default=None, help=SOLVER_HELP)
    walk.add_argument(
        "--footsteps",
        type=Path,
        default=None,
        metavar="FILE",
        help="your course instead of --terrain: a TOML/JSON file with terrain surfaces, "
        "footsteps, friction and per-step durations (docs/terrain.md; e.g. "
        "examples/tilted_stones.toml)",
    )
    _objective_options(walk, "0")
    walk.add_argument(
        "--out",
        type=_path,
        default=Path("out/walk"),
        help="output folder (default: out/walk); written as a unit: the files appear with "
        "manifest.json only when the walk succeeded, an earlier walk's files are replaced",
    )
    walk.add_argument("--no-html", action="store_true", help="skip the Meshcat animation")
    walk.add_argument(
        "--momentum-passes",
        type=_passes,
        default=1,
        metavar="N",
        help="CWC re-plans about the angular momentum the body makes by itself, so the tracked "
        "motion keeps the plan's momentum and margin (0: the plain plan; default 1)",
    )
    walk.add_argument(
        "--friction-edges",
        type=_friction_edges,
        default=None,
        metavar="N",
        help="edges of each contact point's linearized friction cone (default: 4, the paper's "
        "square pyramid with mu/sqrt(2) along the sole's axes, where every sole is level; 8, "
        "0.92 mu in every direction, on a course with a tilted sole)",
    )
    walk.add_argument(
        "--com-height-floor",
        type=_fraction,
        default=None,
        metavar="F",
        help="keep the CWC plan's CoM at least F times the nominal CoM height above the mean "
        "stance-sole height (e.g. 0.9: no deep squat on the stairs; default: the kinematics "
        "alone)",
    )
    walk.add_argument(
        "--no-sim", action="store_true",
        help="skip the MuJoCo simulation of the motion (sim.npz, sim.json)",
    )
    walk.add_argument(
        "--live",
        action="store_true",
        help="then show the walk in a live Meshcat viewer until Enter is pressed",
    )
    walk.add_argument(
        "--host",
        default="127.0.0.1",
        help="address the --live viewer listens on (default 127.0.0.1: this machine only)",
    )
    walk.set_defaults(func=_walk)

    simulate = sub.add_parser(
        "simulate",
        help="execute a walk's motion in MuJoCo (inverse-dynamics controller on ProxSuite)",
    )
    simulate.add_argument("dir", type=_path, metavar="DIR",
                          help="output folder of `wholebody-cwc walk` (plan.json, motion.npz)")
    simulate.add_argument(
        "--control-rate", type=_control_rate, default=500.0, metavar="HZ",
        help="controller rate: 1000 or 500 Hz (default 500, measured equivalent to 1000 at half "
        "the cost; MuJoCo steps at 1 kHz)",
    )
    simulate.add_argument(
        "--friction-scale", type=_positive_float, default=1.0, metavar="X",
        help="multiply the ground's friction by X (the controller keeps the plan's mu)",
    )
    simulate.add_argument(
        "--push", type=_push, action="append", metavar="TIME:IX,IY,IZ",
        help="push the base with an impulse [N s] over 0.1 s from TIME [s] (repeatable)",
    )
    simulate.add_argument(
        "--no-html", action="store_true",
        help="keep DIR/walk.html as it is (default: re-written with the simulated robot)",
    )
    simulate.set_defaults(func=_simulate)

    plan = sub.add_parser("plan", help="plan a scenario, write the plan file")
    plan.add_argument(
        "--scenario",
        default="paper-flat",
        help="scenario: paper-flat or paper-tilted (default: paper-flat)",
    )
    plan.add_argument(
        "--planner", default="cwc", choices=["cwc", "zmp"], help="planner (default: cwc)"
    )
    plan.add_argument("--solver", default=None, help=SOLVER_HELP)
    _objective_options(plan, "the scenario's: 0 on paper-flat, 5 on paper-tilted")
    plan.add_argument(
        "--region",
        default=None,
        choices=REGIONS,
        help="CoM admissible region (default: the scenario's: paper-box for the paper's "
        "scenarios; derived from the kinematics otherwise)",
    )
    plan.add_argument(
        "--out",
        type=_path,
        default=Path("out/plan.json"),
        help="plan file to write (default: out/plan.json)",
    )
    plan.set_defaults(func=_plan)

    compare = sub.add_parser(
        "compare", help="the paper's experiment: every planner, figures, table"
    )
    compare.add_argument(
        "--scenario",
        default="paper-flat",
        choices=["paper-flat", "paper-tilted"],
        help="scenario (default: paper-flat)",
    )
    compare.add_argument(
        "--out", type=_path, default=Path("out/compare"),
        help="output folder (default: out/compare), written as a unit with a manifest.json",
    )
    compare.set_defaults(func=_compare)

    experiment = sub.add_parser(
        "experiment",
        help="the paper's claims in physics: slip (friction sweep) or push (largest impulse "
        "survived), CWC against ZMP plans, run as tasks on Dask",
    )
    experiment.add_argument("kind", choices=["slip", "push"], help="which experiment")
    experiment.add_argument("--robot", dest="robots", type=_names, default=None,
                            help="robots, comma-separated (default: talos,g1)")
    experiment.add_argument("--terrain", dest="terrains", type=_names, default=None,
                            help="terrains, comma-separated (default: flat,tilted,stairs)")
    experiment.add_argument("--planner", dest="planners", type=_names, default=None,
                            help="planners, comma-separated: zmp, cwc-polytope-robust, "
                            "cwc-polytope-paper, cwc-ellipsoid-robust, cwc-ellipsoid-paper "
                            "(default: all)")
    experiment.add_argument("--mu", dest="mus", type=_numbers, default=None,
                            help="slip: ground friction coefficients (default "
                            "0.6,0.5,0.4,0.3,0.25,0.2,0.15,0.1)")
    experiment.add_argument("--phase", dest="phases", type=_names, default=None,
                            help="push: phases, comma-separated: mid-single, double, "
                            "touchdown (default: all)")
    experiment.add_argument("--directions", type=_numbers, default=None,
                            help="push: directions [deg], 0 forward, 90 left (default: "
                            "0,45,...,315)")
    experiment.add_argument("--controller", choices=["open-loop", "replan", "all"],
                            default=None,
                            help="push: track the plan open loop, re-plan it in the loop "
                            "(CWC polytope plans; docs/replanning.md), or both (default: "
                            "open-loop; --quick: all)")
    experiment.add_argument("--quick", action="store_true",
                            help="the minutes-long size: Talos on flat and tilted, ZMP and "
                            "robust CWC, mid single support, mu 0.4,0.3,0.2, both push "
                            "controllers")
    experiment.add_argument("--workers", type=_positive_int, default=None,
                            help="worker processes of the local Dask cluster (default: one "
                            "a core)")
    experiment.add_argument("--scheduler", default=None, metavar="ADDR",
                            help="address of an existing Dask scheduler (tcp://host:8786) "
                            "instead of a local cluster (docs/physics_experiments.md)")
    experiment.add_argument(
        "--out", type=_path, required=True,
        help="output folder: cases/, tasks/ (one result file a task), summary.json, figures/; "
        "a rerun skips finished tasks",
    )
    experiment.set_defaults(func=_experiment)

    regions = sub.add_parser(
        "regions",
        help="regenerate a robot's kinematic CoM-region cache (flat soles and the built-in "
        "courses' tilted soles)",
    )
    regions.add_argument("--robot", default="talos", help="robot name (default: talos)")
    regions.add_argument("--seed", type=_seed, default=0, help="random seed >= 0 (default 0)")
    regions.add_argument(
        "--samples", type=_positive_int, default=300, help="IK check points per foot (default 300)"
    )
    regions.set_defaults(func=_regions)

    info = sub.add_parser("info", help="robot summary and its double-support wrench cone")
    info.add_argument("--robot", default="talos", help="robot name (default: talos)")
    info.add_argument(
        "--mu", type=_friction, default=1.0, help="friction coefficient, 0 < mu <= 2 (default 1)"
    )
    info.set_defaults(func=_info)

    bench = sub.add_parser("bench", help="benchmark the planner's backends (table + JSON)")
    bench.add_argument(
        "--json", type=_path, default=None, help="write the rows to this JSON file"
    )
    bench.add_argument(
        "--repeat", type=_positive_int, default=5, help="runs per row (median; default 5)"
    )
    bench.add_argument(
        "--solvers",
        default=None,
        help="comma-separated backends for paper-flat (default knot-ipm,piqp,clarabel,proxsuite; "
        "--quick: knot-ipm,piqp,clarabel); piqp also gets the scaling sweep",
    )
    bench.add_argument(
        "--quick",
        action="store_true",
        help="only scaling-250 and scaling-500, and no ProxSuite row unless --solvers names it "
        "(ProxSuite needs ~100 s on paper-flat)",
    )
    bench.add_argument("--no-cvxpy", action="store_true", help="skip the cvxpy-clarabel row")
    bench.add_argument(
        "--no-replan", action="store_true",
        help="skip the receding-horizon rows replan-1.6s, replan-1.6s-cold and replan-1.6s-bbox "
        "(the default flat walk, 8 perturbed states at each of 8 start times; --quick: 3)",
    )
    bench.set_defaults(func=_bench)
    return parser


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled as an interrupt (the same clean-up)."""


def _on_sigterm(number, frame):
    note_interrupt(number)
    raise _Terminated


def _on_sigint(number, frame):
    note_interrupt(number)
    raise KeyboardInterrupt


def _quiet_unraisable(unraisable):
    """Hide a KeyboardInterrupt swallowed in a C callback (it is recorded, not lost)."""
    if issubclass(unraisable.exc_type, KeyboardInterrupt):
        return
    sys.__unraisablehook__(unraisable)


def main(argv: list[str] | None = None, *, restore_signals: bool = True) -> int:
    """Run ``wholebody-cwc`` with ``argv`` (exit codes in the module docstring).

    ``restore_signals=False`` (the console command, :func:`console`) keeps the interrupt
    handlers installed until the process exits: a Ctrl-C that arrives after the work was
    committed is then recorded instead of killing the exiting interpreter (exit status -2).
    """
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    argv = [arg for arg in argv if arg != "--debug"]
    parser = build_parser()
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        argv = ["walk", *argv]
    args = parser.parse_args(argv)
    args.argv = argv
    previous = previous_int = None
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
        previous_int = signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread
        pass
    sys.unraisablehook = _quiet_unraisable
    try:
        code = args.func(args)
        if interrupted():  # swallowed somewhere (a C callback): still an interrupt
            raise KeyboardInterrupt
        return code
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc()
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as error:  # OutputPathError included
        if debug:
            traceback.print_exc()
        print(f"error: {describe_os_error(error)}", file=sys.stderr)
        return 1
    except WholeBodyCwcError as error:
        if debug:
            traceback.print_exc()
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        if restore_signals:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
            if previous_int is not None:
                signal.signal(signal.SIGINT, previous_int)
            sys.unraisablehook = sys.__unraisablehook__
        elif previous_int is not None:  # the work is over: a late Ctrl-C changes nothing
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def console() -> None:
    """The ``wholebody-cwc`` console command: :func:`main`, then exit with its code."""
    sys.exit(main(restore_signals=False))


if __name__ == "__main__":
    console()
