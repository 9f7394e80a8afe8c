"""Push recovery: the largest impulse on the base at mid single support that a walk survives.

:func:`push_time` picks the middle of a single-support phase of the plan; :func:`survives`
simulates the walk with one :class:`~.simulation.Push` (0.1 s, world axes) until ``after``
seconds past it; :func:`largest_impulse` bisects the impulse magnitude along a direction.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..exceptions import InvalidInputError
from .simulation import Push, SimulationSettings, simulate


def push_time(plan, index: int = 1) -> float:
    """Middle of the plan's ``index``-th single-support phase (0-based) [s]."""
    singles = [p for p in plan.phases if p.get("kind") == "single"]
    if not singles:
        raise InvalidInputError("the plan has no single-support phase to push in.")
    phase = singles[min(index, len(singles) - 1)]
    return 0.5 * (float(phase["start"]) + float(phase["end"]))


def survives(robot, plan, motion, boxes, impulse, time: float, after: float = 1.5,
             settings: SimulationSettings | None = None, dynamics=None, sim_model=None):
    """Whether the walk stays up with a push of ``impulse`` [N s] (3,) at ``time`` [s].

    The simulation stops ``after`` [s] past the push (or at the motion's end).

    Returns:
        ``(survived, result)``.
    """
    settings = settings or SimulationSettings()
    duration = min(time + after, float(motion.t[-1])) - float(motion.t[0])
    settings = replace(settings, pushes=(Push(time, tuple(impulse)),), duration=duration)
    result = simulate(robot, plan, motion, boxes, dynamics, settings, sim_model=sim_model)
    return not result.fell, result


def largest_impulse(robot, plan, motion, boxes, direction, time: float, high: float,
                    tolerance: float = 1.0, settings=None, dynamics=None, sim_model=None
                    ) -> tuple[float, list]:
    """Bisection of the largest survived impulse magnitude along ``direction`` [N s].

    Args:
        robot: The :class:`~wholebody_cwc.Humanoid`.
        plan: Its plan.
        motion: Its whole-body motion.
        boxes: The terrain (:class:`~.model.GroundBox` list, None: flat floor).
        direction: Push direction (3,), world axes (normalized here).
        time: Push start [s].
        high: An impulse expected to make the robot fall [N s] (doubled until it does).
        tolerance: Bracket width at which to stop [N s].
        settings: :class:`~.simulation.SimulationSettings` (the push replaces its pushes).
        dynamics: The motion's dynamics (computed once by the caller: faster).
        sim_model: A MuJoCo model already built for ``boxes``.

    Returns:
        ``(largest survived impulse, [(impulse, survived), ...] tried)``.
    """
    direction = np.asarray(direction, float)
    direction = direction / np.linalg.norm(direction)

    def test(magnitude):
        ok, _ = survives(robot, plan, motion, boxes, magnitude * direction, time,
                         settings=settings, dynamics=dynamics, sim_model=sim_model)
        return ok

    return largest_survived(test, high, tolerance, limit=1e4)


def largest_survived(test, high: float, tolerance: float, limit: float = 1e3):
    """Bisection of the largest magnitude ``m`` with ``test(m)`` true [N s].

    ``test(0)`` is assumed true; ``high`` is doubled while ``test`` holds (up to ``limit``),
    then the bracket is halved until it is ``tolerance`` wide.

    Returns:
        ``(largest survived magnitude, [(magnitude, survived), ...] tried)``.
    """
    tried, low = [], 0.0

    def check(magnitude):
        ok = bool(test(magnitude))
        tried.append((float(magnitude), ok))
        return ok

    while check(high):
        low, high = high, 2.0 * high
        if high > limit:
            return low, tried
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        if check(middle):
            low = middle
        else:
            high = middle
    return low, tried
