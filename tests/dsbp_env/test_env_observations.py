"""Observation parts against hand-computed ego-frame values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.env_scenarios import car, scenario

import dsbp_env


def two_car_env(**config):
    # car_0 at (50, 50) heading north at 10 m/s, goal straight ahead at (50, 90);
    # car_1 at (60, 50) heading east at 10 m/s, goal at (60, 20) (to its right).
    sc = scenario(
        car(50.0, 50.0, math.pi / 2, goal=(50.0, 90.0)),
        car(60.0, 50.0, 0.0, goal=(60.0, 20.0)),
        bounds=(0.0, 0.0, 100.0, 100.0),
    )
    return dsbp_env.parallel_env(sc, lidar_range=60.0, **config)


def test_default_layout_and_hand_computed_values():
    env = two_car_env()
    obs, _ = env.reset(seed=0)
    o0, o1 = obs["car_0"], obs["car_1"]
    assert o0.shape == (6 + 3 + 32 + 21,) and o0.dtype == np.float32
    # ego: v_x, v_y, r, cos, sin, steer
    np.testing.assert_allclose(o0[:6], [10.0, 0.0, 0.0, 0.0, 1.0, 0.0], atol=1e-6)
    # goal: 40 m straight ahead / 30 m to the right
    np.testing.assert_allclose(o0[6:9], [40.0, 1.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(o1[6:9], [30.0, 0.0, -1.0], atol=1e-5)
    lidar0 = o0[9:41]
    assert lidar0[0] == pytest.approx(50.0)  # north wall at y = 100
    assert lidar0[24] == pytest.approx(60.0 - 2.25 - 50.0, abs=1e-4)  # car_1's rear, to the east
    assert lidar0[8] == pytest.approx(50.0)  # west wall at x = 0 (beam 8 = +90 deg)
    # neighbors: car_1 is 10 m to the right, heading -90 deg relative, relative velocity
    # (10, -10) world = (-10, -10) in car_0's frame (x north, y west).
    np.testing.assert_allclose(o0[41:48], [0.0, -10.0, 0.0, -1.0, -10.0, -10.0, 1.0], atol=1e-5)
    np.testing.assert_array_equal(o0[48:], np.zeros(14))  # empty slots
    np.testing.assert_allclose(o1[41:48], [-10.0, 0.0, 0.0, 1.0, -10.0, 10.0, 1.0], atol=1e-5)


def test_parts_can_be_switched_and_reordered():
    env = two_car_env(observations=("lidar", "ego"), lidar_beams=8)
    obs, _ = env.reset(seed=0)
    assert obs["car_0"].shape == (8 + 6,)
    np.testing.assert_allclose(obs["car_0"][8:], [10.0, 0.0, 0.0, 0.0, 1.0, 0.0], atol=1e-6)
    env = two_car_env(observations=("neighbors",), k_nearest=1)
    assert env.observation_space("car_0").shape == (7,)
    table = env.unwrapped.observation_table()
    assert "car0_dx" in table and "| m |" in table


def test_lidar_field_of_view_and_beams():
    env = two_car_env(observations=("lidar",), lidar_beams=3, lidar_fov=math.pi)
    obs, _ = env.reset(seed=0)
    # beams at -90, 0, +90 deg from north: east (car_1 at 7.75 m), north wall, west wall
    np.testing.assert_allclose(obs["car_0"], [7.75, 50.0, 50.0], atol=1e-4)


def test_normalized_observations_stay_in_their_box():
    env = two_car_env(normalize_observations=True)
    obs, _ = env.reset(seed=0)
    space = env.observation_space("car_0")
    assert space.contains(obs["car_0"])
    assert obs["car_0"][0] == pytest.approx(10.0 / 20.0)  # v_x / max_speed
    assert obs["car_0"][9] == pytest.approx(50.0 / 60.0)  # lidar / range
    assert space.high[9] == pytest.approx(1.0)


def test_finished_car_is_not_seen_and_wreck_is():
    sc = scenario(
        car(50.0, 50.0, 0.0, goal=(52.0, 50.0), radius=5.0),
        car(50.0, 80.0, 0.0, goal=(95.0, 80.0)),
        car(8.0, 20.0, math.pi, goal=(95.0, 20.0)),  # crashes into x = 0
        bounds=(0.0, 0.0, 100.0, 100.0),
    )
    env = dsbp_env.parallel_env(sc, k_nearest=2)
    env.reset(seed=0)
    obs, _, term, _, infos = env.step({})
    assert term["car_0"] and infos["car_0"]["goal_reached"]
    while "car_2" in env.agents:
        obs, _, term, _, infos = env.step({})
    assert dsbp_env.collision_name(infos["car_2"]["collision"]) == "boundary"
    o1 = obs["car_1"]
    # car_1 sees only car_2's wreck (car_0 left the world): slot 0 present, slot 1 empty
    assert o1[41 + 6] == 1.0 and o1[48 + 6] == 0.0
    wreck = env.world.states[2, :2]
    ego = env.world.states[1, :2]
    assert o1[41] == pytest.approx(wreck[0] - ego[0], abs=1e-4)
    assert o1[42] == pytest.approx(wreck[1] - ego[1], abs=1e-4)
