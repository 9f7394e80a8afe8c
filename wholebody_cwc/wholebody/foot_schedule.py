"""The foot schedule of a centroidal plan: footholds and swing intervals of each foot.

Recovered from the plan's phases; the tracker and the consistency report share it. Lengths [m],
times [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError

FEET = ("left", "right")



# --------------------------------------------------------------------------- foot schedule
@dataclass(frozen=True)
class Foothold:
    """One foot resting on one surface over a time interval.

    Attributes:
        foot: ``"left"`` or ``"right"``.
        name: Contact name in the plan.
        start: First time the foot is on it [s].
        end: Last time the foot is on it [s].
        position: Sole-frame origin on the surface, world [m] (3,).
        rotation: Sole-frame rotation in world (3, 3); columns: sole x, y, surface normal.
        points: Contact polygon vertices in world [m] (K, 3).
    """

    foot: str
    name: str
    start: float
    end: float
    position: np.ndarray
    rotation: np.ndarray
    points: np.ndarray

    @property
    def pose(self) -> pin.SE3:
        """World pose of the sole frame on this foothold."""
        return pin.SE3(self.rotation, self.position)

    @property
    def top(self) -> float:
        """Highest world z of the contact polygon [m]."""
        return float(self.points[:, 2].max())


@dataclass(frozen=True)
class Swing:
    """A foot in the air between two footholds.

    Attributes:
        foot: ``"left"`` or ``"right"``.
        start: Lift-off time [s] (end of ``lift_off``).
        end: Touch-down time [s] (start of ``touch_down``).
        lift_off: Foothold the foot leaves.
        touch_down: Foothold the foot lands on.
    """

    foot: str
    start: float
    end: float
    lift_off: Foothold
    touch_down: Foothold

    @property
    def duration(self) -> float:
        """Swing duration [s]."""
        return self.end - self.start

    @property
    def middle(self) -> float:
        """Mid-swing time [s]."""
        return 0.5 * (self.start + self.end)


@dataclass(frozen=True)
class FootSchedule:
    """Footholds and swings of both feet, recovered from a plan's phases.

    Attributes:
        footholds: Per foot, its footholds in time order.
        swings: All swings, in time order.
    """

    footholds: dict
    swings: tuple

    def in_contact(self, foot: str, times: np.ndarray) -> np.ndarray:
        """Whether ``foot`` is on a foothold at each time (closed intervals) (M,) bool."""
        times = np.asarray(times, float)
        contact = np.zeros(times.shape, bool)
        for hold in self.footholds[foot]:
            contact |= (times >= hold.start - 1e-9) & (times <= hold.end + 1e-9)
        return contact

    def foothold_at(self, foot: str, time: float) -> Foothold | None:
        """The foothold ``foot`` is on at ``time`` [s], or None while swinging."""
        for hold in self.footholds[foot]:
            if hold.start - 1e-9 <= time <= hold.end + 1e-9:
                return hold
        return None


def foot_schedule(plan) -> FootSchedule:
    """Recover every foot's footholds and swing intervals from ``plan.phases``.

    A foot present in consecutive phases on the same surface keeps one foothold; a foot absent
    from a phase swings from its previous to its next foothold.

    Args:
        plan: A :class:`~wholebody_cwc.CentroidalPlan`.

    Returns:
        The :class:`FootSchedule`.

    Raises:
        InvalidInputError: a phase lacks contact data, a foot is not on the ground in the first
            and last phases, or it changes surface between two phases without a swing.
    """
    phases = getattr(plan, "phases", None)
    if not phases:
        raise InvalidInputError("the plan has no phases; expected a CentroidalPlan with phases.")
    raw: dict[str, list[dict]] = {foot: [] for foot in FEET}
    for index, phase in enumerate(phases):
        try:
            start, end = float(phase["start"]), float(phase["end"])
            contacts = phase["contacts"]
        except (KeyError, TypeError) as error:
            raise InvalidInputError(
                f"plan phase {index} lacks {error}; expected start, end and contacts."
            ) from error
        for contact in contacts:
            try:
                foot = contact["foot"]
                position = np.array(contact["position"], float)
                rotation = np.array(contact["rotation"], float)
                points = np.array(contact["points"], float)
                name = str(contact.get("name", f"{foot}_{index}"))
            except (KeyError, TypeError) as error:
                raise InvalidInputError(
                    f"plan phase {index}: a contact lacks {error}; expected foot, position, "
                    "rotation and points (plans written by CwcPlanner have them)."
                ) from error
            if foot not in FEET:
                raise InvalidInputError(f"plan phase {index}: contact foot {foot!r} not in {FEET}.")
            if position.shape != (3,) or rotation.shape != (3, 3) or points.ndim != 2:
                raise InvalidInputError(
                    f"plan phase {index}, contact {name!r}: position {position.shape}, rotation "
                    f"{rotation.shape}; expected (3,) and (3, 3)."
                )
            holds = raw[foot]
            if holds and abs(holds[-1]["end"] - start) < 1e-9:
                same = np.allclose(holds[-1]["position"], position, atol=1e-9) and np.allclose(
                    holds[-1]["rotation"], rotation, atol=1e-9
                )
                if not same:
                    raise InvalidInputError(
                        f"the {foot} foot moves from {holds[-1]['name']!r} to {name!r} at "
                        f"t = {start:.3f} s without a swing phase in between."
                    )
                holds[-1]["end"] = end
            else:
                holds.append(
                    {
                        "name": name,
                        "start": start,
                        "end": end,
                        "position": position,
                        "rotation": rotation,
                        "points": points,
                    }
                )
    t_first, t_last = float(phases[0]["start"]), float(phases[-1]["end"])
    footholds = {}
    for foot in FEET:
        holds = raw[foot]
        if not holds or holds[0]["start"] > t_first + 1e-9 or holds[-1]["end"] < t_last - 1e-9:
            raise InvalidInputError(
                f"the {foot} foot must be on the ground in the first and the last phase of the "
                "plan (whole-body tracking starts and ends in a stance)."
            )
        footholds[foot] = tuple(Foothold(foot, **hold) for hold in holds)
    swings = [
        Swing(foot, a.end, b.start, a, b)
        for foot in FEET
        for a, b in zip(footholds[foot][:-1], footholds[foot][1:], strict=True)
    ]
    swings.sort(key=lambda swing: swing.start)
    return FootSchedule(footholds, tuple(swings))





def contact_switch_times(plan) -> np.ndarray:
    """Times [s] of the plan's phase changes: ``t[k]`` where knot k+1 is in another phase."""
    phase = np.asarray(plan.phase)
    return np.asarray(plan.t, float)[:-1][phase[1:] != phase[:-1]]


def piecewise_between(t: np.ndarray, breaks, difference) -> np.ndarray:
    """``difference`` applied to each piece of the sample grid between ``breaks``, stitched.

    A sample on a break (within 1e-9 s) ends one piece and starts the next; it keeps the value
    of the piece that *ends* there (the left limit: the plan's convention, knot k stands for
    ``(t[k-1], t[k]]``). So no finite difference crosses a contact switch, where the plan's r̈
    and k̇_O jump.

    Args:
        t: Sample times [s] (M,).
        breaks: Times [s] (e.g. :func:`contact_switch_times`).
        difference: ``difference(first, last)`` → the values (last - first + 1, ...) of the
            samples ``first..last``.

    Returns:
        The stitched values (M, ...).
    """
    breaks = np.asarray(breaks, float).reshape(-1)
    near = np.clip(np.searchsorted(t, breaks), 1, len(t) - 2) if len(t) > 2 else []
    cuts = sorted({int(j) for j, b in zip(near, breaks, strict=False) if abs(t[j] - b) < 1e-9})
    if not cuts:
        return difference(0, len(t) - 1)
    bounds = [0, *cuts, len(t) - 1]
    pieces = []
    for first, last in zip(bounds[:-1], bounds[1:], strict=True):
        values = difference(first, last)
        pieces.append(values if first == 0 else values[1:])
    return np.concatenate(pieces)
