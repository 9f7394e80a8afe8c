"""Whole-body motion: PlaCo tracking of a centroidal plan and its Pinocchio consistency report."""

from .consistency import ConsistencyReport
from .foot_schedule import FootSchedule, foot_schedule
from .motion import WholeBodyMotion
from .tracker import SwingParameters, TrackingWeights, track_plan

__all__ = [
    "ConsistencyReport",
    "FootSchedule",
    "SwingParameters",
    "TrackingWeights",
    "WholeBodyMotion",
    "foot_schedule",
    "track_plan",
]
