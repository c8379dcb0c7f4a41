"""Small worlds and exact-geometry helpers shared by the planner tests (not a test module)."""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray

from dsbp_env.vehicle.params import VehicleParams
from planners.problem import PlanningProblem
from planners.space import PlanningSpace

BOUNDS = (0.0, 0.0, 60.0, 40.0)
OBSTACLES = (
    ((18.0, 0.0), (22.0, 0.0), (22.0, 26.0), (18.0, 26.0)),  # wall from the bottom
    ((36.0, 14.0), (40.0, 14.0), (40.0, 40.0), (36.0, 40.0)),  # wall from the top
    ((46.0, 4.0), (52.0, 4.0), (52.0, 6.0), (48.0, 6.0), (48.0, 10.0), (46.0, 10.0)),  # an L
    ((28.0, 5.0), (28.15, 5.0), (28.15, 9.0), (28.0, 9.0)),  # a thin post (0.15 m wide)
)


def slalom_problem(**kw: object) -> PlanningProblem:
    """A 60 m x 40 m slalom: start bottom-left, goal bottom-right."""
    args = {"goal_radius": 3.0, "speed": 8.0, **kw}
    return PlanningProblem.from_poses((5.0, 5.0, 0.0), (55.0, 30.0), BOUNDS, OBSTACLES, **args)


def footprints(poses: NDArray[np.float64], params: VehicleParams) -> NDArray[np.object_]:
    """Exact shapely rectangles of poses (N, 3)."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    hl, hw = params.length / 2, params.width / 2
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    x = poses[:, None, 0] + c[:, None] * local[:, 0] - s[:, None] * local[:, 1]
    y = poses[:, None, 1] + s[:, None] * local[:, 0] + c[:, None] * local[:, 1]
    return shapely.polygons(np.stack([x, y], axis=-1))


def exact_clearance(
    poses: NDArray[np.float64],
    params: VehicleParams,
    bounds: tuple[float, ...],
    obstacles: tuple,
) -> NDArray[np.float64]:
    """Exact distance [m] of each footprint to the obstacles and the outside (< 0: touching)."""
    rects = footprints(poses, params)
    box = shapely.box(*bounds)
    outside = shapely.difference(
        shapely.box(bounds[0] - 50, bounds[1] - 50, bounds[2] + 50, bounds[3] + 50), box
    )
    world = shapely.union_all([outside, *[shapely.Polygon(p) for p in obstacles]])
    dist = shapely.distance(rects, world)
    hit = shapely.intersects(rects, world)
    return np.where(hit, -1.0, dist)


def space_for(problem: PlanningProblem, **checker: float) -> PlanningSpace:
    """The planning space of the world a test problem was built in."""
    assert problem.world_hint is not None
    bounds, obstacles, params = problem.world_hint
    return PlanningSpace(bounds, obstacles, params, **checker)
