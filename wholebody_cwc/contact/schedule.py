"""Footsteps with timing → contact phases → time knots (Sec. III-A).

A walk is initial double support, then for every footstep a single support (the stepping foot in
the air) followed by a double support (the foot landed), the last double support being the final
one. Each knot carries its phase, hence its active contacts and its wrench cone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..exceptions import GeometryError, InvalidInputError
from .surface import ContactSurface

FEET = ("left", "right")


@dataclass(frozen=True)
class Footstep:
    """One footstep: ``foot`` lands on ``surface`` (a sole-sized :class:`ContactSurface`).

    Attributes:
        foot: ``"left"`` or ``"right"``.
        surface: Where the sole lands (pose, polygon, friction).
    """

    foot: str
    surface: ContactSurface

    def __post_init__(self) -> None:
        """Validate the foot name."""
        if self.foot not in FEET:
            raise InvalidInputError(f"footstep foot = {self.foot!r}; expected one of {FEET}.")


def check_stance(left: ContactSurface, right: ContactSurface, where: str = "stance") -> None:
    """Two soles of a double support: not crossed, not overlapping (horizontal projection).

    In the left sole's horizontal frame, the right sole's centre must lie to the right (−y) by
    at least half the left sole's width plus half the right sole's width (each sole's extent
    along its own y axis).

    Raises:
        GeometryError: crossing or overlapping soles (the message gives the distances).
    """
    axis = np.array(left.rotation[:2, 1], float)
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:  # a vertical sole: nothing to compare
        return
    axis /= norm
    lateral = float(-(right.center[:2] - left.center[:2]) @ axis)
    needed = 0.5 * (np.ptp(left.vertices[:, 1]) + np.ptp(right.vertices[:, 1]))
    if lateral < 0:
        raise GeometryError(
            f"{where}: the right sole {right.name!r} is {-lateral:.3f} m to the LEFT of the left "
            f"sole {left.name!r}: the feet cross. Put the right foot to the right (by at least "
            f"{needed:.3f} m, the soles' width), or pass allow_unusual=True."
        )
    if lateral < needed - 1e-6:
        raise GeometryError(
            f"{where}: soles {left.name!r} and {right.name!r} are {lateral:.3f} m apart "
            f"laterally; they overlap: at least {needed:.3f} m (the soles' width) is needed. "
            "Widen the stance, or pass allow_unusual=True."
        )


@dataclass(frozen=True)
class GaitTiming:
    """Durations of the walking phases and the knot spacing.

    Attributes:
        dt: Target knot spacing [s]; each phase gets ``round(duration / dt)`` intervals.
        initial_double_support: First double support [s].
        single_support: Each single support [s].
        double_support: Each intermediate double support [s].
        final_double_support: Last double support [s].
    """

    dt: float = 0.025
    initial_double_support: float = 1.6
    single_support: float = 0.6
    double_support: float = 0.3
    final_double_support: float = 1.6

    def __post_init__(self) -> None:
        """Check that every duration is positive and finite."""
        for name in (
            "dt",
            "initial_double_support",
            "single_support",
            "double_support",
            "final_double_support",
        ):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise InvalidInputError(f"GaitTiming.{name} = {value} s; expected > 0.")
        if self.dt > min(self.single_support, self.double_support):
            raise InvalidInputError(
                f"GaitTiming.dt = {self.dt} s is longer than a phase; use dt <= "
                f"{min(self.single_support, self.double_support)} s."
            )


@dataclass(frozen=True)
class ContactPhase:
    """A time interval with a fixed set of contacts.

    Attributes:
        contacts: Active contact surfaces.
        feet: Foot of each contact (``"left"``/``"right"``), same order.
        start: Start time [s].
        end: End time [s].
    """

    contacts: tuple[ContactSurface, ...]
    feet: tuple[str, ...]
    start: float
    end: float

    @property
    def kind(self) -> str:
        """``"double"`` or ``"single"`` support."""
        return "double" if len(self.contacts) >= 2 else "single"

    @property
    def duration(self) -> float:
        """Phase duration [s]."""
        return self.end - self.start

    @property
    def support_center(self) -> np.ndarray:
        """Middle of the stance soles' centres [m] (3,)."""
        return np.mean([contact.center for contact in self.contacts], axis=0)

    def describe(self) -> str:
        """Short text such as ``"single support on right (1.60-2.20 s)"``."""
        feet = " and ".join(self.feet)
        return f"{self.kind} support on {feet} ({self.start:.2f}-{self.end:.2f} s)"


class ContactSchedule:
    """Contact phases and the time knots of the planning problem.

    Knot ``i > 0`` stands for the interval ``(t[i-1], t[i]]`` (eq. 11 is backward Euler on r̈ and
    k̇_O, so r̈[i] acts over that interval) and belongs to the phase containing it; knot 0 belongs
    to the first phase.

    Attributes:
        phases: The contact phases, in time order.
        t: Knot times [s], (N,).
        phase_of_knot: Phase index of every knot, (N,).
        dt: Knot intervals ``t[i+1] - t[i]`` [s], (N-1,).
    """

    def __init__(self, phases: Sequence[ContactPhase], t: np.ndarray):
        """Build from phases and knot times (use the ``from_*`` constructors)."""
        self.phases = tuple(phases)
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
            raise InvalidInputError(
                "knot times must be a finite, strictly increasing array (N>=2)."
            )
        if not self.phases:
            raise InvalidInputError("a schedule needs at least one contact phase.")
        for k, (a, b) in enumerate(zip(self.phases[:-1], self.phases[1:], strict=False)):
            if abs(a.end - b.start) > 1e-9:
                raise InvalidInputError(
                    f"phase {k} ends at {a.end} s but phase {k + 1} starts at {b.start} s; "
                    "phases must be contiguous."
                )
        ends = np.array([phase.end for phase in self.phases])
        self.t = t
        self.dt = np.diff(t)
        self.phase_of_knot = np.minimum(np.searchsorted(ends, t - 1e-9), len(self.phases) - 1)
        self.phase_of_knot[0] = 0

    @property
    def n_knots(self) -> int:
        """Number of knots N."""
        return len(self.t)

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self.t[-1] - self.t[0])

    def knots_of_phase(self, phase: int) -> np.ndarray:
        """Indices of the knots of ``phase``."""
        return np.flatnonzero(self.phase_of_knot == phase)

    @classmethod
    def from_phases(cls, phases: Sequence[ContactPhase], dt: float) -> ContactSchedule:
        """Knots every ~``dt`` [s]: each phase gets ``max(1, round(duration / dt))`` intervals."""
        from ..validation import finite_scalar

        dt = finite_scalar("dt (knot spacing)", dt, "s", positive=True)
        if len(phases) == 0:
            raise InvalidInputError("phases is empty; a schedule needs at least one phase.")
        times = [phases[0].start]
        for phase in phases:
            n = max(1, round(phase.duration / dt))
            times.extend(np.linspace(phase.start, phase.end, n + 1)[1:])
        return cls(phases, np.array(times))

    @classmethod
    def from_footsteps(
        cls,
        initial_left: ContactSurface,
        initial_right: ContactSurface,
        footsteps: Sequence[Footstep],
        timing: GaitTiming | None = None,
        allow_unusual: bool = False,
        durations: Sequence[tuple[float | None, float | None]] | None = None,
    ) -> ContactSchedule:
        """Walk: initial double support, then single/double support for every footstep.

        Every double support is checked (:func:`check_stance`): the right sole lies to the right
        of the left one (no crossing) and the soles are apart laterally by at least their
        half-widths' sum (no overlap).

        Args:
            initial_left: Left sole contact at the start.
            initial_right: Right sole contact at the start.
            footsteps: Footsteps in order; consecutive steps normally alternate feet.
            timing: Phase durations and knot spacing (defaults: :class:`GaitTiming`).
            allow_unusual: Skip the stance checks (crossing or overlapping feet, for research).
            durations: Per footstep ``(single_support, double_support)`` [s], this step's swing
                and the double support after it; None (the list or an entry) takes ``timing``'s.

        Returns:
            The schedule; with no footsteps, a single double-support phase.

        Raises:
            GeometryError: crossing or overlapping soles in a double support.
        """
        if timing is not None and not isinstance(timing, GaitTiming):
            raise InvalidInputError(
                f"timing is a {type(timing).__name__}; expected GaitTiming or None."
            )
        for label, contact in (("initial_left", initial_left), ("initial_right", initial_right)):
            if not isinstance(contact, ContactSurface):
                raise InvalidInputError(
                    f"{label} is a {type(contact).__name__}; expected a ContactSurface."
                )
        timing = timing or GaitTiming()
        where = {"left": initial_left, "right": initial_right}
        if not allow_unusual:
            check_stance(initial_left, initial_right, "the initial stance")
        phases = []
        t = 0.0
        first_duration = timing.initial_double_support if footsteps else timing.final_double_support
        phases.append(ContactPhase((where["left"], where["right"]), FEET, t, t + first_duration))
        t += first_duration
        for k, step in enumerate(footsteps):
            if not isinstance(step, Footstep):
                raise InvalidInputError(f"footsteps[{k}] = {step!r}; expected a Footstep.")
            single, double = (
                durations[k] if durations is not None and k < len(durations) else (None, None)
            )
            single = timing.single_support if single is None else single
            stance = "right" if step.foot == "left" else "left"
            phases.append(ContactPhase((where[stance],), (stance,), t, t + single))
            t += single
            where[step.foot] = step.surface
            if not allow_unusual:
                check_stance(where["left"], where["right"], f"footsteps[{k}] ({step.foot})")
            if double is None:
                last = k == len(footsteps) - 1
                double = timing.final_double_support if last else timing.double_support
            phases.append(ContactPhase((where["left"], where["right"]), FEET, t, t + double))
            t += double
        return cls.from_phases(phases, timing.dt)
