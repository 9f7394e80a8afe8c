"""wholebody_cwc: robust humanoid walking on uneven terrain by convex optimization.

Implements Dai & Tedrake, "Planning robust walking motion on uneven terrain via convex
optimization" (Humanoids 2016). Data flow: robot → contacts & schedule → wrench cones → planner →
plan → whole-body motion → visualization.
"""

from .contact_surface import ContactSurface
from .exceptions import (
    FrameNotFoundError,
    GeometryError,
    InvalidInputError,
    PlanFileError,
    PlanningError,
    RobotFileError,
    RobotNotFoundError,
    SolverError,
    WholeBodyCwcError,
)
from .humanoid import Humanoid, sole_rectangle_from_collision
from .robot_description import RobotDescription, load_robot_description, robot_names
from .spatial import GRAVITY, skew, wrench_transform
from .wrench_cone import ContactWrenchCone, WrenchConeCache, cone_generators, facets_from_generators

__version__ = "0.1.0"

__all__ = [
    "GRAVITY",
    "ContactSurface",
    "ContactWrenchCone",
    "FrameNotFoundError",
    "GeometryError",
    "Humanoid",
    "InvalidInputError",
    "PlanFileError",
    "PlanningError",
    "RobotDescription",
    "RobotFileError",
    "RobotNotFoundError",
    "SolverError",
    "WholeBodyCwcError",
    "WrenchConeCache",
    "cone_generators",
    "facets_from_generators",
    "load_robot_description",
    "robot_names",
    "skew",
    "sole_rectangle_from_collision",
    "wrench_transform",
]
