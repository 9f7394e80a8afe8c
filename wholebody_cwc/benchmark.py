"""Benchmarks of the CWC planner (``wholebody-cwc bench``): a printed table and JSON rows.

Rows are ``{case, solver, knots, n_variables, n_constraints, build_time_s, solve_time_s,
objective, status}`` [s], times being medians over ``repeat`` runs (plus ``solve_time_min_s``,
the fastest run: on a shared machine the least disturbed one). Timing never decides a test.
"""

from __future__ import annotations

import os
import platform
import statistics
from pathlib import Path

from .planning.planner import DEFAULT_SOLVER, CwcPlanner
from .planning.problem import BoundaryConditions
from .planning.scenarios import paper_flat, scaling_walk
from .planning.weights import CwcWeights
from .robot.humanoid import Humanoid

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


def _failed_row(case: str, solver: str, knots: int, error: Exception) -> dict:
    """A failing backend is a result, not a crash."""
    return {
        "case": case,
        "solver": solver,
        "knots": knots,
        "n_variables": None,
        "n_constraints": None,
        "build_time_s": None,
        "solve_time_s": None,
        "objective": None,
        "status": f"error: {error}",
    }


def _run_interleaved(runs: list[tuple], repeat: int, bar) -> list[dict]:
    """Time several (case, planner, boundary, solver) runs in ``repeat`` interleaved rounds.

    Round r runs every entry once before round r + 1 starts, so that a slow minute of this
    shared machine affects every entry of the group alike (a ratio between two rows of the
    group, e.g. time(4000) / time(500), then compares like with like). Each plan rebuilds its
    QP (``build_time_s``); the medians over the rounds are reported. ProxSuite (~100 s) runs
    once.
    """
    samples = [([], []) for _ in runs]
    plans: list = [None] * len(runs)
    errors: list = [None] * len(runs)
    for round_ in range(repeat):
        for i, (case, planner, boundary, solver) in enumerate(runs):
            if errors[i] is not None or (solver == "proxsuite" and round_ > 0):
                continue
            bar.set_postfix_str(f"{case} {solver} (round {round_ + 1}/{repeat})")
            planner._problems.clear()  # measure the build too
            try:
                plan = planner.plan(boundary, solver=solver)
            except Exception as error:  # noqa: BLE001 - reported in the table
                errors[i] = error
                continue
            plans[i] = plan
            samples[i][0].append(plan.solver["solve_time_s"])
            samples[i][1].append(plan.solver["build_time_s"])  # QP assembly (eqs. 10-18, 23)
            bar.update(1)
    rows = []
    for (case, planner, _, solver), plan, error, (solve, build) in zip(
        runs, plans, errors, samples, strict=True
    ):
        if error is not None:
            rows.append(_failed_row(case, solver, planner.schedule.n_knots, error))
            continue
        rows.append({
            "case": case,
            "solver": solver,
            "knots": plan.n_knots,
            "n_variables": plan.solver["n_variables"],
            "n_paper_variables": plan.solver["n_paper_variables"],
            "n_constraints": plan.solver["n_constraints"],
            "build_time_s": statistics.median(build),
            "solve_time_s": statistics.median(solve),
            "solve_time_min_s": min(solve),  # the least disturbed run (shared machine)
            "iterations": plan.solver["iterations"],
            "objective": plan.solver["objective"],
            "status": plan.solver["status"],
            "runs": len(solve),
        })
    return rows


def _run_cvxpy(case: str, plan_dict: dict, repeat: int) -> dict:
    from .solvers.cvxpy_reference import solve_reference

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


#: Re-plan benchmark (``replan-1.6s``): start times along the default flat walk and samples a
#: start time; perturbations: CoM offsets [m] and velocity kicks [m/s] in random horizontal
#: directions (seeded).
REPLAN_STARTS = 8
REPLAN_COM_OFFSET = (0.01, 0.04)
REPLAN_VELOCITY_KICK = (0.1, 0.3)
REPLAN_SEED = 19


def _percentile(values, q: float) -> float:
    import numpy as np

    return float(np.percentile(np.asarray(values, dtype=float), q))


def replan_benchmark(samples: int = 5, starts: int = REPLAN_STARTS, horizon: float = 1.6,
                     seed: int = REPLAN_SEED, cold: bool = True, progress: bool = True,
                     setup=None) -> list[dict]:
    """Rows ``replan-1.6s`` (kept), ``replan-1.6s-cold`` (rebuilt), ``replan-1.6s-bbox``.

    ``replan-1.6s-bbox`` keeps the structure too, with the momentum bound over the regions'
    bounding boxes (``momentum_bound="bounding-box"``: 1.8x fewer rows).

    The nominal plan is the default Talos flat walk's first CWC plan (:func:`run_walk`'s
    schedule, derived regions, :func:`walk_plan_weights`, the same boundary conditions; the
    walk's momentum re-plan, which needs the whole-body tracker, is left out). At ``starts``
    start times spread over the walk (each with a full horizon), one re-plan from the nominal
    state builds that start knot's problem, then ``samples`` re-plans from perturbed states
    (CoM offset of :data:`REPLAN_COM_OFFSET` m and velocity kick of
    :data:`REPLAN_VELOCITY_KICK` m/s, uniform, in a random horizontal direction each) are
    timed; the cold row re-plans the same states with a new
    :class:`~wholebody_cwc.planning.receding.RecedingHorizonPlanner` each time (problem built
    and analysed anew). ``solve_time_s`` is the median, ``solve_time_p95_s`` the 95th
    percentile of the re-plans' wall time [s] (update, solve, plan), ``cpu_time_s`` the median
    process time (less sensitive to the other processes of a shared machine).

    Args:
        samples: Perturbed states a start time.
        starts: Start times along the walk.
        horizon: Horizon [s].
        seed: Seed of the perturbations.
        cold: Also the ``replan-1.6s-cold`` row.
        progress: Progress bar.
        setup: ``(planner, nominal)`` to use instead of planning the walk (tests).
    """
    import time

    import numpy as np
    from tqdm import tqdm

    from .planning.receding import RecedingHorizonPlanner

    if setup is None:
        from .walk import walk_plan_weights, walk_schedule

        robot = Humanoid.from_name("talos")
        _, left, right, schedule = walk_schedule("flat", robot)
        planner = CwcPlanner(schedule, robot.mass, robot.name, regions="derived",
                             nominal_com_height=robot.nominal_com_height)
        final_com = schedule.phases[-1].support_center + [0.0, 0.0, robot.nominal_com_height]
        if not planner.regions[-1].contains(final_com, 0.0):
            final_com = None
        boundary = BoundaryConditions(initial_com=robot.nominal_com_over(left, right),
                                      final_com=final_com)
        nominal = planner.plan(boundary, weights=walk_plan_weights()[0])
    else:
        planner, nominal = setup
    grid = planner.schedule.t
    last = grid[-1] - horizon
    times = np.linspace(grid[0] + 0.2, max(grid[0] + 0.2, last), starts)
    rng = np.random.default_rng(seed)
    states = []
    for t in times:
        i0 = int(np.searchsorted(grid, t + 1e-9, side="right") - 1)
        for _ in range(samples):
            angle = rng.uniform(0.0, 2.0 * np.pi)
            direction = np.array([np.cos(angle), np.sin(angle), 0.0])
            offset = rng.uniform(*REPLAN_COM_OFFSET)
            kick = rng.uniform(*REPLAN_VELOCITY_KICK)
            states.append((float(t), nominal.r[i0] + offset * direction,
                           nominal.rd[i0] + kick * direction, nominal.k_G[i0]))
    kept = RecedingHorizonPlanner(planner, nominal, horizon)
    boxed = RecedingHorizonPlanner(planner, nominal, horizon, momentum_bound="bounding-box")
    bar = tqdm(total=2 * len(times) + len(states) * (2 + cold), desc="bench replan",
               disable=not progress)
    builds = {True: [], "bbox": []}
    for t in times:  # build every start knot's problem once (from the nominal state)
        for key, replanner in ((True, kept), ("bbox", boxed)):
            i0 = replanner.knots(t)[0]
            result = replanner.replan(t, nominal.r[i0], nominal.rd[i0], nominal.k_G[i0])
            builds[key].append(result.wall_time_s)
            bar.update(1)
    rows = []
    modes = [("replan-1.6s", True)] + ([("replan-1.6s-cold", False)] if cold else []) + [
        ("replan-1.6s-bbox", "bbox")]
    for case, keep in modes:
        wall, cpu, iterations, results = [], [], [], []
        for t, com, velocity, momentum in states:
            replanner = {True: kept, "bbox": boxed}.get(keep) or RecedingHorizonPlanner(
                planner, nominal, horizon)
            clock = time.process_time()
            result = replanner.replan(t, com, velocity, momentum)
            cpu.append(time.process_time() - clock)
            wall.append(result.wall_time_s)
            iterations.append(result.iterations)
            results.append(result)
            bar.update(1)
        statuses = [r.status for r in results]
        plan = next((r.plan for r in results if r.plan is not None), None)
        rows.append({
            "case": case,
            "solver": kept.backend.name,
            "knots": int(np.median([r.horizon_knots for r in results])),
            "n_variables": None if plan is None else plan.solver["n_variables"],
            "n_constraints": None if plan is None else plan.solver["n_constraints"],
            "build_time_s": statistics.median(builds[keep]) if keep else None,
            "solve_time_s": statistics.median(wall),
            "solve_time_p95_s": _percentile(wall, 95),
            "solve_time_min_s": min(wall),
            "cpu_time_s": statistics.median(cpu),
            "iterations": int(np.median(iterations)),
            "objective": None,
            "status": ", ".join(f"{s} {statuses.count(s)}" for s in dict.fromkeys(statuses)),
            "structure_reused": all(r.structure_reused for r in results) if keep else False,
            "momentum_bound": "bounding-box" if keep == "bbox" else "vertices (eq. 18)",
            "runs": len(results),
        })
    bar.close()
    return rows


def run_benchmarks(
    solvers=("knot-ipm", "piqp", "clarabel", "proxsuite"),
    repeat: int = 5,
    scaling=SCALING_KNOTS,
    cvxpy: bool = True,
    progress: bool = True,
    replan_samples: int = 0,
) -> dict:
    """Run every benchmark case; returns ``{"machine": ..., "rows": [...]}``.

    Each solver's scaling sweep is timed in interleaved rounds (:func:`_run_interleaved`), so
    that time(4000) / time(500) compares like with like on this shared machine; each backend's
    paper-flat runs go back to back.

    ``replan_samples`` > 0 adds the re-plan rows (:func:`replan_benchmark`, that many perturbed
    states a start time).

    Raises:
        InvalidInputError: ``repeat`` not a whole number >= 1, a knot count < 2, or solvers
            not a non-empty sequence of backend names.
    """
    from tqdm import tqdm

    from .exceptions import InvalidInputError
    from .solvers.registry import BACKENDS

    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise InvalidInputError(f"repeat = {repeat!r}; expected a whole number of runs >= 1.")
    if isinstance(solvers, str) or not solvers or any(s not in BACKENDS for s in solvers):
        raise InvalidInputError(
            f"solvers = {solvers!r}; expected a non-empty sequence of backend names from "
            f"{', '.join(BACKENDS)}."
        )
    if any(isinstance(n, bool) or not isinstance(n, int) or n < 2 for n in scaling):
        raise InvalidInputError(f"scaling = {scaling!r}; expected knot counts >= 2.")

    robot = Humanoid.from_name("talos")
    weights = CwcWeights()
    scenario = paper_flat(robot)

    def planner_for(schedule, region, objective="paper"):  # the paper's rows: eq. 23 exactly
        return CwcPlanner(schedule, robot.mass, robot.name, regions=region,
                          nominal_com_height=robot.nominal_com_height, objective=objective)

    flat = planner_for(scenario.schedule, "paper-box")
    robust = planner_for(scenario.schedule, "paper-box", "robust")
    flat_boundary = BoundaryConditions(initial_com=scenario.initial_com)
    ellipsoid = planner_for(scenario.schedule, "paper-ellipsoid")
    sweep = {}
    for n in scaling:
        walk = scaling_walk(n, robot)
        sweep[n] = (planner_for(walk.schedule, "paper-box"),
                    BoundaryConditions(initial_com=walk.initial_com))
    sweep_solvers = [DEFAULT_SOLVER]
    if "piqp" in solvers and DEFAULT_SOLVER != "piqp":  # the general sparse solver, to compare
        sweep_solvers.append("piqp")
    # each backend's paper-flat runs back to back (after another solver, a plan starts with
    # cold caches: its build took 11 ms instead of 7); each scaling sweep interleaved
    groups = [[("paper-flat", flat, flat_boundary, solver)] for solver in solvers] + [
        [("paper-flat-robust", robust, flat_boundary, solver)]
        for solver in (DEFAULT_SOLVER, "piqp") if solver in solvers or solver == DEFAULT_SOLVER
    ] + [
        [("paper-flat-ellipsoid", ellipsoid, flat_boundary, "clarabel")],
    ] + [
        [(f"scaling-{n}", *sweep[n], solver) for n in scaling] for solver in sweep_solvers
    ]
    total = sum(1 if run[3] == "proxsuite" else repeat for group in groups for run in group)
    bar = tqdm(total=total + 2 * cvxpy, desc="bench", disable=not progress)
    rows = []
    for group in groups:
        rows += _run_interleaved(group, repeat, bar)
        last_flat = group[0][0] == "paper-flat" and group[0][3] == solvers[-1]
        if cvxpy and (last_flat or group[0][0] == "paper-flat-ellipsoid"):
            # the same problem modelled in cvxpy (what a researcher would otherwise write)
            case, planner, boundary, _ = group[0]
            bar.set_postfix_str(f"{case} cvxpy-clarabel")
            reference = planner.plan(boundary, weights).to_dict()
            rows.append(_run_cvxpy(case, reference, repeat))
            bar.update(1)
    bar.close()
    if replan_samples:
        rows += replan_benchmark(replan_samples, progress=progress)
    return {"machine": machine_info(), "rows": rows}


def format_table(result: dict) -> str:
    """The benchmark rows as a text table."""
    header = (
        f"{'case':<22}{'solver':<16}{'knots':>6}{'vars':>8}{'rows':>8}{'build s':>9}"
        f"{'solve s':>9}{'p95 s':>9}{'iter':>6}  {'objective':>14}  status"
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
            f"{fmt(row.get('build_time_s'), '>9.3f')}{fmt(row.get('solve_time_s'), '>9.4f')}"
            f"{fmt(row.get('solve_time_p95_s'), '>9.4f')}"
            f"{fmt(row.get('iterations'), '>6')}  {fmt(row.get('objective'), '>14.6f')}  "
            f"{row['status']}"
        )
    machine = result["machine"]
    lines.append(f"machine: {machine['cpu']}, {machine['cores']} cores, Python {machine['python']}")
    return "\n".join(lines)


def save_json(result: dict, path: str | Path) -> Path:
    """Write the benchmark result as JSON."""
    from .fileio import atomic_write, dumps_json, provenance

    return atomic_write(Path(path), dumps_json({**result, "provenance": provenance()}))
