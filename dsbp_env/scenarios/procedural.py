"""Seeded procedural scenarios for RL training diversity and vehicle-scaling studies.

``procedural_scenario(n_vehicles, n_obstacles, seed)`` draws everything from one
``np.random.default_rng(seed)``, so the same arguments give the identical scenario.

Construction:

1. **Cars on a ring.** Starts are spread evenly (random rotation, small jitter; two cars a
   quarter turn apart) on an ellipse ``edge_margin`` inside the bounds. Each car's goal lies
   near the opposite side of the ring (near the antipode, between two other cars' starts), and
   the car starts facing its goal. Every straight route therefore passes near the centre, and
   since all starts are about equally far from it and speeds are similar (``speed_range``),
   cars reach the centre at about the same time: routes conflict and timing matters. Goals are
   kept ``2 * goal_radius`` apart and ``goal_radius + 3`` m from every start footprint;
   start footprints are at least 2 m apart.
2. **Obstacles.** Random polygons, half convex (hull of points on a jittered circle), half
   non-convex (star-shaped: alternating inner and outer radii), of radius ``obstacle_radius``,
   randomly rotated. A candidate is rejected unless it stays ``min_gap`` away from the bounds
   and from every other obstacle, clears a disc of ``start_clearance`` around each start and of
   ``goal_radius + 3`` m around each goal, and leaves every car's goal reachable by a disc of
   the car's circumradius + 0.5 m (see :mod:`dsbp_env.scenarios.reachability`). Retries draw
   ever smaller polygons (down to a quarter of the size), so that dense maps still fill up.
3. The result passes :func:`~dsbp_env.scenarios.validation.validate_scenario`.

If the rejection sampling fails (too many cars or obstacles for ``size``), a ``ValueError``
says which part could not be placed.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Point, box

from dsbp_env.scenarios.reachability import disc_reachable
from dsbp_env.scenarios.scenario import Polygon, Scenario, VehicleSpec
from dsbp_env.scenarios.validation import validate_scenario
from dsbp_env.vehicle.params import DEFAULT_PARAMS

_MAX_TRIES_CARS = 200
_MAX_TRIES_OBSTACLE = 500


def _random_polygon(rng: np.random.Generator, centre: np.ndarray, radius: float) -> Polygon:
    """A convex or star-shaped (non-convex) polygon around ``centre`` of size ``radius``."""
    n = int(rng.integers(5, 10))
    # Evenly spread, jittered angles keep the vertices apart (no slivers).
    angles = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False) + rng.uniform(
        -0.3, 0.3, n
    ) * (math.pi / n) + rng.uniform(0.0, 2.0 * math.pi)
    if rng.random() < 0.5:
        radii = radius * rng.uniform(0.75, 1.0, n)
        pts = np.stack([np.cos(angles) * radii, np.sin(angles) * radii], axis=1) + centre
        hull = shapely.Polygon(pts).convex_hull
        coords = np.asarray(hull.exterior.coords)[:-1]
    else:
        radii = radius * np.where(np.arange(n) % 2 == 0, rng.uniform(0.8, 1.0, n),
                                  rng.uniform(0.35, 0.6, n))
        coords = np.stack([np.cos(angles) * radii, np.sin(angles) * radii], axis=1) + centre
    return tuple((round(float(x), 3), round(float(y), 3)) for x, y in coords)


def _place_cars(rng: np.random.Generator, n: int, bounds: tuple[float, float, float, float],
                edge_margin: float, goal_radius: float,
                speed_range: tuple[float, float]) -> list[VehicleSpec]:
    x0, y0, x1, y1 = bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    rx, ry = 0.5 * (x1 - x0) - edge_margin, 0.5 * (y1 - y0) - edge_margin
    priorities = rng.permutation(n)
    rho = DEFAULT_PARAMS.circumradius
    # Two cars start a quarter turn apart (an antipodal pair would not always cross).
    spacing = 2.0 * math.pi / n if n != 2 else 0.5 * math.pi
    # Goals sit near the antipode of the start, midway between two other cars' starts when
    # n >= 3 (so a goal does not land on a start).
    goal_offset = 0.0 if n <= 2 else 0.5 * spacing - math.fmod(math.pi, spacing)
    goal_jitter = min(math.pi / 4, 0.3 * spacing)
    for _ in range(_MAX_TRIES_CARS):
        base = rng.uniform(0.0, 2.0 * math.pi)
        phi = base + spacing * np.arange(n) + rng.uniform(-0.2, 0.2, n) * min(spacing, math.pi)
        gphi = phi + math.pi + goal_offset + rng.uniform(-goal_jitter, goal_jitter, n)
        gscale = rng.uniform(0.65, 0.9, n)
        starts = np.stack([cx + rx * np.cos(phi), cy + ry * np.sin(phi)], axis=1)
        goals = np.stack([cx + gscale * rx * np.cos(gphi), cy + gscale * ry * np.sin(gphi)],
                         axis=1)
        heading = np.arctan2(goals[:, 1] - starts[:, 1], goals[:, 0] - starts[:, 0])
        # Centre distances with the circumradius are conservative footprint separations.
        ss = np.linalg.norm(starts[:, None] - starts[None], axis=-1) + np.eye(n) * 1e9
        gg = np.linalg.norm(goals[:, None] - goals[None], axis=-1) + np.eye(n) * 1e9
        gs = np.linalg.norm(goals[:, None] - starts[None], axis=-1)
        if (ss.min() >= 2.0 * rho + 2.0 and gg.min() >= 2.0 * goal_radius
                and gs.min() >= goal_radius + 3.0 + rho):
            speeds = rng.uniform(*speed_range, n)
            specs = [
                VehicleSpec(
                    start=(round(float(s[0]), 3), round(float(s[1]), 3), round(float(h), 4)),
                    goal=(round(float(g[0]), 3), round(float(g[1]), 3)),
                    goal_radius=goal_radius,
                    speed=round(float(v), 2),
                    priority=int(p),
                )
                for s, g, h, v, p in zip(starts, goals, heading, speeds, priorities, strict=True)
            ]
            return specs
    raise ValueError(
        f"procedural_scenario: could not place {n} cars with separated starts and goals in a "
        f"{x1 - x0:g} x {y1 - y0:g} m map; use fewer cars or a larger size"
    )


def procedural_scenario(
    n_vehicles: int,
    n_obstacles: int,
    seed: int,
    size: float | tuple[float, float] = 100.0,
    *,
    goal_radius: float = 4.5,
    speed_range: tuple[float, float] = (8.0, 10.0),
    obstacle_radius: tuple[float, float] = (3.0, 7.0),
    min_gap: float = 7.0,
    start_clearance: float = 9.0,
    edge_margin: float = 7.0,
) -> Scenario:
    """A random valid scenario with conflicting car routes; same arguments, same scenario.

    Args:
        n_vehicles: number of cars (>= 1).
        n_obstacles: number of polygon obstacles (>= 0).
        seed: seed of the one ``np.random.Generator`` used.
        size: map width and height [m] (a number for a square map); bounds start at (0, 0).
        goal_radius: goal disc radius [m].
        speed_range: nominal speeds are uniform in this range [m/s].
        obstacle_radius: obstacle circumradii are uniform in this range [m].
        min_gap: least distance between two obstacles and between an obstacle and the bounds
            [m] (keep it above twice the car's circumradius so every gap is passable).
        start_clearance: no obstacle within this distance of a start position [m].
        edge_margin: distance of the start ring from the bounds [m].
    """
    for name, value, low in (("n_vehicles", n_vehicles, 1), ("n_obstacles", n_obstacles, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise ValueError(f"procedural_scenario: {name} must be an int >= {low}, got {value!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"procedural_scenario: seed must be an int >= 0, got {seed!r}")
    width, height = (float(size), float(size)) if isinstance(size, int | float) else map(
        float, size
    )
    if not (math.isfinite(width) and math.isfinite(height) and min(width, height) >= 30.0):
        raise ValueError(f"procedural_scenario: size must be >= 30 m per side, got {size!r}")
    lo, hi = speed_range
    if not (0.0 < lo <= hi <= DEFAULT_PARAMS.max_speed):
        raise ValueError(
            f"procedural_scenario: speed_range must satisfy 0 < low <= high <= "
            f"{DEFAULT_PARAMS.max_speed} m/s, got {speed_range!r}"
        )
    r_lo, r_hi = obstacle_radius
    if not (0.0 < r_lo <= r_hi):
        raise ValueError(f"procedural_scenario: need 0 < obstacle_radius[0] <= [1], got "
                         f"{obstacle_radius!r}")
    rng = np.random.default_rng(int(seed))
    bounds = (0.0, 0.0, width, height)
    vehicles = _place_cars(rng, int(n_vehicles), bounds, edge_margin, goal_radius,
                           (float(lo), float(hi)))
    keep_out = shapely.union_all(
        [Point(v.start[:2]).buffer(start_clearance) for v in vehicles]
        + [Point(v.goal).buffer(goal_radius + 3.0) for v in vehicles]
    )
    inner = box(min_gap, min_gap, width - min_gap, height - min_gap)
    obstacles: list[Polygon] = []
    shapes: list[shapely.Polygon] = []
    name = f"procedural_v{n_vehicles}_o{n_obstacles}_s{seed}"
    for k in range(int(n_obstacles)):
        for attempt in range(_MAX_TRIES_OBSTACLE):
            # Later attempts draw smaller polygons, so dense maps still fill up.
            shrink = max(0.25, 1.0 - 1.5 * attempt / _MAX_TRIES_OBSTACLE)
            centre = rng.uniform([min_gap, min_gap], [width - min_gap, height - min_gap])
            poly = _random_polygon(rng, centre, shrink * float(rng.uniform(r_lo, r_hi)))
            shape = shapely.Polygon(poly)
            if not shape.is_valid or not inner.covers(shape) or shape.intersects(keep_out):
                continue
            if any(shape.distance(other) < min_gap for other in shapes):
                continue
            trial = Scenario(name, bounds, (*obstacles, poly), tuple(vehicles))
            if not disc_reachable(trial, margin=0.5).all():
                continue
            obstacles.append(poly)
            shapes.append(shape)
            break
        else:
            raise ValueError(
                f"procedural_scenario: could not place obstacle {k + 1} of {n_obstacles} in a "
                f"{width:g} x {height:g} m map with min_gap {min_gap} m; use fewer obstacles, "
                "a smaller min_gap or a larger size"
            )
    scenario = Scenario(
        name=name,
        bounds=bounds,
        obstacles=tuple(obstacles),
        vehicles=tuple(vehicles),
        description=(
            f"Procedural: {n_vehicles} cars on a ring heading across the centre, "
            f"{n_obstacles} random polygons, seed {seed}."
        ),
    )
    return validate_scenario(scenario)
