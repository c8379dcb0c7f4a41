"""planners: kinodynamic RRT, IRRT, velocity tuning (VT) and DSBP."""

from planners.dp_timing import DPResult, earliest_arrival
from planners.dsbp import DSBPConfig, DSBPPlanner, DSBPResult, VehicleFailure, VehiclePlan
from planners.path_time_space import PathTimeSpace, TimingProblem
from planners.problem import PlanningProblem
from planners.result import Budget, PlannerResult, PlannerStatus, PlanResult, PlanStats, Tree
from planners.rrt import IRRTConfig, IRRTPlanner, RRTPlanner
from planners.space import PlanningSpace
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory
from planners.validity import DistanceFieldChecker
from planners.vt import VTConfig, VTPlanner, VTResult
from planners.xobs import XObsGrid, compute_xobs

__all__ = [
    "Budget",
    "DPResult",
    "DSBPConfig",
    "DSBPPlanner",
    "DSBPResult",
    "DistanceFieldChecker",
    "IRRTConfig",
    "IRRTPlanner",
    "PathTimeSpace",
    "PlanResult",
    "PlanStats",
    "PlannerResult",
    "PlannerStatus",
    "PlanningProblem",
    "PlanningSpace",
    "RRTPlanner",
    "TimedTrajectory",
    "TimingProblem",
    "Trajectory",
    "Tree",
    "VTConfig",
    "VTPlanner",
    "VTResult",
    "VehicleFailure",
    "VehiclePlan",
    "XObsGrid",
    "compute_xobs",
    "earliest_arrival",
]
