"""Necessary condition for solvability: can a disc covering the car reach the goal?

The free space of a disc of radius ``rho`` is the bounds shrunk by ``rho`` minus the obstacles
grown by ``rho`` (exact polygon buffers, shapely). A car can reach its goal only if its start
position lies in a connected component of that set that comes within ``goal_radius`` of the
goal centre; with ``rho`` = the car's circumradius (plus a margin) it is a strong sanity check
that passages are wide enough, though not a proof that the car can turn through them.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Point, box

from dsbp_env.scenarios.scenario import Scenario


def disc_free_space(scenario: Scenario, radius: float) -> shapely.Geometry:
    """Positions where a disc of ``radius`` [m] touches no obstacle and stays in bounds."""
    if radius < 0.0:
        raise ValueError(f"radius must be >= 0 m, got {radius}")
    x0, y0, x1, y1 = scenario.bounds
    inner = (
        box(x0 + radius, y0 + radius, x1 - radius, y1 - radius)
        if (x1 - x0 > 2 * radius and y1 - y0 > 2 * radius)
        else shapely.Polygon()
    )
    if not scenario.obstacles:
        return inner
    grown = shapely.union_all(
        [shapely.Polygon(p).buffer(radius, quad_segs=8) for p in scenario.obstacles]
    )
    return inner.difference(grown)


def disc_reachable(
    scenario: Scenario, margin: float = 0.0, radius: float | None = None
) -> NDArray[np.bool_]:
    """Per vehicle: does its start connect to its goal disc in the disc free space?

    The disc radius is ``radius`` if given, else each car's circumradius, plus ``margin`` [m].
    """
    out = np.zeros(scenario.n_vehicles, dtype=bool)
    cache: dict[float, list[shapely.Geometry]] = {}
    for k, spec in enumerate(scenario.vehicles):
        rho = (spec.params.circumradius if radius is None else radius) + margin
        if rho not in cache:
            free = disc_free_space(scenario, rho)
            cache[rho] = list(getattr(free, "geoms", [free]))
        start = Point(spec.start[0], spec.start[1])
        goal = Point(spec.goal[0], spec.goal[1])
        for part in cache[rho]:
            if part.covers(start):
                out[k] = bool(part.distance(goal) < spec.goal_radius)
                break
    return out
