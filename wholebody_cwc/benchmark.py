"""Benchmarks of the CWC planner (``wholebody-cwc bench``): a printed table and JSON rows.

Rows are ``{case, solver, knots, n_variables, n_constraints, build_time_s, solve_time_s,
objective, status}``, times being medians over ``repeat`` runs. Timing never decides a test.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
from pathlib import Path

from .cwc_planner import DEFAULT_SOLVER, CwcPlanner
from .cwc_problem import BoundaryConditions
from .humanoid import Humanoid
from .scenarios import paper_flat, scaling_walk
from .weights import CwcWeights

SCALING_KNOTS = (250, 500, 1000, 2000, 4000)


def machine_info() -> dict:
    """CPU model, core count, Python and platform of this machine."""
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def _run_backend(case: str, planner: CwcPlanner, boundary, solver: str, repeat: int) -> dict:
    solve, build, plan = [], [], None
    for _ in range(repeat):
        planner._problems.clear()  # measure the build too
        plan = planner.plan(boundary, solver=solver)
        solve.append(plan.solver["solve_time_s"])
        build.append(plan.solver["build_time_s"])  # QP assembly (eqs. 10-18, 23)
    return {
        "case": case,
        "solver": solver,
        "knots": plan.n_knots,
        "n_variables": plan.solver["n_variables"],
        "n_paper_variables": plan.solver["n_paper_variables"],
        "n_constraints": plan.solver["n_constraints"],
        "build_time_s": statistics.median(build),
        "solve_time_s": statistics.median(solve),
        "iterations": plan.solver["iterations"],
        "objective": plan.solver["objective"],
        "status": plan.solver["status"],
        "runs": repeat,
    }


def _run_cvxpy(case: str, plan_dict: dict, repeat: int) -> dict:
    from .cvxpy_reference import solve_reference

    results = [solve_reference(plan_dict) for _ in range(repeat)]
    last = results[-1]
    return {
        "case": case,
        "solver": "cvxpy-clarabel",
        "knots": len(plan_dict["knots"]["t"]),
        "n_variables": last["n_variables"],
        "n_paper_variables": last["n_variables"],
        "n_constraints": last["n_constraints"],
        "build_time_s": statistics.median(r["build_time_s"] for r in results),
        "solve_time_s": statistics.median(r["solve_time_s"] for r in results),
        "iterations": None,
        "objective": last["objective"],
        "status": last["status"],
        "runs": repeat,
    }


def run_benchmarks(
    solvers=("knot-ipm", "piqp", "clarabel", "proxsuite"),
    repeat: int = 5,
    scaling=SCALING_KNOTS,
    cvxpy: bool = True,
    progress: bool = True,
) -> dict:
    """Run every benchmark case; returns ``{"machine": ..., "rows": [...]}``."""
    from tqdm import tqdm

    robot = Humanoid.from_name("talos")
    weights = CwcWeights()
    scenario = paper_flat(robot)
    # (case, region, solver): the paper's QP and SOCP on paper-flat, then the scaling sweep
    tasks = [("paper-flat", "paper-box", solver) for solver in solvers]
    if cvxpy:
        tasks.append(("paper-flat", "paper-box", "cvxpy-clarabel"))
    tasks.append(("paper-flat-ellipsoid", "paper-ellipsoid", "clarabel"))
    if cvxpy:
        tasks.append(("paper-flat-ellipsoid", "paper-ellipsoid", "cvxpy-clarabel"))
    tasks += [(f"scaling-{n}", "paper-box", DEFAULT_SOLVER) for n in scaling]
    if "piqp" in solvers and DEFAULT_SOLVER != "piqp":  # the general sparse solver, to compare
        tasks += [(f"scaling-{n}", "paper-box", "piqp") for n in scaling]
    rows = []
    references: dict[str, dict] = {}
    bar = tqdm(tasks, desc="bench", disable=not progress)
    for case, region, solver in bar:
        bar.set_postfix_str(f"{case} {solver}")
        if case.startswith("paper-flat"):
            schedule, initial = scenario.schedule, scenario.initial_com
        else:
            walk = scaling_walk(int(case.split("-")[1]), robot)
            schedule, initial = walk.schedule, walk.initial_com
        planner = CwcPlanner(
            schedule,
            robot.mass,
            robot.name,
            regions=region,
            nominal_com_height=robot.nominal_com_height,
        )
        boundary = BoundaryConditions(initial_com=initial)
        if solver == "cvxpy-clarabel":
            if case not in references:
                references[case] = planner.plan(boundary, weights).to_dict()
            rows.append(_run_cvxpy(case, references[case], repeat))
            continue
        runs = 1 if solver == "proxsuite" else repeat
        try:
            row = _run_backend(case, planner, boundary, solver, runs)
        except Exception as error:  # a failing backend is a result, not a crash
            row = {
                "case": case,
                "solver": solver,
                "knots": schedule.n_knots,
                "n_variables": None,
                "n_constraints": None,
                "build_time_s": None,
                "solve_time_s": None,
                "objective": None,
                "status": f"error: {error}",
            }
        rows.append(row)
    return {"machine": machine_info(), "rows": rows}


def format_table(result: dict) -> str:
    """The benchmark rows as a text table."""
    header = (
        f"{'case':<22}{'solver':<16}{'knots':>6}{'vars':>8}{'rows':>8}{'build s':>9}"
        f"{'solve s':>9}{'iter':>6}  {'objective':>14}  status"
    )
    lines = [header, "-" * len(header)]
    for row in result["rows"]:

        def fmt(value, spec):
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                return format(value, spec)
            return "-".rjust(int(spec[1:].split(".")[0].rstrip("df")))

        lines.append(
            f"{row['case']:<22}{row['solver']:<16}{row['knots']:>6}"
            f"{fmt(row.get('n_variables'), '>8')}{fmt(row.get('n_constraints'), '>8')}"
            f"{fmt(row.get('build_time_s'), '>9.3f')}{fmt(row.get('solve_time_s'), '>9.3f')}"
            f"{fmt(row.get('iterations'), '>6')}  {fmt(row.get('objective'), '>14.6f')}  "
            f"{row['status']}"
        )
    machine = result["machine"]
    lines.append(f"machine: {machine['cpu']}, {machine['cores']} cores, Python {machine['python']}")
    return "\n".join(lines)


def save_json(result: dict, path: str | Path) -> Path:
    """Write the benchmark result as JSON."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))
    return path
