"""planners: kinodynamic RRT, IRRT, velocity tuning (VT) and DSBP."""

from planners.problem import PlanningProblem
from planners.result import Budget, PlannerStatus, PlanResult, PlanStats, Tree
from planners.rrt import IRRTConfig, IRRTPlanner, RRTPlanner
from planners.trajectory import Trajectory
from planners.validity import DistanceFieldChecker

__all__ = [
    "Budget",
    "DistanceFieldChecker",
    "IRRTConfig",
    "IRRTPlanner",
    "PlanResult",
    "PlanStats",
    "PlannerStatus",
    "PlanningProblem",
    "RRTPlanner",
    "Trajectory",
    "Tree",
]
