"""Weights of the CWC planner's objective (eq. 23 and the robust objective), in one dataclass."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from ..exceptions import InvalidInputError

#: The objectives of :class:`~wholebody_cwc.CwcPlanner`: the paper's eq. 23, and the default one
#: that also maximizes the smallest margin and regularizes the motion (docs/formulation.md).
OBJECTIVES = ("robust", "paper")
#: Weights that only the robust objective uses.
ROBUST_WEIGHTS = ("worst_margin", "com_centering", "com_height", "com_jerk", "momentum_rate_change")


@dataclass(frozen=True)
class CwcWeights:
    """Weights of the planner's objective.

    The paper's eq. 23 (``objective="paper"``)::

        min Σ_i  -c_ε ε[i] + c_s s[i] + c_r̈ |r̈[i]|²

    The robust objective (``objective="robust"``, the default) adds, with ε_min the smallest
    margin of the whole walk (an auxiliary variable, ``ε_min <= ε[i]`` at every knot)::

        - c_min N ε_min
        + Σ_i  c_c |r_xy[i] - c_xy[i]|² + c_h (r_z[i] - c_z[i] - h)²
        + Σ_i  c_j |r̈[i] - r̈[i-1]|² + c_k |g[i] - g[i-1]|²,  g = k̇_O - m r̄ × r̈

    with c[i] the centre of the stance soles of knot i's phase, h the nominal CoM height above
    them and N the number of knots (so c_min = 1 values the smallest margin as much as all
    margins together). The first term makes the plan maximize the worst case first and the sum
    second; the regularization terms are small: they decide where margins tie (a centred,
    level, calm CoM) and smooth the starts and the phase switches.

    The margin ε is a Q_w-norm of a wrench (with Q_w = I: [N] and [N m] mixed), s bounds
    |k_G|_1 [kg m^2/s], r̈ is in [m/s^2], k̇_O in [N m]; each weight has the inverse unit of its
    term so the objective is dimensionless. With c_r̈ = 1 the CoM is smooth (|r̈| < 2 m/s^2 on
    paper-flat); the prototype's c_r̈ = 0.01 lets the optimizer bounce the CoM vertically to
    inflate ε in single support (docs/formulation.md).

    Attributes:
        margin: c_ε [1/N] (> 0): reward on the CWC margin ε of every knot.
        momentum: c_s [s/(kg m^2)] (> 0): penalty on the |k_G|_1 bound s of every knot.
        com_acceleration: c_r̈ [s^4/m^2] (> 0): penalty on |r̈|² of every knot.
        worst_margin: c_min [1/N] (>= 0): reward on the smallest margin ε_min, times N.
        com_centering: c_c [1/m^2] (>= 0): CoM (x, y) toward the centre of the stance soles.
        com_height: c_h [1/m^2] (>= 0): CoM height toward the nominal height above the soles.
        com_jerk: c_j [s^4/m^2] (>= 0): change of r̈ from one knot to the next.
        momentum_rate_change: c_k [1/(N m)^2] (>= 0): change from knot to knot of the
            centroidal momentum rate k̇_G = k̇_O - m r × r̈ linearized at the CoM targets r̄
            (``g`` above; :meth:`CwcProblem.com_targets`); 0 by
            default (with c_j on r̈ the starts and switches are calm already, and the term
            adds 3 link variables to knot-ipm's Schur complement).
    """

    margin: float = 1.0
    momentum: float = 1.0
    com_acceleration: float = 1.0
    worst_margin: float = 1.0
    com_centering: float = 100.0
    com_height: float = 100.0
    com_jerk: float = 10.0
    momentum_rate_change: float = 0.0

    def __post_init__(self) -> None:
        """Check that every weight is finite, the paper's positive and the robust ones >= 0."""
        for item in fields(self):
            value = getattr(self, item.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise InvalidInputError(
                    f"CwcWeights.{item.name} = {value!r}; expected a number."
                )
            robust = item.name in ROBUST_WEIGHTS
            if not np.isfinite(value) or value < 0 or (value == 0 and not robust):
                expected = ">= 0" if robust else "> 0 (eq. 23)"
                raise InvalidInputError(
                    f"CwcWeights.{item.name} = {value}; expected a finite weight {expected}."
                )

    @classmethod
    def defaults(cls, objective: str = "robust") -> CwcWeights:
        """The planner's default weights for ``objective`` (used when ``weights=None``).

        ``"paper"``: c_ε = c_s = c_r̈ = 1 (eq. 23). ``"robust"``: the same but c_s = 3: with
        c_s = 1 the sum of margins pays for spinning up |k_G| to ~7 kg m^2/s in the first
        0.2 s of a walk (a rate of angular momentum that cancels the gravity torque of the
        initial CoM's 1 cm offset from the stance centre, then brakes); c_s = 3 keeps it below
        0.3 kg m^2/s for 0.5 % of the smallest margin (docs/formulation.md).
        """
        if objective not in OBJECTIVES:
            raise InvalidInputError(
                f"objective = {objective!r}; expected one of {', '.join(OBJECTIVES)}."
            )
        return cls() if objective == "paper" else cls(momentum=3.0)

    def to_dict(self, objective: str = "robust") -> dict:
        """Plan-file form: the weights the objective uses (eq. 23's three for ``"paper"``)."""
        out = asdict(self)
        if objective == "paper":
            out = {key: value for key, value in out.items() if key not in ROBUST_WEIGHTS}
        return out
