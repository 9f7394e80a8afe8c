"""How well a whole-body motion realizes a centroidal plan, recomputed with Pinocchio.

From ``q`` and ``v`` alone (:meth:`~wholebody_cwc.WholeBodyMotion.consistency_report` builds
it): CoM, centroidal angular momentum, stance soles, joint limits, swing clearance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


# --------------------------------------------------------------------------- report
@dataclass(eq=False)
class ConsistencyReport:
    """How well a whole-body motion realizes a centroidal plan, recomputed with Pinocchio.

    All quantities come from the motion's ``q`` and ``v`` only: ``pinocchio.centerOfMass``,
    ``pinocchio.computeCentroidalMomentum`` (angular part: about the CoM, world axes) and the
    sole-frame placements, compared with the plan interpolated at the motion times
    (:meth:`~wholebody_cwc.CentroidalPlan.at`).

    Attributes:
        robot: Robot name.
        n_samples: Number of motion samples M.
        duration: Motion duration [s].
        com_error_max: Max |r_pin(t) - r_plan(t)| [m].
        com_error_rms: RMS of that error [m].
        momentum_error_rms: RMS over samples of |k_G,pin(t) - k_G,plan(t)| [kg m^2/s].
        momentum_error_max: Max of that error [kg m^2/s].
        plan_momentum_rms: RMS of |k_G,plan(t)| over the samples, for scale [kg m^2/s].
        stance_position_error_max: Max distance of a stance sole frame from its foothold [m]
            (every sample at which the foot is on a foothold, contact intervals closed).
        stance_angle_error_max: Max rotation angle between a stance sole and its foothold [deg].
        joint_limit_violation_max: Max excess of a joint beyond its position limit [rad] (0 if
            none).
        joint_limit_violation_count: Number of (sample, joint) pairs beyond a limit by more than
            :data:`JOINT_LIMIT_TOLERANCE`.
        velocity_limit_ratio_max: Max |v_j| / velocity limit over joints and samples.
        velocity_limit_violation_count: (sample, joint) pairs with that ratio above
            ``1 + VELOCITY_LIMIT_TOLERANCE``.
        swing_clearance_min: Smallest mid-swing clearance [m] (NaN without swings): at the sample
            nearest the middle of each swing, the height of the lowest swing-sole corner above
            the highest point of both the lift-off and the touch-down foothold polygons (world
            z). Positive means the whole sole is above both footholds.
        swing_clearances: That clearance for every swing [m].
        com_error: Per-sample CoM error norm [m] (M,).
        momentum_error: Per-sample angular-momentum error norm [kg m^2/s] (M,).
    """

    robot: str
    n_samples: int
    duration: float
    com_error_max: float
    com_error_rms: float
    momentum_error_rms: float
    momentum_error_max: float
    plan_momentum_rms: float
    stance_position_error_max: float
    stance_angle_error_max: float
    joint_limit_violation_max: float
    joint_limit_violation_count: int
    velocity_limit_ratio_max: float
    velocity_limit_violation_count: int
    swing_clearance_min: float
    swing_clearances: list = field(default_factory=list)
    com_error: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    momentum_error: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def summary(self) -> str:
        """Multi-line text summary (units in every line)."""
        lines = [
            f"whole-body consistency of {self.robot}: {self.n_samples} samples over "
            f"{self.duration:.3f} s (Pinocchio, from q and v)",
            f"  CoM error          max {self.com_error_max * 1e3:.4f} mm, "
            f"RMS {self.com_error_rms * 1e3:.4f} mm",
            f"  k_G error          RMS {self.momentum_error_rms:.4f} kg m^2/s, "
            f"max {self.momentum_error_max:.4f} kg m^2/s (plan k_G RMS "
            f"{self.plan_momentum_rms:.4f} kg m^2/s)",
            f"  stance soles       max {self.stance_position_error_max * 1e3:.4f} mm, "
            f"max {self.stance_angle_error_max:.4f} deg",
            f"  joint limits       max violation {self.joint_limit_violation_max:.2e} rad, "
            f"{self.joint_limit_violation_count} violations",
            f"  velocity limits    max |v|/limit {self.velocity_limit_ratio_max:.3f}, "
            f"{self.velocity_limit_violation_count} violations",
        ]
        if self.swing_clearances:
            lines.append(
                f"  swing clearance    min {self.swing_clearance_min * 1e3:.1f} mm over "
                f"{len(self.swing_clearances)} swings (lowest sole corner above both footholds, "
                "mid-swing)"
            )
        else:
            lines.append("  swing clearance    no swing")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        """Scalar results as a JSON-ready dictionary."""
        return {
            key: (float(value) if isinstance(value, (float, np.floating)) else value)
            for key, value in vars(self).items()
            if not isinstance(value, np.ndarray)
        }



