"""The compiled core's geometry against the NumPy geometry routines (the oracles)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dsbp_env.core import World
from dsbp_env.geometry import footprint_corners, lidar_scan, rect_pairs_overlap
from dsbp_env.scenarios.procedural import procedural_scenario


def _scattered_world(seed: int, n_cars: int = 4) -> World:
    world = World(procedural_scenario(n_cars, 12, seed=seed))
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = world.scenario.bounds
    poses = np.column_stack(
        (
            rng.uniform(x0 - 3, x1 + 3, n_cars),
            rng.uniform(y0 - 3, y1 + 3, n_cars),
            rng.uniform(-math.pi, math.pi, n_cars),
        )
    )
    world.reset(poses)
    return world


@pytest.mark.parametrize("fov", [2.0 * math.pi, 1.5])
@pytest.mark.parametrize("seed", range(6))
def test_compiled_lidar_matches_lidar_scan(seed, fov):
    world = _scattered_world(seed)
    idx = np.arange(world.n)
    got = world.lidar(idx, 32, 50.0, fov)
    want = lidar_scan(
        world.states[:, :2],
        world.states[:, 2],
        32,
        50.0,
        world.obstacles,
        world.corners[world.present],
        fov=fov,
    )
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)
    assert (got < 50.0).any()  # something was hit


@pytest.mark.parametrize("seed", range(20))
def test_compiled_collision_checks_match_the_obstacle_set(seed):
    world = _scattered_world(seed, n_cars=6)
    hit_obs, oob, hit_car = world.collision_report()
    corners = footprint_corners(world.states[:, :3], world.length, world.width)
    np.testing.assert_array_equal(hit_obs, world.obstacles.rects_hit_obstacles(corners))
    np.testing.assert_array_equal(oob, world.obstacles.rects_out_of_bounds(corners))
    np.testing.assert_array_equal(hit_car, rect_pairs_overlap(corners).any(axis=1))


def test_compiled_collision_checks_on_many_near_contacts():
    # Cars packed densely: many touching / overlapping / separated pairs and obstacle contacts.
    rng = np.random.default_rng(0)
    sc = procedural_scenario(4, 20, seed=1)
    world = World(sc)
    agree = 0
    for _ in range(300):
        x0, y0, x1, y1 = sc.bounds
        centre = rng.uniform((x0, y0), (x1, y1))
        poses = np.column_stack(
            (centre + rng.normal(0.0, 2.5, (4, 2)), rng.uniform(-math.pi, math.pi, 4))
        )
        world.reset(poses)
        corners = footprint_corners(poses, world.length, world.width)
        got = np.column_stack(world.collision_report())
        want = np.column_stack(
            (
                world.obstacles.rects_hit_obstacles(corners),
                world.obstacles.rects_out_of_bounds(corners),
                rect_pairs_overlap(corners).any(axis=1),
            )
        )
        np.testing.assert_array_equal(got, want)
        agree += int(got[:, 2].any())
    assert agree > 50  # the car-car test really was exercised
