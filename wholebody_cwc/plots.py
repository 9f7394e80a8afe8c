"""Figures of plans and experiments as PNG files (matplotlib), after the paper's Figs. 5-11.

Each function takes the data and a path, draws one figure and returns the path. matplotlib is
imported here only (Agg backend: no display needed).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


def _shade_single_support(ax, plan) -> None:
    for phase in plan.phases:
        if phase.get("kind") == "single":
            ax.axvspan(phase["start"], phase["end"], color="0.92", lw=0)


def plot_com(plans: Mapping[str, object], path, footsteps: Sequence[np.ndarray] = ()) -> Path:
    """CoM trajectories (Fig. 5): top view with the footsteps, and height against time."""
    plt = _pyplot()
    fig, (top, side) = plt.subplots(2, 1, figsize=(8, 6.5), gridspec_kw={"height_ratios": [3, 2]})
    for polygon in footsteps:
        closed = np.vstack([polygon, polygon[:1]])
        top.plot(closed[:, 0], closed[:, 1], color="k", lw=1)
    for label, plan in plans.items():
        top.plot(plan.r[:, 0], plan.r[:, 1], label=label)
        side.plot(plan.t, plan.r[:, 2], label=label)
    top.set(xlabel="x [m]", ylabel="y [m]", title="CoM path (top view) and footsteps")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="best")
    side.set(xlabel="t [s]", ylabel="CoM height z [m]")
    _shade_single_support(side, next(iter(plans.values())))
    return _save(fig, path)


def plot_momentum(plan, path, label: str = "CWC") -> Path:
    """|k_G|_1 and its upper bound s against time (Figs. 6 and 11)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    _shade_single_support(ax, plan)
    ax.plot(plan.t, plan.k_G_l1, label="|k_G|_1 (eq. 13)")
    ax.plot(plan.t, plan.s, "--", label="upper bound s (eq. 18)")
    ax.set(xlabel="t [s]", ylabel="[kg m²/s]", title=f"{label}: centroidal angular momentum")
    ax.legend(loc="best")
    return _save(fig, path)


def plot_margins(plans: Mapping[str, object], path) -> Path:
    """CWC margin ε of each plan against time (Fig. 7); grey bands: single support."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    _shade_single_support(ax, next(iter(plans.values())))
    for label, plan in plans.items():
        ax.plot(plan.t, plan.margin, label=label)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(xlabel="t [s]", ylabel="CWC margin ε (eq. 8)", title="Contact wrench cone margin")
    ax.legend(loc="best")
    return _save(fig, path)


def plot_solve_times(rows: Sequence[dict], path) -> Path:
    """Solve time against the number of knots (Fig. 8), from benchmark rows ``scaling-N``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    by_solver: dict[str, list] = {}
    for row in rows:
        if row["case"].startswith("scaling-") and row.get("solve_time_s") is not None:
            by_solver.setdefault(row["solver"], []).append((row["knots"], row["solve_time_s"]))
    for solver, points in by_solver.items():
        points.sort()
        knots, times = zip(*points, strict=True)
        ax.plot(knots, times, "o-", label=solver)
    ax.set(xlabel="knots", ylabel="solve time [s]", title="Scalability (median of runs)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return _save(fig, path)
