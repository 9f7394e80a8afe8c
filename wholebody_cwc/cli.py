"""Command line: ``wholebody-cwc {info,plan,bench}``."""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

from .exceptions import WholeBodyCwcError


def _info(args) -> int:
    import numpy as np

    from .humanoid import Humanoid
    from .wrench_cone import ContactWrenchCone

    robot = Humanoid.from_name(args.robot)
    print(robot.summary())
    contacts = [robot.sole_contact(robot.q_nominal, foot, args.mu) for foot in ("left", "right")]
    start = time.perf_counter()
    cone = ContactWrenchCone.from_contacts(contacts)
    elapsed = time.perf_counter() - start
    weight = robot.mass * np.array([0.0, 0.0, 9.81])
    com = robot.nominal_com
    wrench = np.concatenate([weight, np.cross(com, weight)])
    point = np.mean([c.center for c in contacts], axis=0)
    print(
        f"Double-support CWC (mu = {args.mu}, 4-edge inner pyramids): "
        f"{cone.generators.shape[1]} generators -> {cone.n_facets} facets in "
        f"{elapsed * 1e3:.1f} ms"
    )
    print(
        f"Static margin at the nominal CoM (eq. 8, Q_w = I, p_w = middle of the soles): "
        f"{cone.margin(wrench, point):.2f}"
    )
    return 0


def _plan(args) -> int:
    from .cwc_planner import CwcPlanner
    from .cwc_problem import BoundaryConditions
    from .scenarios import get_scenario

    scenario = get_scenario(args.scenario)
    robot = scenario.robot
    print(f"scenario {scenario.name}: {scenario.description}")
    if args.planner != "cwc":
        raise WholeBodyCwcError(f"planner {args.planner!r} is not available; use --planner cwc.")
    planner = CwcPlanner(
        scenario.schedule,
        robot.mass,
        robot.name,
        regions=args.region,
        nominal_com_height=robot.nominal_com_height,
    )
    plan = planner.plan(BoundaryConditions(initial_com=scenario.initial_com), solver=args.solver)
    print(plan.summary())
    path = plan.save(args.out)
    print(f"wrote {path}")
    return 0


def _bench(args) -> int:
    from .benchmark import SCALING_KNOTS, format_table, run_benchmarks, save_json

    solvers = tuple(args.solvers.split(","))
    scaling = SCALING_KNOTS if not args.quick else (250, 500)
    result = run_benchmarks(solvers, repeat=args.repeat, scaling=scaling, cvxpy=not args.no_cvxpy)
    print(format_table(result))
    if args.json:
        print(f"wrote {save_json(result, args.json)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``wholebody-cwc``."""
    from .cwc_planner import DEFAULT_SOLVER

    parser = argparse.ArgumentParser(
        prog="wholebody-cwc",
        description="Robust humanoid walking by convex optimization of the contact wrench cone "
        "margin (Dai & Tedrake, Humanoids 2016).",
    )
    sub = parser.add_subparsers(dest="command")
    info = sub.add_parser("info", help="robot summary and its double-support wrench cone")
    info.add_argument("--robot", default="talos", help="robot name (default: talos)")
    info.add_argument("--mu", type=float, default=1.0, help="friction coefficient (default 1)")
    info.set_defaults(func=_info)

    plan = sub.add_parser("plan", help="plan a scenario with the CWC planner, write the plan file")
    plan.add_argument("--scenario", default="paper-flat", help="scenario (default: paper-flat)")
    plan.add_argument("--planner", default="cwc", choices=["cwc"], help="planner (default: cwc)")
    plan.add_argument(
        "--solver",
        default=DEFAULT_SOLVER,
        help=f"QP backend: piqp, proxsuite, clarabel (default: {DEFAULT_SOLVER})",
    )
    plan.add_argument(
        "--region",
        default="paper-box",
        choices=["paper-box"],
        help="CoM admissible region (default: paper-box)",
    )
    plan.add_argument(
        "--out",
        type=Path,
        default=Path("out/plan.json"),
        help="plan file to write (default: out/plan.json)",
    )
    plan.set_defaults(func=_plan)

    bench = sub.add_parser("bench", help="benchmark the planner's backends (table + JSON)")
    bench.add_argument("--json", type=Path, default=None, help="write the rows to this JSON file")
    bench.add_argument("--repeat", type=int, default=3, help="runs per row (median; default 3)")
    bench.add_argument(
        "--solvers",
        default="piqp,clarabel,proxsuite",
        help="comma-separated backends for paper-flat",
    )
    bench.add_argument("--quick", action="store_true", help="only scaling-250 and scaling-500")
    bench.add_argument("--no-cvxpy", action="store_true", help="skip the cvxpy-clarabel row")
    bench.set_defaults(func=_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``wholebody-cwc``."""
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["plan", *(argv or [])])
    try:
        return args.func(args)
    except WholeBodyCwcError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
