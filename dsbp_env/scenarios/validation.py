"""Checks that turn raw scenario data into a valid :class:`Scenario`, with clear errors.

Every error names the offending field by its path in the JSON document, e.g.
``vehicles[1].start: car footprint intersects obstacle 3``. Every problem (ill-typed values,
missing fields, unknown keys, bad values) raises :class:`~dsbp_env.errors.ScenarioError`.

Two stages:

1. :func:`parse_scenario_data` checks the structure (required and unknown keys, types, finite
   numbers, polygon vertex counts, positive radii and speeds, integer priorities) and builds a
   normalised ``Scenario`` (tuples of floats).
2. :func:`check_scenario_geometry` checks what needs geometry, with the environment's own
   predicates where the environment has one: simple polygons with an area and at most
   ``MAX_OBSTACLE_VERTICES`` vertices, start footprints (``length`` × ``width`` rectangle)
   strictly inside the bounds and clear of every obstacle and of each other, goal centres
   inside the bounds and outside every obstacle. Coordinates are within ``+-MAX_COORDINATE``;
   at most ``MAX_OBSTACLES`` obstacles and ``MAX_VEHICLES`` cars.

:func:`validate_scenario` runs both on a ``Scenario`` object built by hand.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon as ShapelyPolygon

from dsbp_env.errors import ConfigError, ScenarioError, short_repr
from dsbp_env.geometry.collision import rects_out_of_bounds
from dsbp_env.geometry.footprint import footprint_corners
from dsbp_env.geometry.segments import obstacle_polygon
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

SCENARIO_KEYS_REQUIRED: tuple[str, ...] = ("name", "bounds", "obstacles", "vehicles")
SCENARIO_KEYS_OPTIONAL: tuple[str, ...] = ("description",)
VEHICLE_KEYS_REQUIRED: tuple[str, ...] = ("start", "goal")
VEHICLE_KEYS_OPTIONAL: tuple[str, ...] = ("goal_radius", "speed", "priority", "params")

MAX_OBSTACLES = 2000  # obstacles per scenario (the collision tables grow with it)
MAX_VEHICLES = 1000  # cars per scenario
MAX_COORDINATE = 1e6  # |x|, |y| limit of bounds, vertices, starts, goals [m] (and headings)
MAX_PRIORITY = 2**31 - 1  # |priority| limit

_VEHICLE_DEFAULTS = VehicleSpec(start=(0.0, 0.0, 0.0), goal=(0.0, 0.0))


def _type_name(value: Any) -> str:
    return type(value).__name__


def _check_keys(
    data: Any, where: str, required: Sequence[str], optional: Sequence[str]
) -> Mapping[str, Any]:
    """``data`` must be a mapping holding every required key and no unknown key."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{where}: must be an object (dict), got {_type_name(data)}")
    valid = (*required, *optional)
    for key in data:
        if not isinstance(key, str):
            raise ScenarioError(f"{where}: keys must be strings, got {short_repr(key)}")
    unknown = [k for k in data if k not in valid]
    if unknown:
        hints = []
        for key in unknown:
            close = difflib.get_close_matches(key, valid, n=1)
            hints.append(f"{short_repr(key)}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise ScenarioError(
            f"{where}: unknown key(s) {', '.join(hints)}; valid keys: {', '.join(valid)}"
        )
    missing = [k for k in required if k not in data]
    if missing:
        raise ScenarioError(f"{where}: missing required key(s) {', '.join(map(repr, missing))}")
    return data


def _number(value: Any, where: str) -> float:
    """A finite real number (bools are rejected)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ScenarioError(
            f"{where}: must be a number, got {_type_name(value)} {short_repr(value)}"
        )
    try:
        out = float(value)
    except OverflowError:
        out = math.inf
    if not math.isfinite(out):
        raise ScenarioError(f"{where}: must be finite, got {short_repr(value)}")
    return out


def _coordinate(value: Any, where: str) -> float:
    """A finite number with ``|x| <= MAX_COORDINATE`` [m]."""
    out = _number(value, where)
    if abs(out) > MAX_COORDINATE:
        raise ScenarioError(
            f"{where}: {out:g} is out of range; coordinates must be within "
            f"+-{MAX_COORDINATE:g} m (headings +-{MAX_COORDINATE:g} rad)"
        )
    return out


def _positive(value: Any, where: str, unit: str) -> float:
    out = _number(value, where)
    if out <= 0.0:
        raise ScenarioError(f"{where}: must be > 0 {unit}, got {out!r}")
    return out


def _sequence(value: Any, where: str) -> Sequence[Any]:
    """A list/tuple/array (not a string or mapping)."""
    if isinstance(value, np.ndarray):
        return list(value)
    if isinstance(value, str | bytes | Mapping) or not isinstance(value, Sequence):
        raise ScenarioError(f"{where}: must be a list, got {_type_name(value)} {short_repr(value)}")
    return value


def _numbers(value: Any, where: str, n: int, what: str) -> tuple[float, ...]:
    """``n`` numbers, each within ``+-MAX_COORDINATE`` (metres, or radians for a heading)."""
    seq = _sequence(value, where)
    if len(seq) != n:
        raise ScenarioError(f"{where}: must be {what} ({n} numbers), got {len(seq)} value(s)")
    return tuple(_coordinate(x, f"{where}[{i}]") for i, x in enumerate(seq))


def _integer(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ScenarioError(
            f"{where}: must be an integer, got {_type_name(value)} {short_repr(value)}"
        )
    if abs(int(value)) > MAX_PRIORITY:
        raise ScenarioError(f"{where}: must be within +-{MAX_PRIORITY}")
    return int(value)


def _string(value: Any, where: str, *, allow_empty: bool) -> str:
    if not isinstance(value, str):
        raise ScenarioError(
            f"{where}: must be a string, got {_type_name(value)} {short_repr(value)}"
        )
    if not allow_empty and not value.strip():
        raise ScenarioError(f"{where}: must be a non-empty string")
    return value


def _bounds(value: Any, where: str) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = _numbers(value, where, 4, "[x_min, y_min, x_max, y_max]")
    if x1 <= x0 or y1 <= y0:
        raise ScenarioError(
            f"{where}: need x_max > x_min and y_max > y_min, got [{x0}, {y0}, {x1}, {y1}]"
        )
    return (x0, y0, x1, y1)


def _polygon(value: Any, where: str) -> tuple[tuple[float, float], ...]:
    """A list of >= 3 ``[x, y]`` vertices; a repeated closing vertex is dropped."""
    seq = _sequence(value, where)
    pts = [_numbers(p, f"{where}[{j}]", 2, "a vertex [x, y]") for j, p in enumerate(seq)]
    if len(pts) >= 2 and pts[0] == pts[-1]:
        pts = pts[:-1]
    if len(pts) < 3:
        raise ScenarioError(
            f"{where}: a polygon needs at least 3 distinct vertices, got {len(pts)}"
        )
    return tuple((p[0], p[1]) for p in pts)


def _params(value: Any, where: str) -> VehicleParams:
    if isinstance(value, VehicleParams):
        return value
    try:
        return VehicleParams.from_dict(value, where=where)
    except ConfigError as exc:
        raise ScenarioError(str(exc)) from None


def _vehicle(data: Any, where: str) -> VehicleSpec:
    if isinstance(data, VehicleSpec):
        data = {
            "start": data.start,
            "goal": data.goal,
            "goal_radius": data.goal_radius,
            "speed": data.speed,
            "priority": data.priority,
            "params": data.params,
        }
    d = _check_keys(data, where, VEHICLE_KEYS_REQUIRED, VEHICLE_KEYS_OPTIONAL)
    start = _numbers(d["start"], f"{where}.start", 3, "a pose [x, y, heading]")
    goal = _numbers(d["goal"], f"{where}.goal", 2, "a point [x, y]")
    goal_radius = _positive(
        d.get("goal_radius", _VEHICLE_DEFAULTS.goal_radius), f"{where}.goal_radius", "m"
    )
    speed = _positive(d.get("speed", _VEHICLE_DEFAULTS.speed), f"{where}.speed", "m/s")
    priority = _integer(d.get("priority", _VEHICLE_DEFAULTS.priority), f"{where}.priority")
    params = _params(d.get("params", DEFAULT_PARAMS), f"{where}.params")
    if speed > params.max_speed:
        raise ScenarioError(
            f"{where}.speed: {speed} m/s exceeds the car's max_speed {params.max_speed} m/s "
            f"(lower the speed or raise {where}.params.max_speed)"
        )
    return VehicleSpec(
        start=(start[0], start[1], start[2]),
        goal=(goal[0], goal[1]),
        goal_radius=goal_radius,
        speed=speed,
        priority=priority,
        params=params,
    )


def parse_scenario_data(data: Any, *, default_name: str | None = None) -> Scenario:
    """Check the structure of a scenario mapping and build a normalised ``Scenario``.

    ``default_name`` is used when ``data`` has no ``"name"`` (e.g. a file's stem).
    """
    if isinstance(data, Mapping) and "name" not in data and default_name is not None:
        data = {**data, "name": default_name}
    d = _check_keys(data, "scenario", SCENARIO_KEYS_REQUIRED, SCENARIO_KEYS_OPTIONAL)
    name = _string(d["name"], "name", allow_empty=False)
    description = _string(d.get("description", ""), "description", allow_empty=True)
    bounds = _bounds(d["bounds"], "bounds")
    obstacles_raw = _sequence(d["obstacles"], "obstacles")
    if len(obstacles_raw) > MAX_OBSTACLES:
        raise ScenarioError(
            f"obstacles: {len(obstacles_raw)} obstacles; at most {MAX_OBSTACLES} are allowed"
        )
    obstacles = tuple(_polygon(p, f"obstacles[{i}]") for i, p in enumerate(obstacles_raw))
    vehicles_raw = _sequence(d["vehicles"], "vehicles")
    if len(vehicles_raw) == 0:
        raise ScenarioError("vehicles: a scenario needs at least one vehicle")
    if len(vehicles_raw) > MAX_VEHICLES:
        raise ScenarioError(
            f"vehicles: {len(vehicles_raw)} vehicles; at most {MAX_VEHICLES} are allowed"
        )
    vehicles = tuple(_vehicle(v, f"vehicles[{i}]") for i, v in enumerate(vehicles_raw))
    return Scenario(
        name=name, bounds=bounds, obstacles=obstacles, vehicles=vehicles, description=description
    )


def start_corners(spec: VehicleSpec) -> NDArray[np.float64]:
    """The car's footprint corners ``(1, 4, 2)`` at its start pose (the env's footprint)."""
    return footprint_corners(np.array([spec.start]), spec.params.length, spec.params.width)


def start_footprint(spec: VehicleSpec) -> ShapelyPolygon:
    """The car's ``length`` × ``width`` rectangle at its start pose (shapely polygon)."""
    return ShapelyPolygon(start_corners(spec)[0])


PLANNER_MARGIN = 0.3  # the planners' default clearance of a start footprint [m]


def start_clearances(scenario: Scenario) -> list[float]:
    """Exact distance [m] from every car's start footprint to the obstacles and the bounds.

    The env only needs it > 0 (what ``validate_scenario`` checks); the planners keep a
    margin (``PLANNER_MARGIN`` by default) and report ``INVALID_START`` below it.
    """
    walls = [ShapelyPolygon(c) for c in scenario.obstacles]
    x0, y0, x1, y1 = scenario.bounds
    edge = shapely.box(x0, y0, x1, y1).exterior
    out = []
    for spec in scenario.vehicles:
        fp = start_footprint(spec)
        d = min([edge.distance(fp), *(w.distance(fp) for w in walls)])
        out.append(float(d))
    return out


def _obstacle_polygons(scenario: Scenario) -> list[ShapelyPolygon]:
    """Check every obstacle with the environment's predicate; shapely polygons of them."""
    polys = []
    for i, coords in enumerate(scenario.obstacles):
        obstacle_polygon(coords, f"obstacles[{i}]")
        polys.append(ShapelyPolygon(coords))
    return polys


def _first_hit(
    tree: shapely.STRtree, geom: shapely.Geometry, predicate: str, below: int | None = None
) -> int | None:
    """Lowest index of a tree geometry meeting ``geom`` (only indices < ``below``), or None."""
    hits = tree.query(geom, predicate=predicate)
    if below is not None:
        hits = hits[hits < below]
    return int(hits.min()) if hits.size else None


def _check_start(
    scenario: Scenario, k: int, obstacles: shapely.STRtree, footprints: shapely.STRtree
) -> None:
    """Start ``k`` strictly inside the bounds (the env's boundary rule), clear of the obstacles
    and of the earlier starts."""
    spec, where = scenario.vehicles[k], f"vehicles[{k}]"
    if rects_out_of_bounds(start_corners(spec), scenario.bounds)[0]:
        raise ScenarioError(
            f"{where}.start: car footprint ({spec.params.length} x {spec.params.width} m at "
            f"{list(spec.start)}) is not strictly inside the bounds {list(scenario.bounds)} "
            "(touching the boundary is a crash)"
        )
    fp = footprints.geometries[k]
    if (i := _first_hit(obstacles, fp, "intersects")) is not None:
        raise ScenarioError(f"{where}.start: car footprint intersects obstacle {i}")
    if (j := _first_hit(footprints, fp, "intersects", below=k)) is not None:
        raise ScenarioError(
            f"{where}.start: car footprint overlaps the start footprint of vehicles[{j}]"
        )


def _check_goal(scenario: Scenario, k: int, obstacles: shapely.STRtree) -> None:
    spec, where = scenario.vehicles[k], f"vehicles[{k}]"
    x0, y0, x1, y1 = scenario.bounds
    gx, gy = spec.goal
    if not (x0 < gx < x1 and y0 < gy < y1):
        raise ScenarioError(
            f"{where}.goal: {list(spec.goal)} is not inside the bounds {list(scenario.bounds)}"
        )
    if (i := _first_hit(obstacles, ShapelyPoint(gx, gy), "covered_by")) is not None:
        raise ScenarioError(f"{where}.goal: {list(spec.goal)} is inside obstacle {i}")


def check_scenario_geometry(scenario: Scenario) -> None:
    """Geometric checks on a structurally valid scenario; raises ``ScenarioError`` on failure.

    Obstacles use the environment's own polygon predicate
    (:func:`dsbp_env.geometry.segments.obstacle_polygon`) and starts its boundary rule
    (:func:`dsbp_env.geometry.collision.rects_out_of_bounds`), so a scenario that validates
    builds an environment and does not crash at the first substep by construction. Overlaps
    are found with R-trees (O(n log n) in the numbers of cars and obstacles).
    """
    obstacles = shapely.STRtree(_obstacle_polygons(scenario))
    footprints = shapely.STRtree([start_footprint(v) for v in scenario.vehicles])
    for k in range(scenario.n_vehicles):
        _check_start(scenario, k, obstacles, footprints)
        _check_goal(scenario, k, obstacles)


def validate_scenario(scenario: Scenario) -> Scenario:
    """Run every check on a ``Scenario`` object; return it normalised (tuples of floats)."""
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f"expected a Scenario, got {_type_name(scenario)}")
    data = {
        "name": scenario.name,
        "bounds": scenario.bounds,
        "obstacles": scenario.obstacles,
        "vehicles": scenario.vehicles,
        "description": scenario.description,
    }
    for i, v in enumerate(_sequence(scenario.vehicles, "vehicles")):
        if not isinstance(v, VehicleSpec | Mapping):
            raise ScenarioError(f"vehicles[{i}]: must be a VehicleSpec, got {_type_name(v)}")
    normalised = parse_scenario_data(data)
    check_scenario_geometry(normalised)
    return normalised
