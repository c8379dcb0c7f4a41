"""goal_policy="park": a car at its goal stays there, at rest, as a static obstacle."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from helpers.env_scenarios import car, scenario
from test_vector_env import _run_equivalence

import dsbp_env
from dsbp_env.errors import ConfigError
from dsbp_env.geometry import footprint_corners


def queue_scenario():
    """car_0 parks at x = 60 in the lane; car_1 behind it drives through that spot to x = 95."""
    return scenario(
        car(45.0, 50.0, goal=(60.0, 50.0), radius=1.0, speed=5.0),
        car(20.0, 50.0, goal=(95.0, 50.0), radius=2.0, speed=5.0),
    )


def _drive_straight(goal_policy, speed=5.0, **config):
    env = dsbp_env.parallel_env(
        queue_scenario(), goal_policy=goal_policy, action_type="physical", **config
    )
    env.reset(seed=0)
    last = {}
    while env.agents:
        _, _, term, _, infos = env.step({a: np.array([0.0, speed]) for a in env.agents})
        last.update({a: infos[a] for a in infos if term[a]})
    return env, last


def test_leave_succeeds_where_park_collides_with_the_parked_car():
    _, leave = _drive_straight("leave")
    assert leave["car_0"]["goal_reached"] and leave["car_1"]["goal_reached"]
    env, park = _drive_straight("park")
    assert park["car_0"]["goal_reached"]
    assert not park["car_1"]["goal_reached"]
    assert env.unwrapped.collision_name(park["car_1"]["collision"]) == "vehicle"
    assert park["car_1"]["collided_with"] == 0
    world = env.world
    assert world.finished[0] and not world.alive[0]
    assert np.all(world.states[0, 3:] == 0.0)  # parked at rest


def _footprint(pose, p):
    return shapely.Polygon(footprint_corners(np.asarray(pose)[None], p.length, p.width)[0])


def test_parked_car_is_checked_exactly_at_every_substep():
    # car_1 creeps toward the parked car_0 one substep per step: the env reports the
    # collision at the first substep whose exact footprints intersect, not one later.
    env = dsbp_env.parallel_env(
        queue_scenario(),
        goal_policy="park",
        action_type="physical",
        control_period=0.02,
        substep=0.02,
        start_speed="zero",
        max_steps=5000,
    )
    env.reset(seed=0)
    world = env.world
    p = world.params
    hit_step = None
    for k in range(4000):
        acts = {a: np.array([0.0, 2.0]) for a in env.agents}
        _, _, term, _, infos = env.step(acts)
        overlap = world.finished[0] and _footprint(world.states[1, :3], p[1]).intersects(
            _footprint(world.states[0, :3], p[0])
        )
        if term.get("car_1"):
            hit_step = k
            assert overlap, "collision reported without an exact overlap"
            assert infos["car_1"]["collided_with"] == 0
            break
        assert not overlap, f"exact overlap at step {k} not reported"
    assert hit_step is not None


def test_parked_car_is_seen_by_lidar_neighbors_and_state():
    env = dsbp_env.parallel_env(
        queue_scenario(),
        goal_policy="park",
        action_type="physical",
        lidar_beams=8,
        k_nearest=1,
        observations=("lidar", "neighbors"),
    )
    env.reset(seed=0)
    while env.agents and not env.world.finished[0]:
        env.step({a: np.array([0.0, 5.0]) for a in env.agents})
    assert env.world.finished[0]
    obs, _, _, _, _ = env.step({"car_1": np.array([0.0, 0.0])})
    obs_1 = obs["car_1"]
    x0, x1 = env.world.states[0, 0], env.world.states[1, 0]
    gap = x0 - 2.25 - x1  # from car_1's centre to the parked car's rear [m]
    assert obs_1[0] == pytest.approx(gap, abs=0.05)  # beam 0 (ahead) hits the parked car
    dx, present = obs_1[8], obs_1[8 + 6]
    assert present == 1.0 and dx == pytest.approx(x0 - x1, abs=1e-4)
    v1 = env.world.states[1, 3]
    assert obs_1[8 + 4] == pytest.approx(-v1, abs=1e-4)  # relative velocity: it is at rest
    state = env.state().reshape(-1)[:26].reshape(2, 13)
    assert state[0, 4:7].tolist() == [0.0, 0.0, 0.0]  # v_x, v_y, r
    assert state[0, 10:].tolist() == [0.0, 0.0, 1.0]  # alive, crashed, finished
    # under "leave" the same car has left: nothing ahead of car_1 but the bounds
    env = dsbp_env.parallel_env(
        queue_scenario(),
        goal_policy="leave",
        action_type="physical",
        lidar_beams=8,
        k_nearest=1,
        observations=("lidar", "neighbors"),
    )
    env.reset(seed=0)
    while not env.world.finished[0]:
        obs, *_ = env.step({a: np.array([0.0, 5.0]) for a in env.agents})
    assert obs["car_1"][0] > gap + 10.0 and obs["car_1"][8 + 6] == 0.0


def test_vector_env_equals_parallel_envs_with_park():
    sc = scenario(
        car(40.0, 50.0, goal=(52.0, 50.0), radius=5.0, speed=5.0),
        car(20.0, 50.0, goal=(40.0, 50.0), radius=5.0, speed=5.0),
        car(40.0, 30.0, goal=(52.0, 30.0), radius=5.0, speed=5.0),
        car(20.0, 30.0, goal=(70.0, 30.0), radius=5.0, speed=5.0),
    )
    episodes = _run_equivalence(
        sc, 3, 160, action_type="normalized", max_steps=40, goal_policy="park", start_jitter_xy=0.5
    )
    assert episodes >= 3
    venv = dsbp_env.vector_env(sc, num_envs=1, goal_policy="park")
    assert venv.core.park


def test_goal_policy_is_checked():
    with pytest.raises(ConfigError, match="goal_policy"):
        dsbp_env.parallel_env("intersection", goal_policy="stay")
    assert math.isclose(dsbp_env.EnvConfig().control_period, 0.1)
    assert dsbp_env.EnvConfig().goal_policy == "leave"
