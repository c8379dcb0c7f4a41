"""Every built-in is drivable by a car: a grid path, followed by pure pursuit on the dynamic
bicycle model (RK4) at the car's nominal speed, reaches each goal without touching anything.

This is a solvability check that is independent of the planners: each car alone (other cars
ignored), A* on a 0.5 m grid kept >= 3 m from obstacles and bounds, then a pure-pursuit
controller with the actual steer limit, footprint checked with exact shapely geometry.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from scipy import ndimage

from dsbp_env.render.renderer import car_corners
from dsbp_env.scenarios.builtin import BUILTIN_SCENARIOS
from dsbp_env.scenarios.io import builtin_scenario
from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.dynamics import bicycle_dynamics

RES = 0.5  # grid resolution [m]
CLEARANCE = 3.0  # least distance of the grid path from obstacles and bounds [m]


def grid_path(s: Scenario, k: int) -> NDArray[np.float64] | None:
    """A* from the start to the goal centre on the free grid, smoothed (M, 2)."""
    x0, y0, x1, y1 = s.bounds
    xs, ys = np.arange(x0 + RES / 2, x1, RES), np.arange(y0 + RES / 2, y1, RES)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    occupied = np.zeros(gx.shape, dtype=bool)
    for poly in s.obstacles:
        occupied |= shapely.contains_xy(shapely.Polygon(poly), gx, gy)
    dist = ndimage.distance_transform_edt(~occupied) * RES
    dist = np.minimum(dist, np.minimum.reduce([gx - x0, x1 - gx, gy - y0, y1 - gy]))
    free = dist > CLEARANCE
    cost = 1.0 + 8.0 / np.maximum(dist, 0.1)  # prefer the middle of passages
    v = s.vehicles[k]
    start = (int((v.start[0] - x0) / RES), int((v.start[1] - y0) / RES))
    goal = np.array(v.goal)
    best = {start: 0.0}
    prev: dict[tuple[int, int], tuple[int, int]] = {}
    queue = [(0.0, start)]
    end = None
    moves = [
        (dx, dy, math.hypot(dx, dy) * RES) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy
    ]
    while queue:
        c, u = heapq.heappop(queue)
        if c > best[u]:
            continue
        if math.hypot(xs[u[0]] - goal[0], ys[u[1]] - goal[1]) < 0.5 * v.goal_radius:
            end = u
            break
        for dx, dy, step in moves:
            w = (u[0] + dx, u[1] + dy)
            if 0 <= w[0] < len(xs) and 0 <= w[1] < len(ys) and free[w]:
                nc = c + step * cost[w]
                if nc < best.get(w, math.inf):
                    best[w], prev[w] = nc, u
                    heapq.heappush(queue, (nc, w))
    if end is None:
        return None
    cells = [end]
    while cells[-1] in prev:
        cells.append(prev[cells[-1]])
    path = np.array([[xs[a], ys[b]] for a, b in reversed(cells)])
    for _ in range(50):
        path[1:-1] = 0.5 * path[1:-1] + 0.25 * (path[:-2] + path[2:])
    return path


def pure_pursuit(
    s: Scenario, k: int, path: NDArray[np.float64], dt: float = 0.05, lookahead: float = 7.0
) -> tuple[bool, NDArray[np.float64]]:
    """Drive the path; returns (goal reached, poses (T, 3))."""
    v = s.vehicles[k]
    p = v.params
    state = np.array([[v.start[0], v.start[1], v.start[2], v.speed, 0.0, 0.0]])
    poses, idx = [state[0, :3].copy()], 0
    for _ in range(int(60.0 / dt)):
        pos = state[0, :2]
        idx += int(np.argmin(np.linalg.norm(path[idx : idx + 200] - pos, axis=1)))
        j = idx
        while j < len(path) - 1 and np.linalg.norm(path[j] - pos) < lookahead:
            j += 1
        alpha = math.atan2(path[j, 1] - pos[1], path[j, 0] - pos[0]) - state[0, 2]
        alpha = (alpha + math.pi) % (2 * math.pi) - math.pi
        steer = np.array(
            [
                np.clip(
                    math.atan2(2 * p.wheelbase * math.sin(alpha), lookahead),
                    -p.max_steer,
                    p.max_steer,
                )
            ]
        )

        def f(x: NDArray[np.float64], steer: NDArray[np.float64] = steer) -> NDArray[np.float64]:
            return bicycle_dynamics(x, steer, p)

        k1 = f(state)
        k2 = f(state + 0.5 * dt * k1)
        k3 = f(state + 0.5 * dt * k2)
        k4 = f(state + dt * k3)
        state = state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        poses.append(state[0, :3].copy())
        if np.linalg.norm(state[0, :2] - np.array(v.goal)) < v.goal_radius:
            return True, np.array(poses)
    return False, np.array(poses)


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_each_car_can_drive_to_its_goal(name: str) -> None:
    s = builtin_scenario(name)
    x0, y0, x1, y1 = s.bounds
    obstacles = shapely.union_all([shapely.Polygon(p) for p in s.obstacles])
    inside = shapely.box(x0, y0, x1, y1)
    for k, v in enumerate(s.vehicles):
        path = grid_path(s, k)
        assert path is not None, f"{name} car {k}: no grid path with {CLEARANCE} m clearance"
        reached, poses = pure_pursuit(s, k, path)
        assert reached, f"{name} car {k}: pure pursuit did not reach the goal"
        n = len(poses)
        corners = car_corners(poses, np.full(n, v.params.length), np.full(n, v.params.width))
        feet = shapely.polygons(corners)
        assert not shapely.intersects(feet, obstacles).any(), f"{name} car {k} hit an obstacle"
        assert shapely.covers(inside, feet).all(), f"{name} car {k} left the bounds"
        assert shapely.distance(feet, obstacles).min() > 1.0 or obstacles.is_empty
