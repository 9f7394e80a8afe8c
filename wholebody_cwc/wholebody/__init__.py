"""Whole-body motion: PlaCo tracking of a plan, and its Pinocchio judges.

Consistency with the plan, dynamics and the motion's own CWC margin, self-collision.
"""

from .collision import SelfCollisionChecker, SelfCollisionReport
from .consistency import ConsistencyReport
from .dynamics import MotionDynamics
from .foot_schedule import FootSchedule, foot_schedule
from .motion import WholeBodyMotion
from .natural_momentum import momentum_consistent_plan, natural_momentum
from .tracker import SwingParameters, TrackingWeights, track_plan

__all__ = [
    "ConsistencyReport",
    "FootSchedule",
    "MotionDynamics",
    "SelfCollisionChecker",
    "SelfCollisionReport",
    "SwingParameters",
    "TrackingWeights",
    "WholeBodyMotion",
    "foot_schedule",
    "momentum_consistent_plan",
    "natural_momentum",
    "track_plan",
]
