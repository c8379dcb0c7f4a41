"""One car's planning problem: its start state and goal disc, nothing else (OMPL-style).

The world (bounds, obstacles), the car (``VehicleParams``) and the validity checker live in the
planning space (:class:`planners.space.PlanningSpace`); planner settings live in the planners'
configs. ``from_scenario`` and ``from_poses`` also remember the world they were built from, for
the deprecated planner constructors that take no space (``world_hint``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams
from planners.xobs import rect_overlap

World = tuple[tuple[float, float, float, float], tuple[NDArray[np.float64], ...], VehicleParams]


def as_polygons(obstacles: object) -> tuple[NDArray[np.float64], ...]:
    """Obstacle polygons as read-only (M >= 3, 2) float arrays; bad ones raise naming them."""
    polys = []
    for i, poly in enumerate(obstacles):  # type: ignore[attr-defined]
        arr = np.array(poly, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3:
            raise ValueError(f"obstacle {i} must be an (M>=3, 2) vertex array, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"obstacle {i} has non-finite vertices")
        arr.setflags(write=False)
        polys.append(arr)
    return tuple(polys)


def check_bounds(bounds: object) -> tuple[float, float, float, float]:
    """Finite ``(x_min, y_min, x_max, y_max)`` with positive extent, or a ValueError."""
    b = tuple(float(v) for v in bounds)  # type: ignore[attr-defined]
    if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[2] <= b[0] or b[3] <= b[1]:
        raise ValueError(
            f"bounds must be finite (x_min, y_min, x_max, y_max) with "
            f"x_max > x_min and y_max > y_min, got {bounds!r}"
        )
    return b  # type: ignore[return-value]


@dataclass(frozen=True)
class PlanningProblem:
    """Start state and goal disc of one car.

    ``start`` is the full bicycle state ``(X, Y, theta, v_x, v_y, r)``; its ``v_x`` (> 0) is the
    nominal speed the path planners hold. The goal is reached when the centre of gravity is
    within ``goal_radius`` [m] of ``goal`` (the environment's rule).
    """

    start: NDArray[np.float64]  # (6,) initial state
    goal: NDArray[np.float64]  # (2,) goal centre [m]
    goal_radius: float = 5.0  # [m]
    # (K, 5) rectangles (x, y, theta, half length, half width) [m, rad] the car's footprint
    # must not overlap where it ends (e.g. other cars' parking places); empty: none
    goal_exclusions: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 5)))

    def __post_init__(self) -> None:
        start = np.array(self.start, dtype=np.float64).reshape(-1)
        if start.shape != (6,) or not np.all(np.isfinite(start)):
            raise ValueError(
                f"start must be a finite (6,) state (X, Y, theta, v_x, v_y, r), "
                f"got {np.asarray(self.start).shape}"
            )
        if not start[3] > 0:
            raise ValueError(f"start speed v_x must be finite and > 0 m/s, got {start[3]!r}")
        goal = np.array(self.goal, dtype=np.float64).reshape(-1)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"goal must be a finite (x, y) pair, got {self.goal!r}")
        if not (math.isfinite(self.goal_radius) and self.goal_radius > 0):
            raise ValueError(f"goal_radius must be finite and > 0, got {self.goal_radius!r}")
        excl = np.array(self.goal_exclusions, dtype=np.float64).reshape(-1, 5)
        if not (np.all(np.isfinite(excl)) and np.all(excl[:, 3:] > 0)):
            raise ValueError(
                "goal_exclusions must be finite (x, y, theta, half length, half "
                "width) rows with positive half sizes"
            )
        excl.setflags(write=False)
        object.__setattr__(self, "goal_exclusions", excl)
        start.setflags(write=False)
        goal.setflags(write=False)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "goal_radius", float(self.goal_radius))
        object.__setattr__(self, "_world", None)

    @property
    def speed(self) -> float:
        """The nominal speed ``v_x`` of the start state [m/s]."""
        return float(self.start[3])

    @property
    def world_hint(self) -> World | None:
        """(bounds, obstacles, params) this problem was built from, if any (deprecated use)."""
        return self._world  # type: ignore[attr-defined,no-any-return]

    def _with_world(self, world: World) -> PlanningProblem:
        object.__setattr__(self, "_world", world)
        return self

    @classmethod
    def from_scenario(cls, scenario: Scenario, vehicle_index: int = 0) -> PlanningProblem:
        """The start and goal of car ``vehicle_index`` of ``scenario`` (at its nominal speed)."""
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
        n = scenario.n_vehicles
        if not isinstance(vehicle_index, int | np.integer) or not 0 <= vehicle_index < n:
            raise ValueError(
                f"vehicle_index must be in 0..{n - 1} for scenario "
                f"{scenario.name!r}, got {vehicle_index!r}"
            )
        spec = scenario.vehicles[int(vehicle_index)]
        x, y, th = spec.start
        if not (math.isfinite(spec.speed) and spec.speed > 0):
            raise ValueError(f"speed must be finite and > 0 m/s, got {spec.speed!r}")
        problem = cls(
            np.array([x, y, th, spec.speed, 0.0, 0.0]),
            np.asarray(spec.goal),
            float(spec.goal_radius),
        )
        world = (
            check_bounds(scenario.bounds),
            as_polygons(scenario.obstacle_arrays()),
            spec.params,
        )
        return problem._with_world(world)

    @classmethod
    def from_poses(
        cls,
        start: ArrayLike,
        goal: ArrayLike,
        bounds: tuple[float, float, float, float] | None = None,
        obstacles: object = (),
        *,
        goal_radius: float = 5.0,
        speed: float = 10.0,
        params: VehicleParams = DEFAULT_PARAMS,
    ) -> PlanningProblem:
        """From a start pose ``(x, y, theta)`` at ``speed`` [m/s] (no lateral velocity or yaw).

        ``bounds``, ``obstacles`` and ``params`` are only remembered as the world hint.
        """
        pose = np.asarray(start, dtype=np.float64).reshape(-1)
        if pose.shape != (3,):
            raise ValueError(f"start pose must be (x, y, theta), got shape {pose.shape}")
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be finite and > 0 m/s, got {speed!r}")
        problem = cls(np.array([*pose, speed, 0.0, 0.0]), np.asarray(goal), goal_radius)
        if bounds is not None:
            if not isinstance(params, VehicleParams):
                raise TypeError(f"params must be a VehicleParams, got {type(params).__name__}")
            problem._with_world((check_bounds(bounds), as_polygons(obstacles), params))
        return problem

    def at_speed(self, speed: float) -> PlanningProblem:
        """The same problem at another nominal speed [m/s] (the world hint is kept)."""
        start = self.start.copy()
        start[3] = speed
        return self._keep_world(replace(self, start=start))

    def excluding(self, rectangles: NDArray[np.float64]) -> PlanningProblem:
        """The same problem with ``goal_exclusions`` (K, 5) (the world hint is kept)."""
        return self._keep_world(replace(self, goal_exclusions=rectangles))

    def _keep_world(self, out: PlanningProblem) -> PlanningProblem:
        return out._with_world(self._world) if self._world is not None else out  # type: ignore

    def end_allowed(
        self, poses: NDArray[np.float64], length: float, width: float
    ) -> NDArray[np.bool_]:
        """(R,) whether a ``length`` x ``width`` car at poses (R, 3+) avoids every exclusion."""
        poses = np.asarray(poses, dtype=np.float64)
        ok = np.ones(poses.shape[0], dtype=bool)
        half = np.array([0.5 * length, 0.5 * width])
        for ex in self.goal_exclusions:
            r = poses.shape[0]
            ok &= ~rect_overlap(
                poses[:, :2],
                poses[:, 2],
                np.tile(half, (r, 1)),
                np.tile(ex[:2], (r, 1)),
                np.full(r, ex[2]),
                np.tile(ex[3:], (r, 1)),
            )
        return ok
