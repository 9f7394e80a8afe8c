"""The paper's two experiments end to end (Sec. IV): every planner on a scenario, with figures.

:func:`run_comparison` plans a scenario with the CWC planner (polytopic CoM region, a QP; and
ellipsoidal region, an SOCP) and with the ZMP baseline, evaluates every plan (true CWC margin,
contact forces against the linearized friction pyramid and the exact Coulomb cone), and writes
the plan files, the figures named after the paper's (``fig5_com.png`` ...) and a summary
(``summary.json``; :func:`format_summary` prints it as a table beside the paper's numbers).
See ``docs/experiments.md`` for the results.

Tilted terrain: the objective (eq. 23) is a *sum* over the knots, so with ``ε >= 0`` only
(the CWC criterion, eq. 4) the optimum on paper-tilted sits at ε = 0 at ~49 knots: a 15 deg
tilt with μ = 0.4 and the 4-edge inner pyramid leave a static single-support margin of only
~12.3, and trading those knots' margin for a smoother CoM pays. The paper reports margins that
"stay uniformly positive", so the tilted experiment asks for it explicitly with the planner's
lower bound ``ε >= ε_min = 5`` (``Scenario.margin_lower_bound``; feasible up to ~12).
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .benchmark import machine_info
from .exceptions import InvalidInputError
from .fileio import atomic_write, dumps_json
from .planning.evaluation import evaluate_plan
from .planning.planner import CwcPlanner
from .planning.problem import BoundaryConditions
from .planning.scenarios import get_scenario, scaling_walk
from .planning.zmp_baseline import plan_zmp

#: Planner names: the CWC planner with the paper's box (QP) or ellipsoid (SOCP) CoM region, and
#: the ZMP baseline (Tedrake et al. 2015).
PLANNERS = ("cwc-polytope", "cwc-ellipsoid", "zmp")
#: Files a comparison writes into its folder (an earlier run's not written again are removed).
COMPARE_FILES = ("plan_*.json", "summary.json", "figures/*.png", "figures/*.pdf")
#: Figure labels of the planners.
LABELS = {
    "cwc-polytope": "CWC, polytopic CoM region",
    "cwc-ellipsoid": "CWC, ellipsoidal CoM region",
    "zmp": "ZMP planner",
}
_REGIONS = {"cwc-polytope": "paper-box", "cwc-ellipsoid": "paper-ellipsoid"}
#: Knot counts of the scaling study (Fig. 8), run with the flat experiment.
SCALING_KNOTS = (100, 250, 500, 1000)
#: The paper's reported numbers (Sec. IV; Atlas, Intel i7, Mosek 8 beta / Gurobi).
PAPER_RESULTS = {
    "paper-flat": {
        "robot": "Atlas",
        "knots": 549,
        "n_variables": 9333,
        "solve_time_s": {"cwc-polytope": 3.5, "cwc-ellipsoid": 1.8},
        "solver": {"cwc-polytope": "Mosek 8 beta", "cwc-ellipsoid": "Mosek 8 beta"},
        "machine": "Intel i7",
    },
    "paper-tilted": {
        "robot": "Atlas",
        "knots": 268,
        "n_variables": 4556,
        "solve_time_s": {"cwc-polytope": 7.5, "cwc-ellipsoid": 2.1},
        "solver": {"cwc-polytope": "Gurobi", "cwc-ellipsoid": "Mosek 8 beta"},
        "machine": "Intel i7",
    },
}


def _log(progress: bool, message: str) -> None:
    if progress:
        print(f"[{time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def _plan_cwc(scenario, name: str, margin_lower_bound: float, repeat: int):
    robot = scenario.robot
    start = time.perf_counter()
    planner = CwcPlanner(
        scenario.schedule,
        robot.mass,
        robot.name,
        regions=_REGIONS[name],
        nominal_com_height=robot.nominal_com_height,
        margin_lower_bound=margin_lower_bound,
        objective="paper",  # the paper's experiment: eq. 23 exactly
    )
    boundary = BoundaryConditions(initial_com=scenario.initial_com)
    plan = planner.plan(boundary)
    wall = time.perf_counter() - start
    times = [plan.solver["solve_time_s"]]
    for _ in range(repeat - 1):  # same problem, data only; the solver time is what varies
        times.append(planner.plan(boundary).solver["solve_time_s"])
    return plan, times, wall


def _plan_zmp(scenario, repeat: int):
    robot = scenario.robot
    times, plan, wall = [], None, 0.0
    for _ in range(repeat):
        start = time.perf_counter()
        plan = plan_zmp(
            scenario.schedule,
            robot.mass,
            robot.nominal_com_height,
            robot.name,
            initial_com=scenario.initial_com,
        )
        wall = time.perf_counter() - start
        times.append(plan.solver["solve_time_s"])
    return plan, times, wall


def _friction_record(evaluation) -> dict:
    worst = evaluation.worst_friction
    return {
        "n_violations": evaluation.n_friction_violations,
        "violation_knots": evaluation.friction_violation_knots.tolist(),
        "worst_knot": worst["knot"],
        "worst_t_s": worst["t"],
        "worst_ratio": worst["ratio"],
        "worst_mu": worst["mu"],
        "worst_usage": worst["usage"],
        "worst_contact": worst["contact"],
        "worst_point_ratio": worst["point_ratio"],
        "worst_excess_N": worst["excess"],
        "n_not_reproduced": evaluation.n_not_reproduced,
        "max_usage": float(np.nanmax(evaluation.friction_usage)),
    }


def _record(name: str, plan, times: list, wall: float, pyramid, coulomb, lower: float) -> dict:
    margin = pyramid.margin  # the true margin (eq. 8) of the plan's wrench, 4-edge inner pyramid
    worst = int(np.argmin(margin))
    n_zmp = int(np.count_nonzero(coulomb.zmp_defined))
    return {
        "planner": name,
        "label": LABELS[name],
        "solver": plan.solver["name"],
        "knots": plan.n_knots,
        "n_paper_variables": plan.solver.get("n_paper_variables", 0),
        "n_variables": plan.solver["n_variables"],
        "n_constraints": plan.solver["n_constraints"],
        "solve_time_s": statistics.median(times),
        "solve_times_s": times,
        "first_run_wall_time_s": wall,
        "margin_lower_bound": lower if name != "zmp" else None,
        "margin_min": float(margin[worst]),
        "margin_min_knot": worst,
        "margin_min_t_s": float(plan.t[worst]),
        "margin_mean": float(margin.mean()),
        "n_negative_margin": len(pyramid.margin_violations),
        "negative_margin_knots": pyramid.margin_violations.tolist(),
        "planned_margin_min": float(plan.margin.min()),
        "friction_pyramid": _friction_record(pyramid),
        "friction_coulomb": _friction_record(coulomb),
        "max_k_G_l1": float(plan.k_G_l1.max()),
        "max_k_G_l1_walking": float(plan.k_G_l1[_walking_knots(plan)].max()),
        "max_s": float(plan.s.max()),
        "max_com_acceleration": float(np.linalg.norm(plan.rdd, axis=1).max()),
        "com_height_range_m": [float(plan.r[:, 2].min()), float(plan.r[:, 2].max())],
        "zmp_knots": n_zmp,
        "zmp_outside": coulomb.n_zmp_outside if n_zmp else None,
        "integration_residual": float(plan.integration_residuals().max()),
    }


def _walking_knots(plan) -> np.ndarray:
    """Steady-walking knots: from the end of the first single support to the start of the last.

    All knots if there are fewer than three single supports.
    """
    singles = [phase for phase in plan.phases if phase.get("kind") == "single"]
    if len(singles) < 3:
        return np.ones(plan.n_knots, bool)
    return (plan.t >= singles[0]["end"] - 1e-9) & (plan.t <= singles[-1]["start"] + 1e-9)


def _com_distance(plan, reference) -> dict:
    distance = np.linalg.norm(plan.r[:, :2] - reference.r[:, :2], axis=1)
    knot = int(np.argmax(distance))
    walking = _walking_knots(plan)
    return {
        "max_m": float(distance[knot]),
        "knot": knot,
        "t_s": float(plan.t[knot]),
        "mean_m": float(distance.mean()),
        "max_walking_m": float(distance[walking].max()),
        "mean_walking_m": float(distance[walking].mean()),
        "max_x_m": float(np.abs(plan.r[:, 0] - reference.r[:, 0]).max()),
        "max_y_m": float(np.abs(plan.r[:, 1] - reference.r[:, 1]).max()),
    }


def _scaling_rows(robot, knots: Sequence[int], repeat: int, progress: bool) -> list[dict]:
    rows = []
    for n in knots:
        walk = scaling_walk(int(n), robot)
        for name in ("cwc-polytope", "cwc-ellipsoid"):
            plan, times, _ = _plan_cwc(walk, name, 0.0, repeat)
            rows.append(
                {
                    "case": f"scaling-{n}",
                    "solver": f"{name.split('-')[1]} ({plan.solver['name']})",
                    "planner": name,
                    "knots": plan.n_knots,
                    "n_variables": plan.solver["n_variables"],
                    "n_paper_variables": plan.solver["n_paper_variables"],
                    "solve_time_s": statistics.median(times),
                    "solve_times_s": times,
                }
            )
            _log(
                progress,
                f"  scaling {plan.n_knots} knots, {name}: "
                f"{rows[-1]['solve_time_s']:.3f} s (median of {repeat})",
            )
    return rows


def _footstep_polygons(plan) -> list[np.ndarray]:
    seen, polygons = set(), []
    for phase in plan.phases:
        for contact in phase["contacts"]:
            if contact["name"] not in seen:
                seen.add(contact["name"])
                polygons.append(np.asarray(contact["points"], float))
    return polygons


def _figures(scenario_name, plans, evaluations, scaling, fig_dir: Path) -> dict:
    from .viz import plots

    labelled = {LABELS[name]: plan for name, plan in plans.items()}
    any_plan = next(iter(plans.values()))
    footsteps = _footstep_polygons(any_plan)
    files = {}
    cwc = [name for name in ("cwc-polytope", "cwc-ellipsoid") if name in plans]
    tilted = scenario_name == "paper-tilted"
    if tilted:
        from .contact.terrain import Terrain

        files["fig9"] = plots.plot_com_terrain(
            labelled, Terrain.tilted_course(), fig_dir / "fig9_com_terrain.png", footsteps
        )
    else:
        files["fig5"] = plots.plot_com(
            labelled, fig_dir / "fig5_com.png", [p[:, :2] for p in footsteps]
        )
    momentum_fig = "fig11" if tilted else "fig6"
    for letter, name in zip("ab", cwc, strict=False):
        region = name.split("-")[1]
        files[f"{momentum_fig}{letter}"] = plots.plot_momentum(
            plans[name], fig_dir / f"{momentum_fig}{letter}_momentum_{region}.png", LABELS[name]
        )
    margin_fig = "fig12" if tilted else "fig7"
    files[margin_fig] = plots.plot_margins(labelled, fig_dir / f"{margin_fig}_margins.png")
    if scaling:
        files["fig8"] = plots.plot_solve_times(scaling, fig_dir / "fig8_solve_times.png")
    if tilted and "zmp" in plans:
        knot = evaluations["zmp"]["coulomb"].worst_friction_knot
        forces, notes = {}, {}
        for name in plans:
            evaluation = evaluations[name]["coulomb"]
            forces[LABELS[name]] = evaluation.contact_forces[knot]
            pyramid = evaluations[name]["pyramid"]
            notes[LABELS[name]] = (
                f"margin {pyramid.margin[knot]:.1f}; friction usage "
                f"{evaluation.friction_usage[knot]:.2f} (Coulomb)"
            )
        files["fig10"] = plots.plot_contact_forces(
            labelled, forces, knot, fig_dir / "fig10_contact_forces.png", notes
        )
    return {key: str(path) for key, path in files.items()}


def run_comparison(
    scenario_name: str,
    out_dir,
    progress: bool = True,
    *,
    planners: Sequence[str] = PLANNERS,
    figures: bool = True,
    repeat: int = 3,
    scaling: Sequence[int] | None = None,
    margin_lower_bound: float | None = None,
) -> dict:
    """Run the paper's experiment on a scenario: plan, evaluate, write plans, figures, summary.

    Every planner of ``planners`` runs on the scenario (the CWC planners with
    ε >= ``margin_lower_bound``); every plan is evaluated (true CWC margin with the 4-edge inner
    pyramid; contact forces with that pyramid, the planner's friction model, and with the exact
    Coulomb cone) and written to ``out_dir/plan_<planner>.json``. Figures go to
    ``out_dir/figures/`` (paper-flat: Figs. 5-8; paper-tilted: Figs. 9-12), the summary to
    ``out_dir/summary.json``.

    Args:
        scenario_name: ``"paper-flat"`` or ``"paper-tilted"`` (any :func:`get_scenario` name).
        out_dir: Output directory (created).
        progress: Log progress lines to stderr.
        planners: Subset of :data:`PLANNERS`.
        figures: Draw the figures.
        repeat: Solves per planner; the reported solve time is their median.
        scaling: Knot counts of the scaling study (Fig. 8); default :data:`SCALING_KNOTS` for
            paper-flat, none otherwise.
        margin_lower_bound: ε_min of the CWC planners; default the scenario's
            (``Scenario.margin_lower_bound``: 0 on flat ground, 5 on the tilted course).

    Returns:
        The summary (also in ``summary.json``): ``scenario``, ``settings``, ``machine``,
        ``planners`` (name → knots, variables, solve time, margins, friction, momentum),
        ``com_distance`` (CWC plan → horizontal CoM distance to the ZMP plan), ``fig10_knot``,
        ``scaling`` rows, ``paper`` (the paper's numbers), ``files`` and ``table``
        (:func:`format_summary`).

    Raises:
        InvalidInputError: unknown scenario or planner, ``repeat < 1``.
        PlanningError: a CWC planner found the problem infeasible.
    """
    unknown = [name for name in planners if name not in PLANNERS]
    if unknown or not planners:
        raise InvalidInputError(
            f"planners = {list(planners)}; expected a non-empty subset of {', '.join(PLANNERS)}."
        )
    if int(repeat) != repeat or repeat < 1:
        raise InvalidInputError(f"repeat = {repeat}; expected an integer >= 1.")
    from .fileio import OutputFolder, check_output_folder

    start = time.perf_counter()
    final_dir = check_output_folder(out_dir)
    scenario = get_scenario(scenario_name)
    lower = scenario.margin_lower_bound if margin_lower_bound is None else float(margin_lower_bound)
    if margin_lower_bound is not None and not np.isfinite(lower):
        raise InvalidInputError(
            f"margin_lower_bound = {margin_lower_bound!r}; expected a finite number "
            "[wrench norm] (or None: the scenario's)."
        )
    if scaling is None:
        scaling = SCALING_KNOTS if scenario_name == "paper-flat" else ()
    with OutputFolder(final_dir, owned=COMPARE_FILES) as folder:
        summary = _compare(
            scenario, scenario_name, folder.staging, progress, planners, figures, repeat,
            scaling, lower, start,
        )
        # record the final paths, not the staging folder's
        staging = str(folder.staging)
        summary["files"] = json.loads(
            json.dumps(summary["files"]).replace(json.dumps(staging)[1:-1], str(final_dir))
        )
        summary["files"]["summary"] = str(final_dir / "summary.json")
        summary["run_time_s"] = time.perf_counter() - start
        summary["table"] = format_summary(summary)
        atomic_write(folder.path("summary.json"), dumps_json(summary, indent=2) + "\n")
        for path in sorted(Path(staging).rglob("*")):
            if path.is_file():
                folder.path(path.relative_to(staging).as_posix())
    _log(progress, f"done in {summary['run_time_s']:.1f} s: {final_dir}")
    return summary


def _compare(scenario, scenario_name, out_dir, progress, planners, figures, repeat, scaling,
             lower, start) -> dict:
    """The body of :func:`run_comparison`: plans and figures into ``out_dir``; the summary."""
    out_dir = Path(out_dir)
    _log(progress, f"{scenario.name}: {scenario.description}")

    plans, records, evaluations, files = {}, {}, {}, {"plans": {}}
    for name in [name for name in PLANNERS if name in planners]:
        if name == "zmp":
            plan, times, wall = _plan_zmp(scenario, repeat)
        else:
            plan, times, wall = _plan_cwc(scenario, name, lower, repeat)
        pyramid = evaluate_plan(plan, friction="pyramid")
        coulomb = evaluate_plan(plan, friction="coulomb")
        plans[name] = plan
        evaluations[name] = {"pyramid": pyramid, "coulomb": coulomb}
        records[name] = _record(name, plan, times, wall, pyramid, coulomb, lower)
        path = out_dir / f"plan_{name}.json"
        plan.save(path)
        files["plans"][name] = str(path)
        rec = records[name]
        _log(
            progress,
            f"  {name}: {rec['solver']} {rec['solve_time_s']:.3f} s, margin min "
            f"{rec['margin_min']:.3g}, {rec['n_negative_margin']} negative, friction "
            f"violations {rec['friction_pyramid']['n_violations']} (pyramid) / "
            f"{rec['friction_coulomb']['n_violations']} (Coulomb)",
        )

    distances = {}
    if "zmp" in plans:
        for name in plans:
            if name != "zmp":
                distances[name] = _com_distance(plans[name], plans["zmp"])
    fig10_knot = None
    if "zmp" in evaluations:
        zmp_eval = evaluations["zmp"]["coulomb"]
        knot = zmp_eval.worst_friction_knot
        fig10_knot = {
            "knot": knot,
            "t_s": float(zmp_eval.t[knot]),
            "rule": "the ZMP plan's worst friction knot (exact Coulomb cone: largest excess if "
            "a knot violates, else largest foot |F_t|/F_n over mu)",
            "usage": {
                name: float(ev["coulomb"].friction_usage[knot]) for name, ev in evaluations.items()
            },
            "margin": {name: float(ev["pyramid"].margin[knot]) for name, ev in evaluations.items()},
        }
    scaling_rows = []
    if scaling:
        _log(progress, f"scaling study (Fig. 8): {list(scaling)} knots")
        scaling_rows = _scaling_rows(scenario.robot, scaling, repeat, progress)
    if figures:
        _log(progress, "figures")
        files["figures"] = _figures(
            scenario_name, plans, evaluations, scaling_rows, out_dir / "figures"
        )
    summary = {
        "scenario": scenario.name,
        "description": scenario.description,
        "robot": scenario.robot.name,
        "mass_kg": float(scenario.robot.mass),
        "n_knots": scenario.schedule.n_knots,
        "duration_s": float(scenario.schedule.duration),
        "settings": {
            "margin_lower_bound": lower,
            "repeat": int(repeat),
            "friction_pyramid": "4-edge inner (planner and margins)",
            "weights": next(iter(plans.values())).weights if plans else None,
        },
        "machine": machine_info(),
        "planners": records,
        "com_distance": distances,
        "fig10_knot": fig10_knot,
        "scaling": scaling_rows,
        "paper": PAPER_RESULTS.get(scenario_name),
        "files": files,
        "run_time_s": None,
    }
    return summary


def format_summary(summary: dict) -> str:
    """The summary of :func:`run_comparison` as a text table, with the paper's numbers beside."""
    paper = summary.get("paper") or {}
    lines = [
        f"{summary['scenario']}: {summary['description']}",
        f"  {summary['n_knots']} knots over {summary['duration_s']:.2f} s; CWC margin lower "
        f"bound {summary['settings']['margin_lower_bound']:g}; solve times: median of "
        f"{summary['settings']['repeat']} on {summary['machine']['cpu']} "
        f"({summary['machine']['cores']} cores)",
        "",
        f"{'planner':14s} {'solver':11s} {'knots':>5s} {'vars paper/total':>17s} "
        f"{'solve [s]':>9s} {'paper [s]':>15s} {'margin min':>10s} {'mean':>6s} {'neg':>4s} "
        f"{'fric viol pyr/Coul':>18s} {'worst |Ft|/Fn':>13s} {'mu':>4s} {'max|kG|1':>8s} "
        f"{'max s':>6s}",
    ]
    paper_times = paper.get("solve_time_s", {})
    paper_solvers = paper.get("solver", {})
    for name, rec in summary["planners"].items():
        if name in paper_times:
            solver = paper_solvers[name].replace(" beta", "")
            paper_text = f"{paper_times[name]:g} ({solver})"
        else:
            paper_text = "-"
        variables = (
            f"{rec['n_paper_variables']} / {rec['n_variables']}" if rec["n_variables"] else "-"
        )
        friction = (
            f"{rec['friction_pyramid']['n_violations']} / {rec['friction_coulomb']['n_violations']}"
        )
        coulomb = rec["friction_coulomb"]
        solver = rec["solver"].replace("zmp-", "")
        lines.append(
            f"{name:14s} {solver:11s} {rec['knots']:5d} {variables:>17s} "
            f"{rec['solve_time_s']:9.3f} {paper_text:>15s} {rec['margin_min']:10.2f} "
            f"{rec['margin_mean']:6.1f} {rec['n_negative_margin']:4d} {friction:>18s} "
            f"{coulomb['worst_ratio']:13.3f} {coulomb['worst_mu']:4g} {rec['max_k_G_l1']:8.2f} "
            f"{rec['max_s']:6.2f}"
        )
    if paper:
        lines.append(
            f"paper ({paper['robot']}, {paper['machine']}): {paper['knots']} knots, "
            f"{paper['n_variables']} decision variables"
        )
    for name, distance in summary.get("com_distance", {}).items():
        lines.append(
            f"largest horizontal CoM distance {name} vs zmp: {distance['max_m']:.3f} m at "
            f"t = {distance['t_s']:.2f} s (mean {distance['mean_m']:.3f} m; steady walking, "
            f"after the first and before the last single support: max "
            f"{distance['max_walking_m']:.3f} m, mean {distance['mean_walking_m']:.3f} m)"
        )
    fig10 = summary.get("fig10_knot")
    if fig10 and summary["scenario"] != "paper-flat":
        usage = ", ".join(f"{name} {value:.2f}" for name, value in fig10["usage"].items())
        lines.append(
            f"Fig. 10 knot {fig10['knot']} (t = {fig10['t_s']:.2f} s): Coulomb friction usage "
            f"{usage}"
        )
    if summary.get("scaling"):
        cells = ", ".join(
            f"{row['knots']} {row['solver'].split()[0]} {row['solve_time_s']:.2f}"
            for row in summary["scaling"]
        )
        lines.append(f"scaling (knots, region, solve s): {cells}")
    lines.append(
        "vars: the paper's count (r, rd, rdd, k_O, k_O_dot, eps, s: 17 a knot) / ours in total "
        "(with auxiliary variables); margin: true CWC margin (eq. 8), 4-edge inner pyramid, "
        "Q_w = I; neg: knots below -1e-5 m|g|; fric viol: knots whose forces leave the cone "
        "(pyramid / exact Coulomb); worst |Ft|/Fn: foot resultant at the worst knot (Coulomb)."
    )
    return "\n".join(lines)
