"""Exact inter-vehicle footprint distances of timed trajectories over dense time samples."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from numpy.typing import NDArray

from dsbp_env.geometry import footprint_corners
from planners.timed_trajectory import TimedTrajectory


def pairwise_distances(
    trajectories: Sequence[TimedTrajectory], dt: float = 0.02
) -> tuple[NDArray[np.float64], list[tuple[int, int]], NDArray[np.float64]]:
    """Times (T,), pairs (P) and exact footprint distances (T, P) [m]; NaN if a car has left.

    Times run from 0 to the last ``t_end`` every ``dt`` [s]; distance 0 means overlap.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be finite and > 0, got {dt}")
    trajs = list(trajectories)
    t_end = max((tr.t_end for tr in trajs), default=0.0)
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    polys = [
        shapely.polygons(footprint_corners(tr.pose_at(t), tr.length, tr.width)) for tr in trajs
    ]
    present = [tr.is_present(t) for tr in trajs]
    pairs = [(i, j) for i in range(len(trajs)) for j in range(i + 1, len(trajs))]
    dist = np.full((t.size, len(pairs)), np.nan)
    for p, (i, j) in enumerate(pairs):
        both = present[i] & present[j]
        if np.any(both):
            dist[both, p] = shapely.distance(polys[i][both], polys[j][both])
    return t, pairs, dist


def min_separation(trajectories: Sequence[TimedTrajectory], dt: float = 0.02) -> float:
    """Least exact footprint distance over all pairs of present cars [m] (inf if never two)."""
    _, _, dist = pairwise_distances(trajectories, dt)
    if dist.size == 0 or np.all(np.isnan(dist)):
        return math.inf
    return float(np.nanmin(dist))
