"""Synthetic paths and exact-geometry checks shared by the VT, X_obs and DSBP tests."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from numpy.typing import NDArray

from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory


def straight_path(
    p0: tuple[float, float], heading: float, length: float, v: float = 10.0, dt: float = 0.05
) -> Trajectory:
    """A straight constant-speed Trajectory of ``length`` [m] from ``p0`` along ``heading``."""
    n = round(length / (v * dt))
    t = np.arange(n + 1) * dt
    st = np.zeros((n + 1, 6))
    st[:, 0] = p0[0] + np.cos(heading) * v * t
    st[:, 1] = p0[1] + np.sin(heading) * v * t
    st[:, 2] = heading
    st[:, 3] = v
    return Trajectory(t, st, np.zeros(n + 1))


def arc_path(
    center: tuple[float, float],
    radius: float,
    a0: float,
    a1: float,
    v: float = 10.0,
    dt: float = 0.05,
) -> Trajectory:
    """A circular-arc Trajectory (counter-clockwise from angle a0 to a1 [rad])."""
    n = max(2, round(radius * (a1 - a0) / (v * dt)))
    ang = np.linspace(a0, a1, n + 1)
    st = np.zeros((n + 1, 6))
    st[:, 0] = center[0] + radius * np.cos(ang)
    st[:, 1] = center[1] + radius * np.sin(ang)
    st[:, 2] = ang + np.pi / 2
    st[:, 3] = v
    return Trajectory(np.arange(n + 1) * dt, st, np.zeros(n + 1))


def rect_polygons(poses: NDArray[np.float64], length: float, width: float) -> NDArray:
    """Shapely polygons (N,) of oriented rectangles at poses (N, 3)."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    hl, hw = 0.5 * length, 0.5 * width
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    x = poses[:, None, 0] + c[:, None] * local[:, 0] - s[:, None] * local[:, 1]
    y = poses[:, None, 1] + s[:, None] * local[:, 0] + c[:, None] * local[:, 1]
    return shapely.polygons(np.stack([x, y], axis=-1))


def min_pair_distance(trajs: Sequence[TimedTrajectory], dt: float = 0.02) -> float:
    """Least exact footprint distance over all present pairs at times 0, dt, 2 dt, … [m]."""
    t_end = max(tr.t_end for tr in trajs)
    t = np.arange(0.0, t_end + dt, dt)
    best = np.inf
    polys = [rect_polygons(tr.pose_at(t), tr.length, tr.width) for tr in trajs]
    for i in range(len(trajs)):
        for j in range(i + 1, len(trajs)):
            both = trajs[i].is_present(t) & trajs[j].is_present(t)
            if np.any(both):
                d = shapely.distance(polys[i][both], polys[j][both])
                best = min(best, float(np.min(d)))
    return best
