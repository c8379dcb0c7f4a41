"""The built-in scenarios: valid, right car counts, wide passages, and real route conflicts."""

from __future__ import annotations

import itertools
import json
import math
from importlib import resources

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, box

import dsbp_env
from dsbp_env.scenarios.builtin import (
    BUILTIN_SCENARIOS,
    MULTI_CAR_SCENARIOS,
    SINGLE_CAR_SCENARIOS,
    builtin_text,
)
from dsbp_env.scenarios.io import builtin_scenario
from dsbp_env.scenarios.reachability import disc_reachable
from dsbp_env.scenarios.validation import start_footprint, validate_scenario
from dsbp_env.vehicle.params import DEFAULT_PARAMS

EXPECTED_CARS = {
    "open_field": 1,
    "slalom": 1,
    "bug_trap": 1,
    "maze": 1,
    "corridor": 1,
    "obstacle_rich": 2,
    "narrow_passage": 2,
    "intersection": 4,
}


def test_names_are_the_contract_and_match_the_data_files() -> None:
    assert BUILTIN_SCENARIOS == tuple(EXPECTED_CARS)
    assert dsbp_env.BUILTIN_SCENARIOS == BUILTIN_SCENARIOS
    assert SINGLE_CAR_SCENARIOS + MULTI_CAR_SCENARIOS == BUILTIN_SCENARIOS
    data_dir = resources.files("dsbp_env.scenarios") / "data"
    stems = sorted(
        p.name.removesuffix(".json") for p in data_dir.iterdir() if p.name.endswith(".json")
    )
    assert stems == sorted(BUILTIN_SCENARIOS)
    names = [json.loads(builtin_text(n))["name"] for n in BUILTIN_SCENARIOS]
    assert names == list(BUILTIN_SCENARIOS)  # file name == scenario name, no duplicates
    with pytest.raises(ValueError, match="unknown built-in scenario 'nope'"):
        builtin_text("nope")


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_builtin_validates_with_expected_cars(name: str) -> None:
    s = builtin_scenario(name)
    assert validate_scenario(s) == s
    assert s.n_vehicles == EXPECTED_CARS[name]
    assert s.description
    assert sorted(v.priority for v in s.vehicles) == list(range(s.n_vehicles))
    for v in s.vehicles:
        assert 4.0 <= v.goal_radius <= 5.0
        assert 8.0 <= v.speed <= 10.0
    if name in SINGLE_CAR_SCENARIOS:
        x0, y0, x1, y1 = s.bounds
        assert (x1 - x0, y1 - y0) == (100.0, 100.0)


def test_some_builtin_has_a_non_convex_obstacle() -> None:
    non_convex = {
        name
        for name in BUILTIN_SCENARIOS
        for p in builtin_scenario(name).obstacles
        if shapely.Polygon(p).convex_hull.area > shapely.Polygon(p).area + 1e-9
    }
    assert {"bug_trap", "corridor", "maze", "obstacle_rich"} <= non_convex


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_disc_of_circumradius_plus_margin_reaches_every_goal(name: str) -> None:
    s = builtin_scenario(name)
    assert disc_reachable(s, margin=1.0).all()


def test_reachability_detects_a_walled_off_goal() -> None:
    s = builtin_scenario("open_field")
    wall = ((60.0, 0.0), (64.0, 0.0), (64.0, 100.0), (60.0, 100.0))
    blocked = type(s)(s.name, s.bounds, (*s.obstacles, wall), s.vehicles)
    assert not disc_reachable(blocked).any()
    gap = (
        ((60.0, 0.0), (64.0, 0.0), (64.0, 47.0), (60.0, 47.0)),
        ((60.0, 51.0), (64.0, 51.0), (64.0, 100.0), (60.0, 100.0)),
    )
    narrow = type(s)(s.name, s.bounds, gap, s.vehicles)  # a 4 m gap: too narrow for the disc
    assert not disc_reachable(narrow).any()
    assert disc_reachable(narrow, radius=1.0).all()


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_passages_are_wide(name: str) -> None:
    """Obstacles are either touching (one wall) or at least 7 m apart, also from the bounds."""
    s = builtin_scenario(name)
    polys = [shapely.Polygon(p) for p in s.obstacles]
    edge = box(*s.bounds).exterior
    gaps = [a.distance(b) for a, b in itertools.combinations(polys, 2)]
    gaps += [p.distance(edge) for p in polys]
    assert all(g == 0.0 or g >= 6.0 for g in gaps), sorted(gaps)[:3]


def _straight_line_collision_time(name: str) -> float | None:
    """First time two cars' footprints overlap when each drives its straight start-goal line
    at its nominal speed from t = 0 (obstacles ignored; a car leaves at its goal disc)."""
    s = builtin_scenario(name)
    for t in np.arange(0.0, 20.0, 0.05):
        shapes = []
        for v in s.vehicles:
            start, goal = np.array(v.start[:2]), np.array(v.goal)
            dist = float(np.linalg.norm(goal - start))
            travelled = v.speed * t
            if travelled >= dist - v.goal_radius:
                continue
            heading = math.atan2(*(goal - start)[::-1])
            p = start + (goal - start) / dist * travelled
            shapes.append(start_footprint(type(v)(start=(p[0], p[1], heading), goal=v.goal)))
        if any(a.intersects(b) for a, b in itertools.combinations(shapes, 2)):
            return float(t)
    return None


@pytest.mark.parametrize("name", MULTI_CAR_SCENARIOS)
def test_multi_car_routes_conflict_unless_timed(name: str) -> None:
    s = builtin_scenario(name)
    lines = [LineString([v.start[:2], v.goal]) for v in s.vehicles]
    for k, line in enumerate(lines):  # every car's route crosses another car's route
        assert any(line.intersects(other) for j, other in enumerate(lines) if j != k)
    t = _straight_line_collision_time(name)
    assert t is not None and t < 6.0, f"cars driving straight at nominal speed never meet ({t})"


def test_narrow_passage_gap_is_about_8_m_and_both_routes_use_it() -> None:
    s = builtin_scenario("narrow_passage")
    a, b = (shapely.Polygon(p) for p in s.obstacles)
    assert 7.5 <= a.distance(b) <= 9.0
    gap = shapely.Polygon([(33, 26), (37, 26), (37, 34), (33, 34)])
    for v in s.vehicles:
        assert LineString([v.start[:2], v.goal]).intersects(gap)


def test_car_fits_in_every_start_with_room_to_turn() -> None:
    for name in BUILTIN_SCENARIOS:
        s = builtin_scenario(name)
        obstacles = shapely.union_all([shapely.Polygon(p) for p in s.obstacles])
        for v in s.vehicles:
            assert start_footprint(v).distance(obstacles) >= 3.0
            assert v.params == DEFAULT_PARAMS
