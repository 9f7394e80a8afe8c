"""Re-planning in the simulation loop: the CWC planner as a receding-horizon controller.

:func:`~.simulation.simulate` with ``SimulationSettings(replanning=Replanning(...))`` and a
:class:`~wholebody_cwc.planning.receding.RecedingHorizonPlanner` (``replanner=``, e.g. from
:func:`~wholebody_cwc.walk.walk_replanner`) re-plans the walk's centroidal trajectory from the
simulated state while the inverse-dynamics controller tracks it:

* **when**: at a fixed rate (:attr:`Replanning.rate`, default 20 Hz: every second 25 ms knot,
  so a fixed-rate re-plan starts at a knot time and the measured state pins that knot
  exactly) and, between those, when the **disturbance detector** fires: the measured CoM
  more than :attr:`Replanning.com_threshold` [m] or its velocity more than
  :attr:`Replanning.velocity_threshold` [m/s] off the tracked plan, at most every
  :attr:`Replanning.min_interval` [s];
* **from what**: the measured CoM r [m], CoM velocity ṙ [m/s] and centroidal angular momentum
  k_G [kg m²/s] of the simulated state (Pinocchio's ``computeCentroidalMomentum`` on the
  MuJoCo state mapped to Pinocchio), the current time [s] (the re-planner finds the phase and
  the start knot);
* **what changes**: only the centroidal references of :class:`~.reference.ReferenceSample`
  (CoM r, ṙ, r̈ and ``k_G``, ``k̇_G = k̇_O - m r × r̈``, eq. 12 differentiated) are taken from
  the newest plan (:meth:`CentroidalPlan.at` at the current time), while the time lies in its
  horizon; after the horizon's end (and before the first re-plan) they are the nominal
  plan's. The whole-body references (soles, torso, posture, the feed-forward torques and
  forces) stay the motion's: the footholds are fixed;
* **simulated time does not advance during a solve** (the simulation is not real time): a
  re-plan's plan is tracked from the control step that asked for it. Each re-plan is recorded
  (:class:`ReplanRecord`: time, reason, status, wall time, iterations, horizon knots);
* **falls are judged against the nominal plan** (the simulation's ``fall_drop`` and
  ``fall_distance``: a re-plan follows the measured state, so the tracked plan is no yardstick);
  ``metrics["com_deviation_max_m"]`` is the distance from the tracked (newest) plan and
  ``metrics["replan"]["nominal_com_deviation_max_m"]`` the one from the nominal;
* **never raises in the loop**: an infeasible re-plan is tracked as the re-planner's relaxed
  (least-violating) plan, status ``"relaxed"``, and counted as infeasible; a ``"failed"`` one
  (no plan) keeps the previous plan; any exception of a re-plan is recorded with status
  ``"error"`` and the previous plan is kept.

``SimulationResult.metrics["replan"]`` (:meth:`LoopReplanner.summary`) holds ``count``,
``median_s``, ``max_s``, ``infeasible`` (relaxed + failed + error) and the per-status counts.
"""

from __future__ import annotations

import time as _time
from dataclasses import asdict, dataclass

import numpy as np

from ..exceptions import InvalidInputError
from .controller import check_number

#: Terminal conditions and momentum bounds of :class:`Replanning` (those of
#: :class:`~wholebody_cwc.planning.receding.RecedingHorizonPlanner`).
TERMINALS = ("nominal", "capture")
MOMENTUM_BOUNDS = ("nominal", "bounding-box")
#: Statuses of a :class:`ReplanRecord`: the re-planner's, plus ``"error"`` (an exception).
STATUSES = ("solved", "relaxed", "failed", "error")
#: Reasons of a re-plan.
REASONS = ("rate", "disturbance")


@dataclass(frozen=True)
class Replanning:
    """When and how the simulation loop re-plans (module docstring).

    Attributes:
        rate: Fixed re-plan rate [Hz] (> 0), re-plans at ``t_0 + k / rate``; None: only on the
            disturbance detector. 20 Hz (the default) re-plans at every second knot of the
            walks' 25 ms grid; the issue's range is 20-50 Hz.
        com_threshold: The detector fires when the measured CoM is farther than this from the
            tracked plan's [m] (> 0); None: no position detector.
        velocity_threshold: ... or the measured CoM velocity farther than this from the plan's
            [m/s] (> 0); None: no velocity detector.
        min_interval: Shortest time between two detector re-plans, and between a fixed-rate
            and a detector re-plan [s] (>= 0; a state that stays off the new plan would
            otherwise re-plan at every control step).
        horizon: Horizon of a re-plan [s] (> 0; default 1.6 s, 65 knots).
        terminal: ``"nominal"`` (the nominal plan's state at the horizon's end) or
            ``"capture"`` (a capture-point terminal set), see ``RecedingHorizonPlanner``.
        momentum_bound: ``"nominal"`` (eq. 18 as planned) or ``"bounding-box"``.

    Raises:
        InvalidInputError: a field out of range, or neither a rate nor a detector.
    """

    rate: float | None = 20.0
    com_threshold: float | None = 0.02
    velocity_threshold: float | None = 0.1
    min_interval: float = 0.025
    horizon: float = 1.6
    terminal: str = "nominal"
    momentum_bound: str = "nominal"

    def __post_init__(self) -> None:
        """Validate every field (units in the class docstring).

        Raises:
            InvalidInputError: the message names the field, its value and the fix.
        """
        owner = "Replanning"
        for name, unit in (("rate", "[Hz]"), ("com_threshold", "[m]"),
                           ("velocity_threshold", "[m/s]")):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, check_number(
                    owner, name, getattr(self, name), unit, strict=True,
                    fix="Pass None to switch it off."))
        object.__setattr__(self, "min_interval", check_number(
            owner, "min_interval", self.min_interval, "[s]",
            fix="Use 0 to let the detector re-plan at every control step."))
        object.__setattr__(self, "horizon", check_number(
            owner, "horizon", self.horizon, "[s]", strict=True,
            fix="The default is 1.6 s (65 knots of 25 ms)."))
        if self.rate is None and self.com_threshold is None and self.velocity_threshold is None:
            raise InvalidInputError(
                "Replanning(rate=None, com_threshold=None, velocity_threshold=None) never "
                "re-plans; give a rate [Hz] (e.g. 20) or a detector threshold, or pass "
                "replanning=None for the open-loop plan.")
        if self.terminal not in TERMINALS:
            raise InvalidInputError(
                f"Replanning.terminal = {self.terminal!r}; expected one of "
                f"{', '.join(TERMINALS)}.")
        if self.momentum_bound not in MOMENTUM_BOUNDS:
            raise InvalidInputError(
                f"Replanning.momentum_bound = {self.momentum_bound!r}; expected one of "
                f"{', '.join(MOMENTUM_BOUNDS)}.")


@dataclass
class ReplanRecord:
    """One re-plan in the loop.

    Attributes:
        t: Simulated time of the re-plan [s].
        reason: ``"rate"`` or ``"disturbance"``.
        status: ``"solved"``, ``"relaxed"``, ``"failed"`` or ``"error"`` (:data:`STATUSES`).
        wall_time_s: Wall time of the re-plan [s].
        iterations: Solver iterations.
        horizon_knots: Knots of the horizon problem (0 on ``"error"``).
        com_error_m: Measured CoM's distance from the tracked plan's at the re-plan [m].
        message: The exception's text (status ``"error"``), else empty.
    """

    t: float
    reason: str
    status: str
    wall_time_s: float
    iterations: int
    horizon_knots: int
    com_error_m: float
    message: str = ""


class LoopReplanner:
    """The re-planning state of one simulation (module docstring).

    Args:
        replanner: The :class:`~wholebody_cwc.planning.receding.RecedingHorizonPlanner` of the
            simulated walk's plan (its nominal plan must be the simulated plan).
        settings: The :class:`Replanning` settings.
        humanoid: The :class:`~wholebody_cwc.Humanoid` (its Pinocchio model measures the
            centroidal state).
        plan: The simulated :class:`~wholebody_cwc.CentroidalPlan`.

    Raises:
        InvalidInputError: not a re-planner, or one of another plan.
    """

    def __init__(self, replanner, settings: Replanning, humanoid, plan):
        """Check that ``replanner`` re-plans ``plan``; see the class docstring."""
        from ..planning.receding import RecedingHorizonPlanner

        if not isinstance(settings, Replanning):
            raise InvalidInputError(
                f"replanning = {settings!r}; expected a Replanning "
                "(wholebody_cwc.sim.replanning.Replanning(...)) or None.")
        if not isinstance(replanner, RecedingHorizonPlanner):
            raise InvalidInputError(
                f"replanner is a {type(replanner).__name__}; SimulationSettings.replanning "
                "needs a RecedingHorizonPlanner of the walk's plan: pass replanner="
                "walk_replanner(...) (wholebody_cwc.walk) to simulate.")
        nominal = replanner.nominal
        if nominal.n_knots != plan.n_knots or not np.allclose(nominal.t, plan.t) or not (
                np.allclose(nominal.r, plan.r, atol=1e-9)):
            raise InvalidInputError(
                f"the re-planner's nominal plan ({nominal.n_knots} knots, "
                f"{nominal.duration:.3f} s) is not the simulated plan ({plan.n_knots} knots, "
                f"{plan.duration:.3f} s); build the re-planner from the simulated plan.")
        self.replanner, self.settings = replanner, settings
        self.mass = float(plan.mass)
        self.model = humanoid.model
        self.data = humanoid.model.createData()
        self.records: list[ReplanRecord] = []
        self.plan = None  # the newest plan (CentroidalPlan over its horizon), or None
        self._last = -np.inf
        self._next_rate = None
        self._end = float(plan.t[-1])
        #: The nominal plan's CoM at the last :meth:`step` [m] (the simulation's fall check).
        self.nominal_com = np.zeros(3)
        #: Largest distance of the measured CoM from the nominal plan's [m].
        self.nominal_deviation = 0.0

    def measure(self, q: np.ndarray, v: np.ndarray):
        """``(r [m], ṙ [m/s], k_G [kg m²/s])`` of Pinocchio state (q, v): centroidal momentum."""
        import pinocchio as pin

        pin.computeCentroidalMomentum(self.model, self.data, q, v)
        momentum = self.data.hg
        return (self.data.com[0].copy(), momentum.linear / self.mass,
                momentum.angular.copy())

    def apply(self, sample, t: float) -> None:
        """Overwrite ``sample``'s centroidal references with the newest plan's at t [s] (in place).

        Nothing changes when there is no plan yet or t is past its horizon (the nominal's).
        """
        plan = self.plan
        if plan is None or not plan.t[0] - 1e-9 <= t <= plan.t[-1] + 1e-9:
            return
        ref = plan.at(t)
        sample.com[:] = ref["r"]
        sample.com_velocity[:] = ref["rd"]
        sample.com_acceleration[:] = ref["rdd"]
        sample.k_g[:] = ref["k_G"]
        sample.k_g_rate[:] = ref["k_O_dot"] - self.mass * np.cross(ref["r"], ref["rdd"])

    def step(self, t: float, q: np.ndarray, v: np.ndarray, sample) -> ReplanRecord | None:
        """At control time t [s]: re-plan if due (rate or detector), then :meth:`apply`.

        ``sample`` is the control step's reference (the nominal's, its swing adjustments
        made); never raises (module docstring).

        Returns:
            The re-plan's record, or None when none was due.
        """
        settings = self.settings
        record = None
        self.nominal_com[:] = sample.com
        if t < self._end - 1e-9:
            self.apply(sample, t)
            reason = None
            if settings.rate is not None:
                if self._next_rate is None:
                    self._next_rate = t
                if t >= self._next_rate - 1e-9:
                    reason = "rate"
                    while self._next_rate <= t + 1e-9:
                        self._next_rate += 1.0 / settings.rate
            com, velocity, momentum = self.measure(q, v)
            self.nominal_deviation = max(self.nominal_deviation,
                                         float(np.linalg.norm(com - self.nominal_com)))
            error = float(np.linalg.norm(com - sample.com))
            if reason is None and t - self._last >= settings.min_interval - 1e-9 and (
                    (settings.com_threshold is not None and error > settings.com_threshold)
                    or (settings.velocity_threshold is not None and float(np.linalg.norm(
                        velocity - sample.com_velocity)) > settings.velocity_threshold)):
                reason = "disturbance"
            if reason is not None:  # the new plan's references from this step on
                record = self._replan(t, reason, com, velocity, momentum, error)
                self.apply(sample, t)
        else:
            self.apply(sample, t)
        return record

    def _replan(self, t, reason, com, velocity, momentum, error) -> ReplanRecord:
        start = _time.perf_counter()
        try:
            result = self.replanner.replan(t, com, velocity, momentum)
        except Exception as exception:  # noqa: BLE001 -- the loop goes on (module docstring)
            record = ReplanRecord(t, reason, "error", _time.perf_counter() - start, 0, 0,
                                  error, f"{type(exception).__name__}: {exception}")
        else:
            if result.plan is not None:
                self.plan = result.plan
            record = ReplanRecord(t, reason, result.status, result.wall_time_s,
                                  int(result.iterations), int(result.horizon_knots), error)
        self._last = t
        self.records.append(record)
        return record

    def summary(self) -> dict:
        """``metrics["replan"]``: count, median / max / total wall time [s], infeasible, ...

        ``infeasible`` counts the re-plans that were not solved (relaxed, failed or error).
        """
        times = [r.wall_time_s for r in self.records]
        statuses = {status: sum(r.status == status for r in self.records)
                    for status in STATUSES}
        return {
            "count": len(self.records),
            "median_s": float(np.median(times)) if times else None,
            "max_s": float(np.max(times)) if times else None,
            "total_s": float(np.sum(times)),
            "infeasible": len(self.records) - statuses["solved"],
            "status_counts": statuses,
            "reasons": {reason: sum(r.reason == reason for r in self.records)
                        for reason in REASONS},
            "iterations_median": (float(np.median([r.iterations for r in self.records]))
                                  if self.records else None),
            "nominal_com_deviation_max_m": self.nominal_deviation,
            "horizon_knots_max": max((r.horizon_knots for r in self.records), default=0),
            "settings": asdict(self.settings),
            "records": [asdict(r) for r in self.records],
        }
