"""One vehicle's planning problem: start state, goal disc and the static world (OMPL-style).

The problem holds no planner settings and no collision checker: validity checking lives in
``planners.validity`` and the algorithms in ``planners.rrt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams


def _as_polygons(obstacles: object) -> tuple[NDArray[np.float64], ...]:
    polys = []
    for i, poly in enumerate(obstacles):  # type: ignore[attr-defined]
        arr = np.asarray(poly, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3:
            raise ValueError(f"obstacle {i} must be an (M>=3, 2) vertex array, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"obstacle {i} has non-finite vertices")
        arr.setflags(write=False)
        polys.append(arr)
    return tuple(polys)


@dataclass(frozen=True)
class PlanningProblem:
    """Start state, goal disc, speed, vehicle parameters, bounds and static obstacles.

    ``start`` is the full bicycle state ``(X, Y, theta, v_x, v_y, r)`` with ``v_x`` equal to the
    nominal ``speed`` (the planners hold ``v_x`` constant). The goal is reached when the centre
    of gravity is within ``goal_radius`` of ``goal`` (the environment's rule).
    """

    start: NDArray[np.float64]  # (6,) initial state
    goal: NDArray[np.float64]  # (2,) goal centre [m]
    goal_radius: float  # [m]
    speed: float  # constant longitudinal speed v_x [m/s]
    bounds: tuple[float, float, float, float]  # x_min, y_min, x_max, y_max [m]
    obstacles: tuple[NDArray[np.float64], ...] = ()  # polygons (M_i, 2)
    params: VehicleParams = field(default=DEFAULT_PARAMS)
    name: str = ""  # scenario name (for caching and reports)
    vehicle_index: int = 0

    def __post_init__(self) -> None:
        start = np.array(self.start, dtype=np.float64).reshape(-1)
        if start.shape != (6,) or not np.all(np.isfinite(start)):
            raise ValueError(f"start must be a finite (6,) state (X, Y, theta, v_x, v_y, r), "
                             f"got {np.asarray(self.start).shape}")
        goal = np.array(self.goal, dtype=np.float64).reshape(-1)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"goal must be a finite (x, y) pair, got {self.goal!r}")
        b = tuple(float(v) for v in self.bounds)
        if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[2] <= b[0] or b[3] <= b[1]:
            raise ValueError(f"bounds must be finite (x_min, y_min, x_max, y_max) with "
                             f"x_max > x_min and y_max > y_min, got {self.bounds!r}")
        if not (math.isfinite(self.goal_radius) and self.goal_radius > 0):
            raise ValueError(f"goal_radius must be finite and > 0, got {self.goal_radius!r}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"speed must be finite and > 0 m/s, got {self.speed!r}")
        if not isinstance(self.params, VehicleParams):
            raise TypeError(f"params must be a VehicleParams, got {type(self.params).__name__}")
        start[3] = float(self.speed)
        start.setflags(write=False)
        goal.setflags(write=False)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "bounds", b)
        object.__setattr__(self, "obstacles", _as_polygons(self.obstacles))

    @classmethod
    def from_scenario(cls, scenario: Scenario, vehicle_index: int = 0) -> PlanningProblem:
        """The problem of car ``vehicle_index`` of ``scenario`` (other cars are ignored)."""
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
        n = scenario.n_vehicles
        if not isinstance(vehicle_index, int | np.integer) or not 0 <= vehicle_index < n:
            raise ValueError(f"vehicle_index must be in 0..{n - 1} for scenario "
                             f"{scenario.name!r}, got {vehicle_index!r}")
        spec = scenario.vehicles[int(vehicle_index)]
        x, y, th = spec.start
        return cls(
            start=np.array([x, y, th, spec.speed, 0.0, 0.0]),
            goal=np.asarray(spec.goal, dtype=np.float64),
            goal_radius=float(spec.goal_radius),
            speed=float(spec.speed),
            bounds=scenario.bounds,
            obstacles=tuple(scenario.obstacle_arrays()),
            params=spec.params,
            name=scenario.name,
            vehicle_index=int(vehicle_index),
        )

    @classmethod
    def from_poses(
        cls,
        start: ArrayLike,
        goal: ArrayLike,
        bounds: tuple[float, float, float, float],
        obstacles: object = (),
        *,
        goal_radius: float = 5.0,
        speed: float = 10.0,
        params: VehicleParams = DEFAULT_PARAMS,
        name: str = "",
    ) -> PlanningProblem:
        """Build from a start pose ``(x, y, theta)`` (zero lateral velocity and yaw rate)."""
        pose = np.asarray(start, dtype=np.float64).reshape(-1)
        if pose.shape != (3,):
            raise ValueError(f"start pose must be (x, y, theta), got shape {pose.shape}")
        return cls(np.array([*pose, speed, 0.0, 0.0]), np.asarray(goal), goal_radius, speed,
                   bounds, obstacles, params, name)

    def world_key(self) -> tuple[object, ...]:
        """Hashable key of the static world (bounds and obstacles) for caching fields."""
        return (self.bounds, tuple(p.tobytes() for p in self.obstacles),
                tuple(p.shape[0] for p in self.obstacles))
