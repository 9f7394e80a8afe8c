"""wholebody_cwc: robust humanoid walking on uneven terrain by convex optimization.

Implements Dai & Tedrake, "Planning robust walking motion on uneven terrain via convex
optimization" (Humanoids 2016). The subpackages are the pipeline, in the order data flows (a
lower layer never imports a higher one; ``tests/test_layering.py`` checks it):

``geometry`` → ``robot`` → ``contact`` (surfaces, wrench cones, schedule, terrain, footsteps) →
``regions`` (CoM regions) → ``solvers`` (QP backends) → ``planning`` (CWC problem and planner,
plan, ZMP baseline, evaluation, scenarios) → ``wholebody`` (tracking, motion) → ``viz`` (Meshcat,
figures) → the application: :mod:`~wholebody_cwc.walk`, :mod:`~wholebody_cwc.experiments`,
:mod:`~wholebody_cwc.benchmark`, :mod:`~wholebody_cwc.cli`.
"""

import sys as _sys


def _interrupted_while_importing(kind, value, traceback):  # pragma: no cover - needs a Ctrl-C
    """Ctrl-C during this (slow) import: ``interrupted``, exit 130, no traceback (CLI contract)."""
    if issubclass(kind, KeyboardInterrupt):
        import os

        print("interrupted", file=_sys.stderr, flush=True)
        os._exit(130)
    _previous_hook(kind, value, traceback)


# only while the package itself is being imported; restored at the end of this file
_previous_hook = _sys.excepthook
_sys.excepthook = _interrupted_while_importing

from .contact import (  # noqa: E402
    ContactPhase,
    ContactSchedule,
    ContactSurface,
    ContactWrenchCone,
    Footstep,
    FootstepFileError,
    GaitTiming,
    Terrain,
    TerrainBox,
    TerrainSurface,
    WrenchConeCache,
    cone_generators,
    facets_from_generators,
    footsteps_for_terrain,
    load_footsteps,
    save_footsteps,
)
from .exceptions import (  # noqa: E402
    FrameNotFoundError,
    GeometryError,
    InvalidInputError,
    MotionFileError,
    OutputPathError,
    PlanFileError,
    PlanningError,
    RobotFileError,
    RobotNotFoundError,
    SimulationError,
    SolverError,
    WholeBodyCwcError,
)
from .geometry import GRAVITY, skew, wrench_transform  # noqa: E402
from .planning import (  # noqa: E402
    DEFAULT_SOLVER,
    BoundaryConditions,
    CentroidalPlan,
    CwcPlanner,
    CwcProblem,
    CwcWeights,
    Scenario,
    TrajectoryEvaluation,
    ZmpPlannerWeights,
    ZmpTrajectory,
    evaluate_plan,
    evaluate_trajectory,
    get_scenario,
    plan_zmp,
    plan_zmp_trajectory,
)
from .regions import (  # noqa: E402
    ComEllipsoid,
    ComPolytope,
    FootCoMRegion,
    derived_regions,
    generate_foot_regions,
    load_foot_regions,
    paper_box_regions,
    regenerate_regions,
    soundness_check,
)
from .robot import (  # noqa: E402
    Humanoid,
    RobotDescription,
    load_robot_description,
    robot_names,
    sole_rectangle_from_collision,
)
from .solvers import QpProblem, QpSolution, get_backend  # noqa: E402
from .walk import WalkResult, run_walk  # noqa: E402
from .wholebody import (  # noqa: E402
    ConsistencyReport,
    MotionDynamics,
    SelfCollisionChecker,
    SelfCollisionReport,
    SwingParameters,
    TrackingWeights,
    WholeBodyMotion,
    momentum_consistent_plan,
    natural_momentum,
    track_plan,
)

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
    "MotionFileError",
    "OutputPathError",
    "MotionDynamics",
    "PlanFileError",
    "PlanningError",
    "QpProblem",
    "QpSolution",
    "RobotDescription",
    "RobotFileError",
    "RobotNotFoundError",
    "Scenario",
    "SelfCollisionChecker",
    "SelfCollisionReport",
    "SimulationError",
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
    "momentum_consistent_plan",
    "natural_momentum",
    "track_plan",
    "wrench_transform",
]

if _sys.excepthook is _interrupted_while_importing:
    _sys.excepthook = _previous_hook
