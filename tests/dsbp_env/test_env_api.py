"""PettingZoo and Gymnasium conformance of the environments."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test

import dsbp_env


@pytest.mark.parametrize("scenario", ["intersection", "obstacle_rich", "narrow_passage"])
def test_parallel_api(scenario):
    parallel_api_test(dsbp_env.parallel_env(scenario), num_cycles=200)


def test_parallel_api_procedural_normalized():
    env = dsbp_env.parallel_env(
        "procedural",
        n_vehicles=3,
        n_obstacles=6,
        action_type="normalized",
        normalize_observations=True,
    )
    parallel_api_test(env, num_cycles=100)


def test_parallel_seed_test():
    parallel_seed_test(lambda: dsbp_env.parallel_env("intersection", start_jitter_xy=0.5))
    parallel_seed_test(lambda: dsbp_env.parallel_env("procedural", n_vehicles=3, n_obstacles=5))


def test_aec_api():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(dsbp_env.env("intersection"), num_cycles=100)


def test_render_test_on_the_aec_env():
    render_test(lambda render_mode: dsbp_env.env("obstacle_rich", render_mode=render_mode))


def test_metadata_agents_and_spaces():
    env = dsbp_env.parallel_env("intersection")
    assert env.metadata == {
        "render_modes": ["human", "rgb_array"],
        "name": "dsbp_v1",
        "render_fps": 10,
        "is_parallelizable": True,
    }
    assert env.possible_agents == ["car_0", "car_1", "car_2", "car_3"]
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
    assert env.observation_space("car_0") is not env.observation_space("car_1")
    assert env.observation_space("car_0").shape == (6 + 3 + 32 + 7 * 3,)
    assert env.observation_space("car_0").dtype == np.float32
    obs, _ = env.reset(seed=0)
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    assert dsbp_env.raw_env("intersection").unwrapped is not None
    assert dsbp_env.env("intersection").unwrapped.metadata["name"] == "dsbp_v1"


def test_single_car_env_passes_check_env():
    env = gymnasium.make("dsbp_env/SingleCar-v0", scenario="slalom")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped)
    env = dsbp_env.SingleCarEnv("maze", render_mode="rgb_array", action_type="normalized")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env)
    obs, info = env.reset(seed=0)
    assert obs.shape == (6 + 3 + 32,) and info["goal_reached"] is False
    frame = env.render()
    assert frame.shape == (600, 600, 3) and frame.dtype == np.uint8


def test_single_car_env_episode_and_shared_rng():
    env = gymnasium.make("dsbp_env/SingleCar-v0", scenario="open_field", max_steps=20)
    env.reset(seed=0)
    assert env.unwrapped.parallel.np_random is env.unwrapped.np_random
    done, steps = False, 0
    while not done:
        _obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert isinstance(reward, float) and set(info) == set(dsbp_env.INFO_KEYS) == {
            "collision",
            "collided_with",
            "goal_reached",
            "distance_to_goal",
            "reward_progress",
            "reward_goal",
            "reward_collision",
            "reward_time",
        }
        done = terminated or truncated
        steps += 1
    assert steps <= 20


def test_render_fps_follows_the_control_period():
    env = dsbp_env.parallel_env("intersection", control_period=0.2, substep=0.05)
    assert env.metadata["render_fps"] == 5
    assert dsbp_env.parallel_env.__doc__ and "DSBPParallelEnv" in dsbp_env.parallel_env.__doc__


def test_supersuit_black_death_vector_env():
    ss = pytest.importorskip("supersuit")
    env = dsbp_env.parallel_env("intersection", action_type="normalized", max_steps=20)
    venv = ss.pettingzoo_env_to_vec_env_v1(ss.black_death_v3(env))
    venv = ss.concat_vec_envs_v1(venv, 1, num_cpus=0, base_class="stable_baselines3")
    obs = venv.reset()
    assert obs.shape == (4, 62)
    dones = 0
    for _ in range(45):
        obs, rew, done, _ = venv.step(np.zeros((4, 2)))
        dones += int(done.sum())
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
    assert dones >= 4  # every car's episode ended at least once (max_steps = 20)
