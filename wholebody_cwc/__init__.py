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
from .footstep_plan import FootstepFileError, footsteps_for_terrain, load_footsteps, save_footsteps
from .humanoid import Humanoid, sole_rectangle_from_collision
from .kinematic_region import (
    FootCoMRegion,
    derived_regions,
    generate_foot_regions,
    load_foot_regions,
    regenerate_regions,
    soundness_check,
)
from .qp_solvers import QpProblem, QpSolution, get_backend
from .robot_description import RobotDescription, load_robot_description, robot_names
from .scenarios import Scenario, get_scenario
from .spatial import GRAVITY, skew, wrench_transform
from .terrain import Terrain, TerrainBox, TerrainSurface
from .trajectory_evaluation import TrajectoryEvaluation, evaluate_plan, evaluate_trajectory
from .walk import WalkResult, run_walk
from .weights import CwcWeights
from .whole_body_motion import ConsistencyReport, WholeBodyMotion
from .whole_body_tracker import SwingParameters, TrackingWeights, track_plan
from .wrench_cone import ContactWrenchCone, WrenchConeCache, cone_generators, facets_from_generators
from .zmp_baseline import plan_zmp
from .zmp_planner import ZmpPlannerWeights, ZmpTrajectory, plan_zmp_trajectory

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_SOLVER",
    "GRAVITY",
    "BoundaryConditions",
    "CentroidalPlan",
    "ComEllipsoid",
    "ComPolytope",
    "ConsistencyReport",
    "ContactPhase",
    "ContactSchedule",
    "ContactSurface",
    "ContactWrenchCone",
    "CwcPlanner",
    "CwcProblem",
    "CwcWeights",
    "FootCoMRegion",
    "Footstep",
    "FootstepFileError",
    "FrameNotFoundError",
    "GaitTiming",
    "GeometryError",
    "Humanoid",
    "InvalidInputError",
    "PlanFileError",
    "PlanningError",
    "QpProblem",
    "QpSolution",
    "RobotDescription",
    "RobotFileError",
    "RobotNotFoundError",
    "Scenario",
    "SolverError",
    "SwingParameters",
    "Terrain",
    "TerrainBox",
    "TerrainSurface",
    "TrackingWeights",
    "TrajectoryEvaluation",
    "WalkResult",
    "WholeBodyCwcError",
    "WholeBodyMotion",
    "WrenchConeCache",
    "ZmpPlannerWeights",
    "ZmpTrajectory",
    "cone_generators",
    "derived_regions",
    "evaluate_plan",
    "evaluate_trajectory",
    "facets_from_generators",
    "footsteps_for_terrain",
    "generate_foot_regions",
    "get_backend",
    "get_scenario",
    "load_foot_regions",
    "load_footsteps",
    "load_robot_description",
    "paper_box_regions",
    "plan_zmp",
    "plan_zmp_trajectory",
    "regenerate_regions",
    "robot_names",
    "run_walk",
    "save_footsteps",
    "skew",
    "sole_rectangle_from_collision",
    "soundness_check",
    "track_plan",
    "wrench_transform",
]
