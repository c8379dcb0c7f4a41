"""The planning space of one car (OMPL's space information): world, car, validity, propagation.

``PlanningSpace(bounds, obstacles, params, *, margin, resolution, n_discs)`` holds the static
world, the car's ``VehicleParams`` and its validity checker (``checker``, a
:class:`planners.validity.DistanceFieldChecker` with the given margin [m], raster resolution [m]
and footprint discs). ``propagate_while_valid`` steers and integrates a batch of states and
stops each member at its first invalid motion (see :func:`planners.steer.extend_batch`);
``check_problem`` tells whether a :class:`planners.problem.PlanningProblem` can be planned at
all (``INVALID_START`` / ``INVALID_GOAL`` / ``INFEASIBLE``) without searching.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams
from planners.distance_field import world_key
from planners.problem import PlanningProblem, as_polygons, check_bounds
from planners.result import Budget, PlannerStatus
from planners.steer import Extensions, extend_batch, stable_substeps
from planners.validity import DistanceFieldChecker


@dataclass(frozen=True, eq=False)
class PlanningSpace:
    """Bounds, obstacles, the car and its conservative validity checker."""

    bounds: tuple[float, float, float, float]  # x_min, y_min, x_max, y_max [m]
    obstacles: tuple[NDArray[np.float64], ...] = ()  # polygons (M_i, 2)
    params: VehicleParams = DEFAULT_PARAMS
    margin: float = 0.3  # guaranteed clearance of the exact footprint [m]
    resolution: float = 0.1  # distance-field cell side [m]
    n_discs: int = 5  # discs covering the footprint
    checker: DistanceFieldChecker = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.params, VehicleParams):
            raise TypeError(f"params must be a VehicleParams, got {type(self.params).__name__}")
        object.__setattr__(self, "bounds", check_bounds(self.bounds))
        object.__setattr__(self, "obstacles", as_polygons(self.obstacles))
        object.__setattr__(
            self,
            "checker",
            DistanceFieldChecker(self, self.params, self.margin, self.resolution, self.n_discs),
        )

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, vehicle_index: int = 0, **checker: float
    ) -> PlanningSpace:
        """The world of ``scenario`` with car ``vehicle_index``'s parameters.

        ``checker`` may set ``margin``, ``resolution`` and ``n_discs``.
        """
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
        params = (
            scenario.vehicles[int(vehicle_index)].params if scenario.n_vehicles else DEFAULT_PARAMS
        )
        return cls(scenario.bounds, tuple(scenario.obstacle_arrays()), params, **checker)

    def with_vehicle(self, params: VehicleParams, **checker: float) -> PlanningSpace:
        """The same world for another car (and optionally other checker settings)."""
        kw = {
            "margin": self.margin,
            "resolution": self.resolution,
            "n_discs": self.n_discs,
            **checker,
        }
        if params == self.params and all(getattr(self, k) == v for k, v in kw.items()):
            return self
        return PlanningSpace(self.bounds, self.obstacles, params, **kw)  # type: ignore[arg-type]

    def world_key(self) -> tuple[object, ...]:
        """Hashable key of the static world (bounds and obstacles)."""
        return world_key(self.bounds, self.obstacles)

    def same_world(self, scenario: Scenario) -> bool:
        """True when ``scenario`` has this space's bounds and obstacles."""
        other = world_key(check_bounds(scenario.bounds), as_polygons(scenario.obstacle_arrays()))
        return other == self.world_key()

    def is_valid(self, poses: ArrayLike, extra: ArrayLike = 0.0) -> NDArray[np.bool_]:
        """(…,) True where the footprint at poses (…, 3+) clears everything by the margin."""
        return self.checker.is_valid(poses, extra)

    def substeps(self, method: str, speed: float, dt: float) -> int:
        """Integrator substeps per planner step ``dt`` [s] at ``speed`` [m/s] (stability rule)."""
        return stable_substeps(method, self.params, speed, dt)

    def propagate_while_valid(
        self,
        states: NDArray[np.float64],
        targets: NDArray[np.float64],
        n_limit: NDArray[np.int64],
        *,
        dt: float = 0.1,
        method: str = "rk4",
        lookahead: float | None = None,
        n_interp: int = 4,
        goal: NDArray[np.float64] | None = None,
        goal_radius: float = 0.0,
        n_sub: int | None = None,
        end_allowed: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None = None,
        deadline: float = math.inf,
    ) -> Extensions:
        """Steer states (R, 6) toward targets (R, 2) for at most ``n_limit`` (R,) steps of ``dt``.

        Each member stops at its first invalid step (footprint or swept motion), at its target,
        in the goal disc (if ``goal`` is given) or after ``n_limit`` steps. ``lookahead``
        defaults to one second of travel; ``n_sub`` to the stability rule at the states' speed;
        ``end_allowed`` (states (m, 6) -> (m,) bool) restricts where the goal disc counts;
        ``deadline`` (``time.perf_counter()`` seconds) stops the propagation early.
        """
        states = np.asarray(states, dtype=np.float64)
        speed = float(np.max(np.abs(states[:, 3]))) if states.size else 1.0
        if n_sub is None:
            n_sub = self.substeps(method, speed, dt)
        look = lookahead if lookahead is not None else max(speed, 1e-3)
        g = np.full(2, np.inf) if goal is None else np.asarray(goal, dtype=np.float64)
        return extend_batch(
            states,
            np.asarray(targets, dtype=np.float64),
            np.asarray(n_limit, dtype=np.int64),
            self.checker,
            self.params,
            dt,
            method,
            look,
            n_interp,
            g,
            goal_radius,
            n_sub,
            end_allowed,
            deadline,
        )

    def check_problem(
        self, problem: PlanningProblem, budget: Budget | None = None, t0: float | None = None
    ) -> tuple[PlannerStatus, str] | None:
        """INVALID_START / INVALID_GOAL / INFEASIBLE without searching (None if plannable).

        Cheap: the start and the goal disc are looked up in the lazily tiled field; the
        connectivity proof (INFEASIBLE) runs only while it costs at most a quarter of what is
        left of ``budget``'s seconds since ``t0`` (always with an iterations-only budget).
        """
        budget = Budget() if budget is None else budget
        t0 = time.perf_counter() if t0 is None else t0
        checker, start = self.checker, problem.start
        if not bool(checker.is_valid(start[None, :3])[0]):
            return (
                PlannerStatus.INVALID_START,
                f"start pose {tuple(np.round(start[:3], 3))} is out of bounds or within the "
                f"planner margin {checker.margin} m of an obstacle or the bounds (the "
                f"scenario validator asks for no margin; lower the margin to plan from it)",
            )
        bad_goal = self._goal_problem(problem, budget, t0)
        if bad_goal is not None:
            return PlannerStatus.INVALID_GOAL, bad_goal
        max_s = budget.max_seconds
        left = math.inf if max_s is None else max_s - (time.perf_counter() - t0)
        if checker.connectivity_cost() <= 0.25 * left and not checker.goal_reachable(
            start[:2], problem.goal, problem.goal_radius
        ):
            return (
                PlannerStatus.INFEASIBLE,
                "the goal disc is not connected to the start in the free space of the "
                "distance field (walled off or too narrow for the car plus margin)",
            )
        return None

    def _goal_problem(self, problem: PlanningProblem, budget: Budget, t0: float) -> str | None:
        gx, gy = (float(v) for v in problem.goal)
        x_min, y_min, x_max, y_max = self.bounds
        if not (x_min <= gx <= x_max and y_min <= gy <= y_max):
            return f"goal ({gx}, {gy}) is outside the bounds {self.bounds}"
        point = shapely.Point(gx, gy)
        for i, poly in enumerate(self.obstacles):
            if shapely.Polygon(poly).covers(point):
                return f"goal ({gx}, {gy}) is inside obstacle {i}"
        max_s = budget.max_seconds
        deadline = math.inf if max_s is None else t0 + max_s
        if not self.checker.goal_has_room(problem.goal, problem.goal_radius, deadline):
            return "no car centre position in the goal disc is clear of obstacles and bounds"
        return None
