"""Assertions on plans and whole-body motions for your own test suite, as ``numpy.testing``.

Each function returns None when the check passes and raises :class:`AssertionError` otherwise;
the message names the first failing knot or sample, its time and the value against the bound,
one line per failing check::

    from wholebody_cwc.testing import assert_plan_consistent, assert_motion_follows

    def test_my_walk(flat_walk_plan, flat_walk_motion, talos):   # pytest plugin fixtures
        assert_plan_consistent(flat_walk_plan)
        assert_motion_follows(flat_walk_plan, flat_walk_motion, talos, com_tol=1e-3)

* :func:`assert_plan_consistent`: the centroidal plan satisfies its own equations: the
  integration (eq. 11), every knot's wrench inside its cone with (at least) the reported margin
  (eqs. 4 and 8), ``s >= |k_G|_1`` (eq. 18), the CoM in its phase's region, the boundary
  conditions;
* :func:`assert_motion_follows`: the whole-body motion realizes the plan (CoM, angular momentum,
  stance soles; Pinocchio from ``q`` and ``v``);
* :func:`assert_motion_feasible`: the robot can do it: joint torques and velocities within the
  URDF limits, the motion's own CWC margin above a floor, no self-collision.

The pytest plugin (:mod:`wholebody_cwc.pytest_plugin`, registered by installing the package)
provides the fixtures ``talos``, ``g1``, ``paper_flat_plan``, ``flat_walk_plan`` and
``flat_walk_motion``, cached per session.
"""

from __future__ import annotations

import numpy as np

from .wholebody.dynamics import cwc_margins
from .wholebody.foot_schedule import FEET, foot_schedule

__all__ = ["assert_motion_feasible", "assert_motion_follows", "assert_plan_consistent"]


def _first(values: np.ndarray, bound, times, what: str, unit: str, label: str = "knot"):
    """A message line for the first index where ``values > bound``, or None."""
    bad = np.flatnonzero(np.asarray(values) > bound)
    if len(bad) == 0:
        return None
    i = int(bad[0])
    limit = bound[i] if np.ndim(bound) else bound
    return (f"{what}: {label} {i} (t = {times[i]:.3f} s) {values[i]:.6g} {unit} > "
            f"{limit:.6g} {unit} ({len(bad)} {label}s fail)")


def _raise(title: str, lines: list) -> None:
    lines = [line for line in lines if line]
    if lines:
        raise AssertionError(title + "\n  " + "\n  ".join(lines))


# --------------------------------------------------------------------------- plans
def assert_plan_consistent(plan, atol: float = 1e-6, margin_atol: float = 1e-6,
                           region_atol: float = 1e-6, require_in_cone: bool = True,
                           check_integration: bool = True) -> None:
    """Assert that a centroidal plan satisfies its own equations at every knot.

    Checks: the three lines of eq. 11 on every interval (a residual at interval (t[k-1], t[k]]
    names knot k); the margin of every knot's wrench (eq. 4) in its phase's cone, recomputed from
    the plan's phase records (eq. 8), at least the plan's reported margin (``margin_atol``) and,
    with ``require_in_cone``, non-negative (the CWC criterion; a ZMP plan on tilted ground
    fails it); ``s >= |k_G|_1`` (eq. 18); the CoM inside its phase's region (polytope
    ``A r <= b``, or ellipsoid ``(r - c)^T Q (r - c) <= 1``); every boundary condition the plan
    records.

    Args:
        plan: A :class:`~wholebody_cwc.CentroidalPlan`.
        atol: Tolerance on eq. 11, ``s`` and the boundary [SI units of each quantity].
        margin_atol: Tolerance on the margins [wrench norm].
        region_atol: Tolerance on the region constraints [m, or 1 for ellipsoids].
        require_in_cone: Also require every margin >= -margin_atol.
        check_integration: Check eq. 11. The ZMP baseline (``planner="zmp"``) samples the
            continuous LIPM solution at the knots, which eq. 11's discretization does not
            reproduce (velocity residual ~1e-2 m/s at 50 ms knots): pass False for it.

    Raises:
        AssertionError: the first failing knot and value of every failing check.
    """
    t = np.asarray(plan.t, float)
    dt = np.diff(t)[:, None]
    lines = []
    residuals = {
        "eq. 11 velocity residual |ṙ[k] - ṙ[k-1] - r̈[k] dt|": (
            plan.rd[1:] - plan.rd[:-1] - plan.rdd[1:] * dt, "m/s"),
        "eq. 11 position residual |r[k] - r[k-1] - (ṙ[k-1] + ṙ[k]) dt / 2|": (
            plan.r[1:] - plan.r[:-1] - 0.5 * (plan.rd[:-1] + plan.rd[1:]) * dt, "m"),
        "eq. 11 momentum residual |k_O[k] - k_O[k-1] - k̇_O[k] dt|": (
            plan.k_O[1:] - plan.k_O[:-1] - plan.k_O_dot[1:] * dt, "kg m^2/s"),
    }
    for what, (value, unit) in residuals.items() if check_integration else ():
        norm = np.r_[0.0, np.abs(value).max(axis=1)]
        lines.append(_first(norm, atol, t, what, unit))
    margin = cwc_margins(plan, t, plan.wrench)
    lines.append(_first(np.asarray(plan.margin) - margin, margin_atol, t,
                        "reported margin above the wrench's margin in its cone (eq. 8)",
                        "(reported - actual)"))
    if require_in_cone:
        lines.append(_first(-margin, margin_atol, t,
                            "wrench outside its contact wrench cone (eq. 4), -margin", ""))
    lines.append(_first(plan.bounded_momentum_l1 - np.asarray(plan.s), atol, t,
                        "|k_G - k_ref|_1 above its bound s (eq. 18), |k_G - k_ref|_1 - s",
                        "kg m^2/s"))
    lines.append(_region_line(plan, t, region_atol))
    for name, value in (plan.boundary or {}).items():
        if value is None:
            continue
        key = {"com": "r", "com_velocity": "rd", "com_acceleration": "rdd", "k_O": "k_O",
               "k_O_dot": "k_O_dot"}.get(name.split("_", 1)[1])
        if key is None:
            continue
        knot = 0 if name.startswith("initial") else plan.n_knots - 1
        error = float(np.abs(np.asarray(getattr(plan, key))[knot] - np.asarray(value)).max())
        if error > atol:
            lines.append(f"boundary {name}: knot {knot} (t = {t[knot]:.3f} s) differs by "
                         f"{error:.6g} > {atol:g}")
    _raise(f"{plan.planner} plan for {plan.robot} ({plan.n_knots} knots) is not consistent:",
           lines)


def _region_line(plan, t, atol):
    region = plan.com_region or {}
    per_phase = region.get("per_phase")
    if not per_phase:
        return None
    excess = np.empty(plan.n_knots)
    for k in range(plan.n_knots):
        data = per_phase[int(plan.phase[k])]
        if "A" in data:
            excess[k] = np.max(np.asarray(data["A"]) @ plan.r[k] - np.asarray(data["b"]))
        else:
            d = plan.r[k] - np.asarray(data["center"])
            excess[k] = d @ np.asarray(data["Q"]) @ d - 1.0
    return _first(excess, atol, t, f"CoM outside its phase's {region.get('kind')} region", "")


# --------------------------------------------------------------------------- motions
def assert_motion_follows(plan, motion, humanoid, com_tol: float = 1e-3,
                          momentum_tol: float | None = None, sole_tol: float = 1e-3,
                          momentum_rms_rtol: float | None = None) -> None:
    """Assert that a whole-body motion realizes the plan (Pinocchio, from ``q`` and ``v``).

    Args:
        plan: The :class:`~wholebody_cwc.CentroidalPlan`.
        motion: The :class:`~wholebody_cwc.WholeBodyMotion`.
        humanoid: The :class:`~wholebody_cwc.Humanoid`.
        com_tol: Bound on |r_motion - r_plan| at every sample [m].
        momentum_tol: Bound on |k_G,motion - k_G,plan| at every sample [kg m^2/s] (None: not
            checked).
        sole_tol: Bound on the distance of a stance sole frame from its foothold [m].
        momentum_rms_rtol: Bound on the RMS k_G error relative to the plan's RMS |k_G| (the
            issue's bar is 0.15; None: not checked).

    Raises:
        AssertionError: the first failing sample of every failing check.
    """
    import pinocchio as pin

    report = motion.consistency_report(humanoid, plan)
    t = motion.t
    lines = [_first(report.com_error, com_tol, t, "CoM away from the plan", "m", "sample")]
    if momentum_tol is not None:
        lines.append(_first(report.momentum_error, momentum_tol, t,
                            "centroidal angular momentum away from the plan's k_G", "kg m^2/s",
                            "sample"))
    if momentum_rms_rtol is not None:
        bound = momentum_rms_rtol * report.plan_momentum_rms
        if report.momentum_error_rms > bound:
            lines.append(f"k_G RMS error {report.momentum_error_rms:.6g} kg m^2/s > "
                         f"{momentum_rms_rtol:g} x plan RMS {report.plan_momentum_rms:.6g}")
    schedule = foot_schedule(plan)
    model = humanoid.model
    data = model.createData()
    ids = {foot: humanoid.frame_id(humanoid.sole_frame(foot)) for foot in FEET}
    error = np.zeros(motion.n_samples)
    for j, time in enumerate(np.clip(t, plan.t[0], plan.t[-1])):
        pin.framesForwardKinematics(model, data, motion.q[j])
        for foot in FEET:
            hold = schedule.foothold_at(foot, time)
            if hold is not None:
                gap = np.linalg.norm(data.oMf[ids[foot]].translation - hold.position)
                error[j] = max(error[j], gap)
    lines.append(_first(error, sole_tol, t, "stance sole away from its foothold", "m", "sample"))
    _raise(f"the motion of {motion.robot} does not follow the {plan.planner} plan:", lines)


def assert_motion_feasible(motion, plan, humanoid, dynamics=None, collisions=None,
                           margin_floor: float = 0.0, torques: bool = True,
                           velocities: bool = True, margin: bool = True,
                           self_collision: bool = True) -> None:
    """Assert that the robot can perform the motion.

    Checks (each can be switched off): |τ| <= effort limit and |v| <= velocity limit at every
    sample (URDF limits, :meth:`~wholebody_cwc.WholeBodyMotion.dynamics`); the motion's own CWC
    margin (eq. 8, the plan's cones) > ``margin_floor`` at every sample; no self-collision on
    the URDF collision geometry.

    Args:
        motion: The :class:`~wholebody_cwc.WholeBodyMotion`.
        plan: The :class:`~wholebody_cwc.CentroidalPlan` it realizes.
        humanoid: The :class:`~wholebody_cwc.Humanoid`.
        dynamics: A :class:`~wholebody_cwc.wholebody.dynamics.MotionDynamics` already computed
            (None: computed here).
        collisions: A :class:`~wholebody_cwc.wholebody.collision.SelfCollisionReport` already
            computed (None: computed here when ``self_collision``).
        margin_floor: The margin every sample must exceed [wrench norm].
        torques: Check the joint torques.
        velocities: Check the joint velocities.
        margin: Check the whole-body margin.
        self_collision: Check self-collisions.

    Raises:
        AssertionError: the first failing sample (joint, value, limit) of every failing check.
    """
    dynamics = dynamics or motion.dynamics(humanoid, plan)
    t = dynamics.t
    lines = []
    for enabled, ratio, what in ((torques, dynamics.torque_ratio, "joint torque"),
                                 (velocities, dynamics.velocity_ratio, "joint velocity")):
        if not enabled:
            continue
        worst = ratio.max(axis=1)
        line = _first(worst, 1.0, t, f"{what} beyond its URDF limit, |value| / limit",
                      "", "sample")
        if line:
            j = int(np.flatnonzero(worst > 1.0)[0])
            line += f"; joint {dynamics.joint_names[int(np.argmax(ratio[j]))]}"
        lines.append(line)
    if margin:
        line = _first(margin_floor - dynamics.margin, 0.0, t,
                      f"whole-body CWC margin not above {margin_floor:g} (floor - margin)", "",
                      "sample")
        lines.append(line)
    if self_collision:
        collisions = collisions or motion.self_collisions(humanoid)
        for pair in collisions.pairs:
            lines.append(f"self-collision {pair.link_a} / {pair.link_b}: {pair.n_samples} "
                         f"samples, first at t = {pair.times[0]:.3f} s")
    _raise(f"the motion of {motion.robot} is not feasible:", lines)
