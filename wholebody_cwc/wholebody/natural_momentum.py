"""A plan whose angular momentum the whole body can make: the momentum-consistent second pass.

The CWC planner (Sec. III) treats the centroidal angular momentum k_G as free, penalized only
through the upper bound s of ``|k_G|_1`` (eqs. 18, 22), and uses it to raise the margin. A
walking body does not have that freedom: the swing leg alone carries ±2.5 kg m²/s of pitch
momentum on Talos's default walk (measured with no momentum task), and a plan with
``k_G ≈ 0`` asks the arms and torso to cancel it, or the tracked motion simply does not realize
the plan's k_G (RMS error 1.65 kg m²/s against a planned RMS of 0.98) and with it the plan's
``k̇`` and its margin (whole-body margin 4.5 against a planned 55.7).

:func:`momentum_consistent_plan` closes that gap in the spirit of Dai, Valenzuela & Tedrake
(2014, centroidal dynamics with full kinematics), but with two convex solves and no nonlinear
program:

1. plan as usual;
2. track that plan's CoM and feet *without* the momentum task and read, with Pinocchio, the
   momentum the body makes by itself at every knot: the *natural momentum* k_nat
   (:func:`natural_momentum`);
3. re-plan with the momentum term about it: s bounds ``|k_G - k_nat|_1`` instead of ``|k_G|_1``
   (``CwcPlanner.plan(momentum_reference=...)``), with k_G linearized at the first plan's CoM
   and velocity (``momentum_linearization``): eq. 18's bound over the whole CoM region is
   loose by up to ``m |r - v| |ṙ|`` (3-4 kg m²/s on a walk) and would leave the plan's k_G
   free to wander from k_nat by that much. The margin constraints (eq. 10) and everything
   else are the paper's.

The new plan's k_G and k̇_G are what the legs do anyway plus what the margin needs, so the
tracker's momentum task asks little of the arms, and the margin certified for the plan's wrench
is (nearly) the margin of the motion's own wrench. Repeating steps 2-3 (``passes > 1``) follows
the CoM's small change between passes.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError
from .tracker import track_plan


def natural_momentum(humanoid, plan, rate_hz=None, weights=None, swing=None) -> np.ndarray:
    """The centroidal angular momentum the body makes when it follows ``plan`` by itself.

    Tracks the plan's CoM and footholds with :func:`~wholebody_cwc.wholebody.tracker.track_plan`
    and ``momentum=False`` (no momentum task: the posture, trunk and swing tasks decide the
    motion), then computes k_G with ``pinocchio.computeCentroidalMomentum`` at every knot (every
    knot is a sample of the tracked motion).

    Args:
        humanoid: The :class:`~wholebody_cwc.Humanoid`.
        plan: The :class:`~wholebody_cwc.CentroidalPlan`.
        rate_hz: Tracker sampling rate [Hz] (as for
            :func:`~wholebody_cwc.wholebody.tracker.track_plan`).
        weights: Tracker weights (:class:`~wholebody_cwc.TrackingWeights`; None: default).
        swing: Swing trajectory shape (:class:`~wholebody_cwc.SwingParameters`; None: default).

    Returns:
        k_nat [kg m^2/s] (N, 3), one row a knot.
    """
    motion = track_plan(humanoid, plan, rate_hz=rate_hz, weights=weights, swing=swing,
                        momentum=False, progress=False)
    samples = np.searchsorted(motion.t, np.asarray(plan.t, float) - 1e-9)
    if np.any(np.abs(motion.t[samples] - plan.t) > 1e-9):  # pragma: no cover - time_grid's
        raise InvalidInputError("the tracked motion does not sample every plan knot.")
    model = humanoid.model
    data = model.createData()
    out = np.empty((len(samples), 3))
    for row, j in enumerate(samples):
        out[row] = pin.computeCentroidalMomentum(model, data, motion.q[j], motion.v[j]).angular
    return out


def momentum_consistent_plan(planner, humanoid, boundary=None, weights=None, solver=None,
                             passes: int = 1, rate_hz=None, tracking_weights=None,
                             swing=None, linearize: bool = True, replan_weights=None,
                             first_plan=None):
    """Plan, then re-plan about the natural momentum of the plan's motion (module docstring).

    Args:
        planner: The :class:`~wholebody_cwc.CwcPlanner`.
        humanoid: The :class:`~wholebody_cwc.Humanoid` that will track the plan.
        boundary: Boundary conditions (as for :meth:`CwcPlanner.plan`).
        weights: Objective weights (:class:`~wholebody_cwc.CwcWeights`; None: the default).
        solver: QP backend (as for :meth:`CwcPlanner.plan`).
        passes: Re-plans about the natural momentum (0: the plain plan).
        rate_hz: Tracker sampling rate [Hz] of :func:`natural_momentum`.
        tracking_weights: Tracker weights of :func:`natural_momentum` (use the ones the motion
            will be tracked with).
        swing: Swing trajectory shape of :func:`natural_momentum`.
        replan_weights: Objective weights of the re-plans (None: ``weights``), e.g. a larger
            ``momentum`` c_s to hold k_G to the natural momentum; the first plan keeps
            ``weights``, and each re-plan keeps the previous plan's smallest margin as a floor.
        first_plan: The plan of ``planner.plan(boundary, weights=weights, solver=solver)`` if
            it was made already (None: made here).
        linearize: Bound k_G linearized at the previous pass's CoM and velocity (tight) instead
            of eq. 18's vertex bound over the region (loose by up to ``m |r - v| |ṙ|``, 3-4
            kg m²/s on a walk: too loose to hold the plan's k_G to the reference).

    Returns:
        The last :class:`~wholebody_cwc.CentroidalPlan`; ``plan.extra["momentum_passes"]``
        records ``passes`` and ``plan.momentum_reference`` the reference of the last pass.

    Raises:
        InvalidInputError: ``passes`` is not a whole number >= 0.
        PlanningError: a plan or an IK pass failed.
    """
    if isinstance(passes, bool) or not isinstance(passes, (int, np.integer)) or passes < 0:
        raise InvalidInputError(
            f"passes = {passes!r}; expected a whole number >= 0 of momentum re-plans "
            "(0: the plain CWC plan, 1: the default)."
        )
    plan = first_plan if first_plan is not None else planner.plan(
        boundary, weights=weights, solver=solver)
    for _ in range(int(passes)):
        reference = natural_momentum(humanoid, plan, rate_hz, tracking_weights, swing)
        linearization = (plan.r, plan.rd) if linearize else None
        # the previous plan is feasible here (only the momentum term changed), so its smallest
        # margin is a floor the re-plan can always keep: no worst-case margin is traded away
        plan = planner.plan(boundary, weights=replan_weights or weights, solver=solver,
                            momentum_reference=reference, momentum_linearization=linearization,
                            margin_floor=float(np.min(plan.margin)) - 1e-6)
    plan.extra["momentum_passes"] = int(passes)
    return plan
