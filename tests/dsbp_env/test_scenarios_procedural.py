"""The seeded procedural generator: deterministic, always valid, reachable, conflicting."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

import dsbp_env
from dsbp_env.scenarios.io import scenario_to_dict
from dsbp_env.scenarios.procedural import procedural_scenario
from dsbp_env.scenarios.reachability import disc_reachable
from dsbp_env.scenarios.validation import validate_scenario


def test_same_seed_same_scenario_different_seed_different() -> None:
    a = scenario_to_dict(procedural_scenario(4, 12, seed=3))
    b = scenario_to_dict(dsbp_env.procedural_scenario(4, 12, 3))
    assert a == b
    assert a != scenario_to_dict(procedural_scenario(4, 12, seed=4))
    assert a["name"] == "procedural_v4_o12_s3"


def test_generator_does_not_touch_global_rng() -> None:
    # The legacy global RNG is used here on purpose: the generator must leave it alone.
    np.random.seed(0)  # noqa: NPY002
    expected = np.random.random()  # noqa: NPY002
    np.random.seed(0)  # noqa: NPY002
    procedural_scenario(3, 6, seed=1)
    assert np.random.random() == expected  # noqa: NPY002


@pytest.mark.parametrize(("n_vehicles", "n_obstacles"), [(1, 5), (2, 10), (4, 10), (8, 20)])
def test_valid_over_many_seeds(n_vehicles: int, n_obstacles: int) -> None:
    seeds = range(50) if n_vehicles <= 4 else range(10)
    n_non_convex = 0
    for seed in seeds:
        s = procedural_scenario(n_vehicles, n_obstacles, seed)
        assert s.n_vehicles == n_vehicles and len(s.obstacles) == n_obstacles
        assert validate_scenario(s) == s
        assert disc_reachable(s, margin=0.5).all()
        assert sorted(v.priority for v in s.vehicles) == list(range(n_vehicles))
        for v in s.vehicles:
            assert 8.0 <= v.speed <= 10.0
        polys = [shapely.Polygon(p) for p in s.obstacles]
        for a, b in itertools.combinations(polys, 2):
            assert a.distance(b) >= 7.0 - 1e-9
        n_non_convex += sum(p.convex_hull.area > p.area + 1e-6 for p in polys)
    assert n_non_convex > 0


@pytest.mark.parametrize("n_vehicles", [2, 3, 4, 8])
def test_straight_routes_cross(n_vehicles: int) -> None:
    """Routes are meant to conflict: in every seed some pair of straight routes crosses, and
    for two cars they always do."""
    for seed in range(20):
        s = procedural_scenario(n_vehicles, 0, seed)
        lines = [LineString([v.start[:2], v.goal]) for v in s.vehicles]
        crossings = [a.intersects(b) for a, b in itertools.combinations(lines, 2)]
        assert any(crossings)
        if n_vehicles == 2:
            assert all(crossings)


def test_rectangular_size() -> None:
    s = procedural_scenario(3, 6, seed=0, size=(150.0, 80.0))
    assert s.bounds == (0.0, 0.0, 150.0, 80.0)
    assert validate_scenario(s) == s


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"n_vehicles": 0, "n_obstacles": 1, "seed": 0}, "n_vehicles must be an int >= 1"),
        ({"n_vehicles": 2.0, "n_obstacles": 1, "seed": 0}, "n_vehicles"),
        ({"n_vehicles": 2, "n_obstacles": -1, "seed": 0}, "n_obstacles"),
        ({"n_vehicles": 2, "n_obstacles": 1, "seed": -3}, "seed"),
        ({"n_vehicles": 2, "n_obstacles": 1, "seed": None}, "seed"),
        ({"n_vehicles": 2, "n_obstacles": 1, "seed": 0, "size": 10.0}, "size"),
        ({"n_vehicles": 2, "n_obstacles": 1, "seed": 0, "speed_range": (5.0, 30.0)}, "speed_range"),
        (
            {"n_vehicles": 2, "n_obstacles": 1, "seed": 0, "obstacle_radius": (5.0, 2.0)},
            "obstacle_radius",
        ),
        ({"n_vehicles": 40, "n_obstacles": 0, "seed": 0}, "could not place 40 cars"),
        ({"n_vehicles": 2, "n_obstacles": 200, "seed": 0}, "could not place obstacle"),
    ],
)
def test_bad_arguments(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ValueError, match=fragment):
        procedural_scenario(**kwargs)


def _check_guarantees(s, min_gap: float, start_clearance: float) -> None:
    """What the generator promises, checked with shapely and the full validator."""
    assert validate_scenario(s) == s
    assert disc_reachable(s, margin=0.5).all()
    x0, y0, x1, y1 = s.bounds
    inner = shapely.box(x0 + min_gap, y0 + min_gap, x1 - min_gap, y1 - min_gap)
    polys = [shapely.Polygon(p) for p in s.obstacles]
    for p in polys:
        assert p.is_valid and inner.covers(p)
        for v in s.vehicles:
            assert p.distance(shapely.Point(v.start[:2])) > start_clearance
            assert p.distance(shapely.Point(v.goal)) > v.goal_radius + 3.0
    for a, b in itertools.combinations(polys, 2):
        assert a.distance(b) >= min_gap


@pytest.mark.parametrize(("n_vehicles", "n_obstacles"), [(2, 10), (4, 20)])
def test_full_validator_and_guarantees_over_many_seeds(n_vehicles: int, n_obstacles: int) -> None:
    for seed in range(150):
        _check_guarantees(procedural_scenario(n_vehicles, n_obstacles, seed), 7.0, 9.0)


def test_small_gaps_check_reachability_exactly() -> None:
    """A min_gap below twice the car's disc (2 x (circumradius + 0.5 m)) takes the exact
    reachability check per obstacle instead of the construction's guarantee."""
    for seed in range(8):
        s = procedural_scenario(3, 15, seed, min_gap=4.0, start_clearance=2.5, edge_margin=3.0)
        _check_guarantees(s, 4.0, 2.5)


def test_maps_are_diverse() -> None:
    """One map per seed: no two of 100 seeds share an obstacle layout."""
    layouts = {procedural_scenario(4, 20, seed).obstacles for seed in range(100)}
    assert len(layouts) == 100


def test_same_seed_same_map_in_every_env() -> None:
    """Procedural envs reset with the same seed draw the same map, in any env instance and
    after other resets."""
    cfg = {"n_vehicles": 3, "n_obstacles": 8}
    a = dsbp_env.parallel_env(scenario="procedural", **cfg)
    b = dsbp_env.parallel_env(scenario="procedural", **cfg)
    a.reset(seed=11)
    first = a.scenario
    b.reset(seed=5)
    b.reset(seed=11)
    assert b.scenario == first
    a.reset()
    assert a.scenario != first
