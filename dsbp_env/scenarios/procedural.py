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
   randomly rotated, vertices rounded to 1 mm. A candidate is rejected unless it stays
   ``min_gap`` away from the bounds and from every other obstacle, clears a disc of
   ``start_clearance`` around each start and of ``goal_radius + 3`` m around each goal, and
   leaves every car's goal reachable by a disc of the car's circumradius + 0.5 m (see
   :mod:`dsbp_env.scenarios.reachability` and :class:`_ObstacleField`). Retries draw ever
   smaller polygons (down to a quarter of the size), so that dense maps still fill up.
   Candidates are drawn in blocks of NumPy random numbers and checked with exact compiled
   predicates (:mod:`dsbp_env.scenarios.procedural_kernels`): about 1 ms per map with 4 cars
   and 20 obstacles (``python benchmarks/procedural_maps.py``).
3. The result passes :func:`~dsbp_env.scenarios.validation.validate_scenario` (with the
   default arguments by construction, otherwise the validator runs).

If the rejection sampling fails (too many cars or obstacles for ``size``), a ``ValueError``
says which part could not be placed.
"""

from __future__ import annotations

import math

import numpy as np

from dsbp_env.scenarios import procedural_kernels as kernels
from dsbp_env.scenarios.reachability import disc_reachable
from dsbp_env.scenarios.scenario import Polygon, Scenario, VehicleSpec
from dsbp_env.scenarios.validation import validate_scenario
from dsbp_env.vehicle.params import DEFAULT_PARAMS

_MAX_TRIES_CARS = 200
_MAX_TRIES_OBSTACLE = 500
_BLOCK = 128  # candidate obstacles drawn per batch of random numbers
_REACH_MARGIN = 0.5  # [m] added to the car's circumradius in the reachability guarantee


class _ObstacleField:
    """The obstacles placed so far and the checks a new one must pass (see the module doc).

    Reachability: when ``min_gap > 2 ρ`` (ρ = circumradius + 0.5 m) and every start and goal
    lies more than ρ inside the bounds, it is guaranteed by construction. Every obstacle's
    convex hull is kept more than 2 ρ from the other hulls and more than ρ from every start and
    goal; the hulls grown by ρ are then disjoint convex sets inside the bounds shrunk by ρ, so
    the rest of that box (free for the disc, and containing every start and goal) is connected.
    Otherwise each candidate is checked with :func:`disc_reachable` (exact, slower).
    """

    def __init__(
        self,
        bounds: tuple[float, float, float, float],
        vehicles: list[VehicleSpec],
        min_gap: float,
        start_clearance: float,
        goal_radius: float,
    ) -> None:
        x0, y0, x1, y1 = bounds
        self.bounds, self.vehicles, self.min_gap = bounds, vehicles, float(min_gap)
        self.inner = np.array([x0 + min_gap, y0 + min_gap, x1 - min_gap, y1 - min_gap])
        self.discs = np.array(
            [(*v.start[:2], start_clearance) for v in vehicles]
            + [(*v.goal, goal_radius + 3.0) for v in vehicles],
            dtype=np.float64,
        )
        rho = max(v.params.circumradius for v in vehicles) + _REACH_MARGIN
        centres = self.discs[:, :2]
        inside = bool(np.all((centres > [x0 + rho, y0 + rho]) & (centres < [x1 - rho, y1 - rho])))
        self.by_construction = min_gap > 2.0 * rho and inside
        self.hull_clearance = rho if self.by_construction else -1.0
        # Hulls at least 2 ρ + 1 µm apart: the grown hulls are disjoint, not just touching.
        self.hull_gap = 2.0 * rho + 1e-6 if self.by_construction else -1.0
        self.polygons: list[Polygon] = []

    def fill(
        self, rng: np.random.Generator, n: int, radius: tuple[float, float], name: str
    ) -> tuple[Polygon, ...]:
        """Place ``n`` obstacles with candidates drawn from ``rng``; ValueError if one fails."""
        v = kernels.MAX_VERTICES
        self._tables = (
            np.zeros((n, v, 2)),
            np.zeros(n, dtype=np.int64),
            np.zeros((n, v, 2)),
            np.zeros(n, dtype=np.int64),
            np.zeros((n, 3)),
        )
        self._out = (np.zeros((v, 2)), np.zeros((v, 2)), np.zeros(5))
        block, start, attempt = self._draw(rng, radius), 0, 0
        while len(self.polygons) < n:
            step = self._place_all if self.by_construction else self._place_one
            c, attempt = step(block, start, attempt, name)
            if c < 0:
                self._fail(len(self.polygons), n)
            if c == _BLOCK:
                block, start = self._draw(rng, radius), 0
            else:
                start = c
        return tuple(self.polygons)

    def _place_all(
        self, block: tuple[np.ndarray, ...], start: int, attempt: int, name: str
    ) -> tuple[int, int]:
        """Every remaining obstacle in one compiled call (no reachability check needed);
        returns (next candidate, attempt)."""
        placed, placed_n = self._tables[:2]
        k0 = len(self.polygons)
        k, c, attempt = kernels.place_obstacles(
            *block,
            start,
            attempt,
            _MAX_TRIES_OBSTACLE,
            self.inner,
            self.discs,
            self.hull_clearance,
            *self._tables,
            k0,
            self.min_gap,
            self.hull_gap,
            *self._out,
        )
        self.polygons.extend(
            tuple(map(tuple, placed[j, : placed_n[j]].tolist())) for j in range(k0, k)
        )
        return c, attempt

    def _place_one(
        self, block: tuple[np.ndarray, ...], start: int, attempt: int, name: str
    ) -> tuple[int, int]:
        """The next candidate that passes the compiled checks, kept if the goals stay
        reachable; returns (next candidate, attempt)."""
        placed, placed_n, hulls, hulls_n, circles = self._tables
        out, out_hull, info = self._out
        k = len(self.polygons)
        c, attempt = kernels.next_obstacle(
            *block,
            start,
            attempt,
            _MAX_TRIES_OBSTACLE,
            self.inner,
            self.discs,
            self.hull_clearance,
            placed,
            placed_n,
            hulls,
            hulls_n,
            circles,
            k,
            self.min_gap,
            self.hull_gap,
            out,
            out_hull,
            info,
        )
        if c < 0 or c == _BLOCK:
            return c, attempt
        m, h = int(info[0]), int(info[1])
        poly = tuple(map(tuple, out[:m].tolist()))
        if self._reachable(poly, name):
            placed[k, :m], placed_n[k], hulls[k, :h], hulls_n[k] = out[:m], m, out_hull[:h], h
            circles[k] = info[2:5]
            self.polygons.append(poly)
            attempt = 0
        return c + 1, attempt

    def _draw(
        self, rng: np.random.Generator, radius: tuple[float, float]
    ) -> tuple[np.ndarray, ...]:
        """Random parameters of ``_BLOCK`` candidates (centre, size, shape), one array each."""
        v = kernels.MAX_VERTICES
        lo, hi = self.inner[:2], self.inner[2:]
        return (
            rng.uniform(lo, hi, (_BLOCK, 2)),
            rng.uniform(radius[0], radius[1], _BLOCK),
            rng.integers(kernels.MIN_VERTICES, v + 1, _BLOCK),
            rng.uniform(-0.3, 0.3, (_BLOCK, v)),
            rng.uniform(0.0, 2.0 * math.pi, _BLOCK),
            rng.random((_BLOCK, v)),
            rng.random(_BLOCK) < 0.5,
        )

    def _reachable(self, poly: Polygon, name: str) -> bool:
        trial = Scenario(name, self.bounds, (*self.polygons, poly), tuple(self.vehicles))
        return bool(disc_reachable(trial, margin=_REACH_MARGIN).all())

    def _fail(self, k: int, n: int) -> None:
        x0, y0, x1, y1 = self.bounds
        raise ValueError(
            f"procedural_scenario: could not place obstacle {k + 1} of {n} in a "
            f"{x1 - x0:g} x {y1 - y0:g} m map with min_gap {self.min_gap} m; use fewer "
            "obstacles, a smaller min_gap or a larger size"
        )


def _ring_layout(n: int) -> tuple[float, float, float]:
    """(start spacing, goal offset, goal jitter) [rad] of ``n`` cars on the ring."""
    # Two cars start a quarter turn apart (an antipodal pair would not always cross).
    spacing = 2.0 * math.pi / n if n != 2 else 0.5 * math.pi
    # Goals sit near the antipode of the start, midway between two other cars' starts when
    # n >= 3 (so a goal does not land on a start).
    goal_offset = 0.0 if n <= 2 else 0.5 * spacing - math.fmod(math.pi, spacing)
    return spacing, goal_offset, min(math.pi / 4, 0.3 * spacing)


def _draw_ring(
    rng: np.random.Generator, n: int, bounds: tuple[float, float, float, float], edge_margin: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One candidate draw: starts ``(n, 2)``, goals ``(n, 2)`` and start headings ``(n,)``."""
    x0, y0, x1, y1 = bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    rx, ry = 0.5 * (x1 - x0) - edge_margin, 0.5 * (y1 - y0) - edge_margin
    spacing, goal_offset, goal_jitter = _ring_layout(n)
    base = rng.uniform(0.0, 2.0 * math.pi)
    phi = base + spacing * np.arange(n) + rng.uniform(-0.2, 0.2, n) * min(spacing, math.pi)
    gphi = phi + math.pi + goal_offset + rng.uniform(-goal_jitter, goal_jitter, n)
    gscale = rng.uniform(0.65, 0.9, n)
    starts = np.stack([cx + rx * np.cos(phi), cy + ry * np.sin(phi)], axis=1)
    goals = np.stack([cx + gscale * rx * np.cos(gphi), cy + gscale * ry * np.sin(gphi)], axis=1)
    heading = np.arctan2(goals[:, 1] - starts[:, 1], goals[:, 0] - starts[:, 0])
    return starts, goals, heading


def _separated(starts: np.ndarray, goals: np.ndarray, goal_radius: float) -> bool:
    """Start footprints 2 m apart, goals ``2 goal_radius`` apart, goals ``goal_radius + 3``
    m from every start footprint (centre distances with the circumradius: conservative)."""
    n = len(starts)
    rho = DEFAULT_PARAMS.circumradius
    ss = np.linalg.norm(starts[:, None] - starts[None], axis=-1) + np.eye(n) * 1e9
    gg = np.linalg.norm(goals[:, None] - goals[None], axis=-1) + np.eye(n) * 1e9
    gs = np.linalg.norm(goals[:, None] - starts[None], axis=-1)
    return bool(
        ss.min() >= 2.0 * rho + 2.0
        and gg.min() >= 2.0 * goal_radius
        and gs.min() >= goal_radius + 3.0 + rho
    )


def _vehicle_specs(
    starts: np.ndarray,
    goals: np.ndarray,
    heading: np.ndarray,
    speeds: np.ndarray,
    priorities: np.ndarray,
    goal_radius: float,
) -> list[VehicleSpec]:
    """The cars, with positions rounded to 1 mm, headings to 0.1 mrad, speeds to 1 cm/s."""
    return [
        VehicleSpec(
            start=(round(float(s[0]), 3), round(float(s[1]), 3), round(float(h), 4)),
            goal=(round(float(g[0]), 3), round(float(g[1]), 3)),
            goal_radius=goal_radius,
            speed=round(float(v), 2),
            priority=int(p),
        )
        for s, g, h, v, p in zip(starts, goals, heading, speeds, priorities, strict=True)
    ]


def _place_cars(
    rng: np.random.Generator,
    n: int,
    bounds: tuple[float, float, float, float],
    edge_margin: float,
    goal_radius: float,
    speed_range: tuple[float, float],
) -> list[VehicleSpec]:
    """Cars on the ring (module doc, step 1), redrawn until separated."""
    priorities = rng.permutation(n)
    for _ in range(_MAX_TRIES_CARS):
        starts, goals, heading = _draw_ring(rng, n, bounds, edge_margin)
        if _separated(starts, goals, goal_radius):
            speeds = rng.uniform(*speed_range, n)
            return _vehicle_specs(starts, goals, heading, speeds, priorities, goal_radius)
    x0, y0, x1, y1 = bounds
    raise ValueError(
        f"procedural_scenario: could not place {n} cars with separated starts and goals in a "
        f"{x1 - x0:g} x {y1 - y0:g} m map; use fewer cars or a larger size"
    )


def _check_counts(n_vehicles: int, n_obstacles: int, seed: int) -> None:
    for name, value, low in (
        ("n_vehicles", n_vehicles, 1),
        ("n_obstacles", n_obstacles, 0),
        ("seed", seed, 0),
    ):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise ValueError(f"procedural_scenario: {name} must be an int >= {low}, got {value!r}")


def _check_size(size: float | tuple[float, float]) -> tuple[float, float]:
    width, height = (
        (float(size), float(size)) if isinstance(size, int | float) else map(float, size)
    )
    if not (math.isfinite(width) and math.isfinite(height) and min(width, height) >= 30.0):
        raise ValueError(f"procedural_scenario: size must be >= 30 m per side, got {size!r}")
    return width, height


def _check_ranges(
    speed_range: tuple[float, float], obstacle_radius: tuple[float, float]
) -> tuple[tuple[float, float], ...]:
    lo, hi = speed_range
    if not (0.0 < lo <= hi <= DEFAULT_PARAMS.max_speed):
        raise ValueError(
            f"procedural_scenario: speed_range must satisfy 0 < low <= high <= "
            f"{DEFAULT_PARAMS.max_speed} m/s, got {speed_range!r}"
        )
    r_lo, r_hi = obstacle_radius
    if not (0.0 < r_lo <= r_hi):
        raise ValueError(
            f"procedural_scenario: need 0 < obstacle_radius[0] <= [1], got {obstacle_radius!r}"
        )
    return (float(lo), float(hi)), (float(r_lo), float(r_hi))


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
    _check_counts(n_vehicles, n_obstacles, seed)
    width, height = _check_size(size)
    speeds, radii = _check_ranges(speed_range, obstacle_radius)
    rng = np.random.default_rng(int(seed))
    bounds = (0.0, 0.0, width, height)
    vehicles = _place_cars(rng, int(n_vehicles), bounds, edge_margin, goal_radius, speeds)
    name = f"procedural_v{n_vehicles}_o{n_obstacles}_s{seed}"
    field = _ObstacleField(bounds, vehicles, min_gap, start_clearance, goal_radius)
    scenario = Scenario(
        name=name,
        bounds=bounds,
        obstacles=field.fill(rng, int(n_obstacles), radii, name),
        vehicles=tuple(vehicles),
        description=(
            f"Procedural: {n_vehicles} cars on a ring heading across the centre, "
            f"{n_obstacles} random polygons, seed {seed}."
        ),
    )
    if _valid_by_construction(scenario, edge_margin, start_clearance):
        return scenario
    return validate_scenario(scenario)


def _valid_by_construction(scenario: Scenario, edge_margin: float, start_clearance: float) -> bool:
    """Whether the construction alone guarantees what ``validate_scenario`` checks.

    Polygons are simple by construction (convex hulls, or star-shaped with strictly increasing
    angles), start footprints are 2 m apart by construction, goals are ``goal_radius + 3`` m
    from every obstacle. What remains: starts more than a footprint circumradius inside the
    bounds (ring ``edge_margin`` inside, 0.5 mm rounding) and from every obstacle (their
    distance exceeds ``start_clearance``), goals strictly inside the bounds, finite positive
    goal radii, speeds within the car's limit. Otherwise the full validator runs.
    """
    x0, y0, x1, y1 = scenario.bounds
    for v in scenario.vehicles:
        circ = v.params.circumradius
        gx, gy = v.goal
        if not (
            edge_margin > circ + 1e-3
            and start_clearance >= circ
            and math.isfinite(v.goal_radius)
            and v.goal_radius > 0.0
            and x0 < gx < x1
            and y0 < gy < y1
            and 0.0 < v.speed <= v.params.max_speed
        ):
            return False
    return True
