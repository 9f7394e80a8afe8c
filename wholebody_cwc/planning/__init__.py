"""Planning: the CWC problem and planner (eqs. 9-23), the plan, the ZMP baseline, evaluation."""

from .evaluation import TrajectoryEvaluation, evaluate_plan, evaluate_trajectory
from .plan import CentroidalPlan
from .planner import DEFAULT_SOLVER, CwcPlanner
from .problem import BoundaryConditions, CwcProblem
from .scenarios import Scenario, get_scenario
from .weights import CwcWeights
from .zmp import ZmpPlannerWeights, ZmpTrajectory, plan_zmp_trajectory
from .zmp_baseline import plan_zmp

__all__ = [
    "DEFAULT_SOLVER",
    "BoundaryConditions",
    "CentroidalPlan",
    "CwcPlanner",
    "CwcProblem",
    "CwcWeights",
    "Scenario",
    "TrajectoryEvaluation",
    "ZmpPlannerWeights",
    "ZmpTrajectory",
    "evaluate_plan",
    "evaluate_trajectory",
    "get_scenario",
    "plan_zmp",
    "plan_zmp_trajectory",
]
