"""Weights of the CWC planner's objective (eq. 23), in one documented dataclass."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..exceptions import InvalidInputError


@dataclass(frozen=True)
class CwcWeights:
    """Weights of eq. 23: ``min Σ_i -c_ε ε[i] + c_s s[i] + c_r̈ |r̈[i]|²``.

    The margin ε is a Q_w-norm of a wrench (with Q_w = I: [N] and [N m] mixed), s bounds
    |k_G|_1 [kg m^2/s], r̈ is in [m/s^2]; each weight has the inverse unit of its term so the
    objective is dimensionless. Defaults c_ε = 1, c_s = 1, c_r̈ = 1: on paper-flat (Talos) they
    give a smooth CoM (|r̈| < 2 m/s^2) and a margin of at least ~48 at every knot. The prototype's
    c_r̈ = 0.01 lets the optimizer bounce the CoM vertically (|r̈_z| up to 40 m/s^2) to inflate ε
    in single support, with ε = 0 at the single-support boundaries (docs/formulation.md).

    Attributes:
        margin: c_ε [1/N] (> 0): reward on the CWC margin ε of every knot.
        momentum: c_s [s/(kg m^2)] (> 0): penalty on the |k_G|_1 bound s of every knot.
        com_acceleration: c_r̈ [s^4/m^2] (> 0): penalty on |r̈|² of every knot.
    """

    margin: float = 1.0
    momentum: float = 1.0
    com_acceleration: float = 1.0

    def __post_init__(self) -> None:
        """Check that every weight is positive and finite (the paper requires c > 0)."""
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value <= 0:
                raise InvalidInputError(
                    f"CwcWeights.{name} = {value}; expected a finite weight > 0 (eq. 23)."
                )

    def to_dict(self) -> dict:
        """Plan-file form ``{margin, momentum, com_acceleration}``."""
        return asdict(self)
