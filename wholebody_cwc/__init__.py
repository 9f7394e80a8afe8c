"""wholebody_cwc: robust humanoid walking on uneven terrain by convex optimization.

Implements Dai & Tedrake, "Planning robust walking motion on uneven terrain via convex
optimization" (Humanoids 2016). Data flow: robot → contacts & schedule → wrench cones → planner →
plan → whole-body motion → visualization.
"""

from .centroidal_plan import CentroidalPlan
from .com_region import ComEllipsoid, ComPolytope, paper_box_regions
from .contact_schedule import ContactPhase, ContactSchedule, Footstep, GaitTiming
from .contact_surface import ContactSurface
from .cwc_planner import DEFAULT_SOLVER, CwcPlanner
from .cwc_problem import BoundaryConditions, CwcProblem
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
from .qp_solvers import QpProblem, QpSolution, get_backend
from .robot_description import RobotDescription, load_robot_description, robot_names
from .scenarios import Scenario, get_scenario
from .spatial import GRAVITY, skew, wrench_transform
from .weights import CwcWeights
from .wrench_cone import ContactWrenchCone, WrenchConeCache, cone_generators, facets_from_generators

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_SOLVER",
    "GRAVITY",
    "BoundaryConditions",
    "CentroidalPlan",
    "ComEllipsoid",
    "ComPolytope",
    "ContactPhase",
    "ContactSchedule",
    "CwcPlanner",
    "CwcProblem",
    "CwcWeights",
    "Footstep",
    "GaitTiming",
    "QpProblem",
    "QpSolution",
    "Scenario",
    "get_backend",
    "get_scenario",
    "paper_box_regions",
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
