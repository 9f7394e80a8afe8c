"""The ZMP planner baseline of the paper's experiments, as a :class:`CentroidalPlan`.

The paper compares against its reference [28] (Tedrake et al., Humanoids 2015): a linear inverted
pendulum at constant CoM height tracking a ZMP reference by time-varying LQR in closed form
(:func:`wholebody_cwc.planning.zmp.plan_zmp_trajectory`). The ZMP reference comes from the
footsteps as usual: held at the stance sole's centre in single support, moved linearly from one
stance sole to the next across double support (from / to the middle of the feet in the first and
last double support).

The CoM height. The LIPM assumes a constant height h of the CoM above the ZMP plane; on blocks
and stairs a ZMP planner user has to choose what the height is measured from. Keeping it h above
the ZMP reference point (the CoM climbing with the ZMP across each double support) is out of the
legs' reach: at the end of the double support that steps onto a 0.15 m block, the CoM would be
h above the block, 0.3 m ahead of the rear foot still on the ground, which Talos' rear leg cannot
reach (PlaCo's QP is infeasible at t = 2.1 s on the tilted course). What a ZMP user does on such
terrain, and what this baseline does, is keep the CoM h above the **lower** stance sole:

* in double support, ``z(t) = h + min(z of the stance soles' centres)``, constant: the CoM shifts
  over the new foothold at the height the rear (lower) leg holds, and a step down lowers the CoM
  as soon as the lower foot lands;
* in single support, the stance leg moves the CoM from the previous double support's height to
  the next one's (quintic smoothstep over the single support, so ż and z̈ are zero at its ends and
  r̈_z is continuous and bounded): stepping up, the stance leg lifts the body onto the block once
  the rear foot has left the ground; stepping down, it lowers the body while the swing foot
  reaches down.

On flat ground the soles are at one height and the CoM keeps h above it, as with the ZMP
reference point (to within the soles' sub-millimetre height differences). The
horizontal CoM is planned with the LIPM of height h (constant-height assumption kept). The plan's
angular momentum is the LIPM's (``k_G = 0``, so ``k_O = m r × ṙ`` and ``k̇_O = m r × r̈``),
``s = |k_G|_1 = 0``, and ``margin`` is the *true* CWC margin (eq. 8) of the wrench the trajectory
needs (eq. 4), vertical accelerations included: negative where it leaves the cone (the feet would
slide or tip).
"""

from __future__ import annotations

import time

import numpy as np

from ..contact.schedule import ContactSchedule
from ..contact.wrench_cone import WrenchConeCache
from ..geometry.spatial import GRAVITY
from ..regions.paper_box import paper_box_regions
from .plan import CentroidalPlan, phase_records
from .zmp import ZmpPlannerWeights, plan_zmp_trajectory

#: ZMP-tracking weights of the baseline: R/Q = 1e-4 keeps the ZMP within ~1 mm of its reference
#: (Drake's default R/Q = 0.1 lets it drift ~8 cm off, outside a typical sole; see
#: docs/experiments.md).
BASELINE_WEIGHTS = ZmpPlannerWeights(zmp_tracking=1.0, com_acceleration=1e-4)


def zmp_reference(schedule: ContactSchedule) -> tuple[np.ndarray, np.ndarray]:
    """Breaks ``(t (K,), point (K, 3))`` of the piecewise-linear ZMP reference [s, m].

    Single support: the stance sole's centre, held. Double support: linear from the previous
    stance sole to the next one (the first starts, and the last ends, at the middle of the feet).
    """
    phases = schedule.phases
    times, points = [phases[0].start], [phases[0].support_center]
    for k, phase in enumerate(phases):
        if phase.kind == "single":
            center = phase.support_center
            if not np.allclose(points[-1], center) or times[-1] != phase.start:
                times.append(phase.start)
                points.append(center)
            times.append(phase.end)
            points.append(center)
        else:
            following = next((p for p in phases[k + 1:] if p.kind == "single"), None)
            target = phase.support_center if following is None else following.support_center
            times.append(phase.end)
            points.append(target)
    times = np.array(times)
    points = np.array(points)
    keep = np.concatenate([[True], np.diff(times) > 1e-12])
    return times[keep], points[keep]


def _smooth_height(t: np.ndarray, breaks: np.ndarray, heights: np.ndarray):
    """Quintic-smoothstep blend of the break heights: z, ż, z̈ at times t."""
    i = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, len(breaks) - 2)
    duration = breaks[i + 1] - breaks[i]
    u = np.clip((t - breaks[i]) / duration, 0.0, 1.0)
    delta = heights[i + 1] - heights[i]
    z = heights[i] + delta * (10 * u**3 - 15 * u**4 + 6 * u**5)
    zd = delta * (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    zdd = delta * (60 * u - 180 * u**2 + 120 * u**3) / duration**2
    return z, zd, zdd


def support_heights(schedule: ContactSchedule) -> tuple[np.ndarray, np.ndarray]:
    """Breaks ``(t (K,), z (K,))`` of the CoM's support height: the lower stance sole [s, m].

    Every double support holds the height of its lower stance sole's centre from its start to its
    end; a single support blends from the previous double support's height to the next one's (the
    breaks are the double supports' starts and ends, so :func:`_smooth_height` blends across the
    single supports). A schedule without double support uses its single supports' stance soles.
    """
    phases = schedule.phases
    anchors = [p for p in phases if p.kind == "double"] or list(phases)
    times, heights = [], []
    for phase in anchors:
        low = min(float(c.center[2]) for c in phase.contacts)
        for t in (phase.start, phase.end):
            if times and t <= times[-1] + 1e-12:
                continue  # adjacent anchors: the earlier one's height holds to the boundary
            times.append(t)
            heights.append(low)
    return np.array(times), np.array(heights)


def plan_zmp(
    schedule: ContactSchedule,
    mass: float,
    com_height: float,
    robot: str = "robot",
    initial_com=None,
    weights: ZmpPlannerWeights = BASELINE_WEIGHTS,
    disturbance_norm=None,
    n_edges: int = 4,
    pyramid: str = "inner",
    gravity=GRAVITY,
    cache: WrenchConeCache | None = None,
) -> CentroidalPlan:
    """Plan with the ZMP baseline and report the true CWC margins of the result.

    Args:
        schedule: Contact schedule (knots and phases).
        mass: m [kg].
        com_height: LIPM height h [m]: the CoM keeps h above the lower stance sole (see the
            module docstring).
        robot: Robot name recorded in the plan.
        initial_com: Initial CoM [m]; its horizontal part starts the LIPM at rest (default: the
            first ZMP reference point, i.e. the middle of the feet).
        weights: LQR weights (Q on the ZMP error, R on the CoM acceleration).
        disturbance_norm: Q_w for the margins (identity by default).
        n_edges: Friction-pyramid edges per contact point (for the margins).
        pyramid: ``"inner"`` or ``"outer"``.
        gravity: g [m/s^2].
        cache: Cone cache to share with a CWC planner.

    Returns:
        A :class:`CentroidalPlan` with ``planner == "zmp"``.
    """
    start = time.perf_counter()
    gravity = np.asarray(gravity, float)
    breaks, points = zmp_reference(schedule)
    start_xy = points[0, :2] if initial_com is None else np.asarray(initial_com, float)[:2]
    lipm = plan_zmp_trajectory(breaks, points[:, :2], com_height, schedule.t, start_xy,
                               gravity=float(-gravity[2]), weights=weights)
    support_t, support_z = support_heights(schedule)
    z, zd, zdd = _smooth_height(schedule.t, support_t, support_z)
    r = np.column_stack([lipm.com, z + com_height])
    rd = np.column_stack([lipm.com_velocity, zd])
    rdd = np.column_stack([lipm.com_acceleration, zdd])
    k_o = mass * np.cross(r, rd)
    k_o_dot = mass * np.cross(r, rdd)
    solve_time = time.perf_counter() - start

    cache = cache or WrenchConeCache(n_edges, pyramid)
    cones = [cache.get(list(phase.contacts)) for phase in schedule.phases]
    q_w = np.eye(6) if disturbance_norm is None else np.asarray(disturbance_norm, float)
    centers = np.array([phase.support_center for phase in schedule.phases])
    points_w = centers[schedule.phase_of_knot]
    force = mass * (rdd - gravity)
    torque = k_o_dot - np.cross(r, mass * gravity)
    wrench = np.hstack([force, torque])
    margin = np.empty(schedule.n_knots)
    for index, cone in enumerate(cones):
        knots = schedule.knots_of_phase(index)
        if len(knots):
            vectors = cone.margin_vectors(points_w[knots[0]], q_w)
            margin[knots] = np.min(wrench[knots] @ vectors.T, axis=1)
    regions = paper_box_regions(schedule, com_height)
    phases = phase_records(schedule, n_edges, pyramid)
    return CentroidalPlan(
        planner="zmp", robot=robot, mass=float(mass), gravity=gravity, t=schedule.t.copy(),
        phase=schedule.phase_of_knot.copy(), phases=phases, r=r, rd=rd, rdd=rdd, k_O=k_o,
        k_O_dot=k_o_dot, margin=margin, s=np.zeros(schedule.n_knots),
        com_region={"kind": "polytope", "per_phase": [reg.to_dict() for reg in regions]},
        weights={"zmp_tracking": weights.zmp_tracking,
                 "com_acceleration": weights.com_acceleration},
        disturbance_points=points_w, disturbance_norm=q_w,
        boundary={"initial_com": r[0].tolist(), "initial_com_velocity": [0.0, 0.0, 0.0],
                  "initial_com_acceleration": None, "initial_k_O": k_o[0].tolist(),
                  "initial_k_O_dot": None, "final_com_velocity": rd[-1].tolist(),
                  "final_k_O": k_o[-1].tolist(), "final_com": None},
        solver={"name": "zmp-closed-form", "status": "solved", "raw_status": "closed form",
                "iterations": 0, "build_time_s": 0.0, "solve_time_s": solve_time,
                "n_variables": 0, "n_constraints": 0},
        extra={"zmp_reference": {"t": breaks.tolist(), "point": points.tolist()},
               "zmp": (lipm.zmp).tolist(), "com_height": com_height,
               "com_height_reference": "lower stance sole",
               "support_height": {"t": support_t.tolist(), "z": support_z.tolist()},
               "friction_pyramid": {"n_edges": n_edges, "kind": pyramid},
               "note": "margin is the true CWC margin of the needed wrench; s = |k_G|_1 = 0"},
    )
