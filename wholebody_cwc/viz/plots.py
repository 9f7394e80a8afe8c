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
    from ..fileio import atomic_path

    path = Path(path)
    fig.tight_layout()
    try:
        with atomic_path(path) as temporary:
            fig.savefig(temporary, dpi=110, format=path.suffix.lstrip(".") or "png")
    finally:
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


def plot_margins(plans: Mapping[str, object], path,
                 whole_body: Mapping[str, object] | None = None) -> Path:
    """CWC margin ε of each plan against time (Fig. 7); grey bands: single support.

    Args:
        plans: Label → plan (``t``, ``margin``): the planned margins at the knots.
        path: PNG file to write.
        whole_body: Label → anything with per-sample ``t`` and ``margin`` (a
            :class:`~wholebody_cwc.wholebody.dynamics.MotionDynamics`): the whole-body motion's
            own margin (eq. 8, the plan's cones), drawn thinner over the planned ones.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    _shade_single_support(ax, next(iter(plans.values())))
    for label, plan in plans.items():
        ax.plot(plan.t, plan.margin, label=f"{label} (plan)" if whole_body else label)
    for label, motion in (whole_body or {}).items():
        ax.plot(motion.t, motion.margin, lw=0.8, label=label)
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


# ---------------------------------------------------------------------- Figs. 9 and 10
def _box_corners(box) -> np.ndarray:
    """The 8 corners of a :class:`wholebody_cwc.contact.terrain.TerrainBox` in world [m] (8, 3)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return box.center + (0.5 * signs * box.size) @ box.rotation.T


_BOX_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


def _hex(color: int) -> str:
    return f"#{int(color):06x}"


def _projected_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points, closed (first vertex repeated)."""
    from scipy.spatial import ConvexHull

    hull = points[ConvexHull(points).vertices]
    return np.vstack([hull, hull[:1]])


def plot_com_terrain(
    plans: Mapping[str, object],
    terrain,
    path,
    footsteps: Sequence[np.ndarray] = (),
    x_range: tuple[float, float] | None = None,
) -> Path:
    """CoM paths over a terrain (Fig. 9): a 3-D view, a side view (x-z) and a top view (x-y).

    Args:
        plans: Label → :class:`CentroidalPlan`.
        terrain: A :class:`~wholebody_cwc.Terrain` (its boxes are drawn, the ground slab
            clipped to ``x_range``).
        path: PNG path.
        footsteps: Sole polygons in world [m], each (M, 3) (drawn black, as the paper's
            "pre-specified footsteps").
        x_range: x extent to draw [m]; default: the plans' CoM x range plus 0.3 m.
    """
    from matplotlib.colors import to_rgb
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plt = _pyplot()
    if x_range is None:
        xs = np.concatenate([plan.r[:, 0] for plan in plans.values()])
        x_range = (float(xs.min()) - 0.3, float(xs.max()) + 0.3)
    fig = plt.figure(figsize=(11, 7.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.15, 1])
    ax3 = fig.add_subplot(grid[:, 0], projection="3d")
    side = fig.add_subplot(grid[0, 1])
    top = fig.add_subplot(grid[1, 1])
    ax3.computed_zorder = False  # footsteps and CoM paths over the (depth-sorted) blocks
    faces, colors = [], []
    for box in terrain.boxes:
        corners = _box_corners(box)
        ground = box.size[0] > 1.5
        if ground:  # the ground slab: clip it to the drawn range
            corners[:, 0] = np.clip(corners[:, 0], *x_range)
            corners[:, 1] = np.clip(corners[:, 1], -0.6, 0.6)
        color = _hex(box.color)
        for face in _BOX_FACES:
            faces.append(corners[list(face)])
            colors.append((*to_rgb(color), 0.25 if ground else 0.8))
        for axis, dims in ((side, [0, 2]), (top, [0, 1])):
            hull = _projected_hull(corners[:, dims])
            axis.fill(hull[:, 0], hull[:, 1], color=color, alpha=0.3, lw=0.5, ec="0.4")
    ax3.add_collection3d(
        Poly3DCollection(faces, facecolors=colors, edgecolor="0.3", lw=0.3, zorder=1)
    )
    for polygon in footsteps:
        closed = np.vstack([polygon, polygon[:1]])
        ax3.plot(closed[:, 0], closed[:, 1], closed[:, 2], color="k", lw=1.2, zorder=5)
        side.plot(closed[:, 0], closed[:, 2], color="k", lw=1.2)
        top.plot(closed[:, 0], closed[:, 1], color="k", lw=1.2)
    handles = []
    for label, plan in plans.items():
        (line,) = ax3.plot(
            plan.r[:, 0], plan.r[:, 1], plan.r[:, 2], lw=1.6, label=label, zorder=6
        )
        side.plot(plan.r[:, 0], plan.r[:, 2], lw=1.4, color=line.get_color())
        top.plot(plan.r[:, 0], plan.r[:, 1], lw=1.4, color=line.get_color())
        handles.append(line)
    zs = np.concatenate([plan.r[:, 2] for plan in plans.values()])
    z_top = float(zs.max()) + 0.05
    ax3.set(xlim=x_range, ylim=(-0.6, 0.6), zlim=(-0.1, z_top),
            xlabel="x [m]", ylabel="y [m]", zlabel="z [m]",
            title="CoM paths and footsteps (black) over the course")
    ax3.set_box_aspect((x_range[1] - x_range[0], 1.2, z_top + 0.1))
    ax3.view_init(elev=24, azim=-62)
    fig.legend(handles=handles, loc="lower left", fontsize=9, frameon=False)
    side.set(xlim=x_range, ylim=(-0.12, z_top), xlabel="x [m]", ylabel="z [m]",
             title="side view")
    top.set(xlim=x_range, ylim=(-0.6, 0.6), xlabel="x [m]", ylabel="y [m]",
            title="top view (black: footsteps)")
    top.set_aspect("equal", adjustable="box")
    return _save(fig, path)


def _contact_frame(contact: Mapping) -> tuple[np.ndarray, np.ndarray]:
    """(centre (3,), rotation (3, 3)) of a plan contact dict."""
    points = np.asarray(contact["points"], float)
    return points.mean(axis=0), np.asarray(contact["rotation"], float)


def plot_contact_forces(
    plans: Mapping[str, object],
    forces: Mapping[str, np.ndarray],
    knot: int,
    path,
    notes: Mapping[str, str] | None = None,
) -> Path:
    """Contact forces (red) against the friction cones (blue) at one knot (Fig. 10).

    One column per plan. Top: 3-D view of the stance soles with each foot's Coulomb cone (blue
    wireframe), the planner's linearized friction pyramid (blue edges) and the foot's resultant
    contact force (red arrow, from the sole centre; the cone is drawn as tall as the force's
    normal part). Bottom: the same in the cone's cross-section at unit normal force, in each
    contact frame: the Coulomb circle ``|f_t| / f_n = μ``, the pyramid's square, and every foot's
    ``f_t / f_n`` (a force is inside its cone when its dot is inside the circle).

    Args:
        plans: Label → :class:`CentroidalPlan` (same schedule; ``plan.phases`` of ``knot``).
        forces: Label → resultant force of each contact of the knot's phase [N] (C, 3), world
            frame (e.g. ``TrajectoryEvaluation.contact_forces[knot]``).
        knot: Knot index.
        path: PNG path.
        notes: Label → a line printed under the panel title (e.g. the friction usage).
    """
    plt = _pyplot()
    notes = notes or {}
    labels = list(plans)
    fig = plt.figure(figsize=(4.2 * len(labels), 8.2))
    weight = None
    for column, label in enumerate(labels):
        plan = plans[label]
        phase = plan.phases[int(plan.phase[knot])]
        contacts = phase["contacts"]
        force = np.asarray(forces[label], float)[: len(contacts)]
        weight = weight or float(plan.mass * np.linalg.norm(plan.gravity))
        scale = 0.35 / weight  # [m/N]: the robot's weight is drawn 0.35 m long
        ax3 = fig.add_subplot(2, len(labels), column + 1, projection="3d")
        section = fig.add_subplot(2, len(labels), len(labels) + column + 1)
        theta = np.linspace(0, 2 * np.pi, 61)
        circle = np.column_stack([np.cos(theta), np.sin(theta)])
        extent = []
        for contact, f in zip(contacts, force, strict=True):
            centre, rotation = _contact_frame(contact)
            points = np.asarray(contact["points"], float)
            closed = np.vstack([points, points[:1]])
            ax3.plot(closed[:, 0], closed[:, 1], closed[:, 2], color="k", lw=1.2)
            mu = float(contact["mu"])
            local = rotation.T @ f
            height = max(local[2], 0.05 * weight) * scale
            tangent = circle[:, :1] * rotation[:, 0] + circle[:, 1:] * rotation[:, 1]
            rim = centre + height * (rotation[:, 2] + mu * tangent)
            ax3.plot(rim[:, 0], rim[:, 1], rim[:, 2], color="tab:blue", lw=0.8)
            for k in range(0, 60, 6):
                ax3.plot(*np.column_stack([centre, rim[k]]), color="tab:blue", lw=0.4, alpha=0.5)
            edges = np.asarray(contact["edges"], float)
            for edge in edges:
                tip = centre + edge * height / float(edge @ rotation[:, 2])
                ax3.plot(*np.column_stack([centre, tip]), color="navy", lw=1.2)
            tip = centre + f * scale
            ax3.quiver(*centre, *(f * scale), color="red", lw=2.0, arrow_length_ratio=0.12)
            extent.extend([centre, tip, *rim, *points])
            # cross-section at unit normal force, in the contact frame
            ratio = local[:2] / local[2] if local[2] > 1e-9 else np.array([np.nan, np.nan])
            section.plot(mu * circle[:, 0], mu * circle[:, 1], color="tab:blue", lw=1.0)
            edge_local = edges @ rotation
            square = edge_local[:, :2] / edge_local[:, 2:]
            square = np.vstack([square, square[:1]])
            section.plot(square[:, 0], square[:, 1], color="navy", lw=1.0, ls="--")
            usage = np.linalg.norm(ratio) / mu
            section.plot(*ratio, "o", ms=7, mec="k",
                         label=f"{contact['name']}: |f_t|/f_n = {np.linalg.norm(ratio):.3f} "
                               f"({usage:.2f} μ)")
        extent = np.array(extent)
        low, high = extent.min(axis=0), extent.max(axis=0)
        middle, half = 0.5 * (low + high), 0.5 * float(np.max(high - low)) + 0.02
        ax3.set(xlim=(middle[0] - half, middle[0] + half),
                ylim=(middle[1] - half, middle[1] + half),
                zlim=(middle[2] - half, middle[2] + half),
                xlabel="x [m]", ylabel="y [m]", zlabel="z [m]")
        ax3.view_init(elev=18, azim=-70)
        title = f"({chr(ord('a') + column)}) {label}"
        if label in notes:
            title += "\n" + notes[label]
        ax3.set_title(title, fontsize=9)
        mu_max = max(float(c["mu"]) for c in contacts)
        section.set(xlim=(-1.25 * mu_max, 1.25 * mu_max), ylim=(-1.25 * mu_max, 1.25 * mu_max),
                    xlabel="f_t,x / f_n (contact frame)", ylabel="f_t,y / f_n")
        section.set_aspect("equal")
        section.axhline(0, color="0.8", lw=0.5)
        section.axvline(0, color="0.8", lw=0.5)
        section.legend(loc="lower center", fontsize=7, bbox_to_anchor=(0.5, -0.42))
        section.set_title("circle: Coulomb cone; dashed: inner pyramid", fontsize=8)
    fig.suptitle(f"Contact force (red) and the friction cone (blue) at t = "
                 f"{float(plans[labels[0]].t[knot]):.2f} s (knot {knot})")
    return _save(fig, path)
