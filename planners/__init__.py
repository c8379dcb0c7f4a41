"""planners: kinodynamic RRT, IRRT, velocity tuning (VT) and DSBP."""

from planners.result import Budget, PlannerStatus, PlanResult, PlanStats, Tree
from planners.trajectory import Trajectory

__all__ = [
    "Budget",
    "PlanResult",
    "PlanStats",
    "PlannerStatus",
    "Trajectory",
    "Tree",
]
