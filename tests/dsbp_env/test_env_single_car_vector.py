"""SingleCarVectorEnv: gymnasium.make_vec entry point, step-for-step equal to SyncVectorEnv."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space

import dsbp_env
from dsbp_env.envs.single_car_vector import SingleCarVectorEnv

ENV_ID = "dsbp_env/SingleCar-v0"
CASES = [
    {"scenario": "slalom", "max_steps": 20, "start_jitter_xy": 1.0},
    {"scenario": "procedural", "n_obstacles": 4, "max_steps": 20},
]


def _pair(kwargs: dict, n: int, mode: AutoresetMode):
    vec = gym.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs
    )
    sync = SyncVectorEnv(
        [lambda: gym.make(ENV_ID, **kwargs) for _ in range(n)], autoreset_mode=mode
    )
    return vec, sync


def test_make_vec_builds_the_batched_env() -> None:
    vec = gym.make_vec(
        ENV_ID, num_envs=8, vectorization_mode="vector_entry_point", scenario="slalom"
    )
    single = gym.make(ENV_ID, scenario="slalom")
    assert isinstance(vec.unwrapped, SingleCarVectorEnv) and vec.num_envs == 8
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert vec.single_observation_space == single.observation_space
    assert vec.single_action_space == single.action_space
    assert vec.observation_space == batch_space(single.observation_space, 8)
    assert vec.action_space == batch_space(single.action_space, 8)
    assert vec.spec is not None and vec.spec.id == ENV_ID


@pytest.mark.parametrize("kwargs", CASES, ids=["slalom", "procedural"])
def test_next_step_matches_sync_vector_env(kwargs: dict) -> None:
    vec, sync = _pair(kwargs, 3, AutoresetMode.NEXT_STEP)
    obs_a, info_a = vec.reset(seed=4)
    obs_b, _ = sync.reset(seed=4)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert info_a["reset"].all()
    vec.action_space.seed(0)
    episodes = 0
    for _ in range(70):
        act = vec.action_space.sample()
        a, b = vec.step(act), sync.step(act)
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        assert a[0] in vec.observation_space
        both = a[4]["_distance_to_goal"] & b[4]["_distance_to_goal"]
        np.testing.assert_array_equal(
            a[4]["distance_to_goal"][both], b[4]["distance_to_goal"][both]
        )
        episodes += int(np.sum(a[2] | a[3]))
    assert episodes >= 6  # several autoresets per world


def test_same_step_matches_sync_vector_env() -> None:
    vec, sync = _pair(CASES[0], 2, AutoresetMode.SAME_STEP)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    np.testing.assert_array_equal(vec.reset(seed=1)[0], sync.reset(seed=1)[0])
    vec.action_space.seed(1)
    ended = 0
    for _ in range(50):
        act = vec.action_space.sample()
        a, b = vec.step(act), sync.step(act)
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        done = a[2] | a[3]
        np.testing.assert_array_equal(a[4]["_final_obs"], done)
        if done.any():
            np.testing.assert_array_equal(
                a[4]["final_obs"][done], np.stack(b[4]["final_obs"][done])
            )
            ended += int(done.sum())
    assert ended >= 3


def test_gymnasium_vector_wrappers_count_episodes() -> None:
    env = gym.wrappers.vector.RecordEpisodeStatistics(
        SingleCarVectorEnv(num_envs=2, scenario="slalom", max_steps=10)
    )
    env.reset(seed=0)
    lengths = []
    for _ in range(25):
        info = env.step(np.zeros((2, 2), np.float32))[4]
        if "episode" in info:
            lengths += list(info["episode"]["l"][info["_episode"]])
    assert lengths and all(0 < n <= 10 for n in lengths)


def test_render_every_world_and_errors() -> None:
    env = SingleCarVectorEnv(num_envs=2, scenario="slalom", render_mode="rgb_array")
    env.reset(seed=0)
    frames = env.render()
    assert len(frames) == 2 and frames[0].ndim == 3 and frames[0].dtype == np.uint8
    a = env.reset(seed=np.int64(3))[0]
    np.testing.assert_array_equal(a, env.reset(seed=[3, 4])[0])
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 2\)"):
        env.step(np.zeros((3, 2)))
    env.close()
    with pytest.raises(ValueError, match="single-car scenario"):
        SingleCarVectorEnv(num_envs=2, scenario="intersection")
    assert dsbp_env.SingleCarVectorEnv is SingleCarVectorEnv


def test_max_episode_steps_caps_the_episode_like_time_limit() -> None:
    vec = gym.make_vec(
        ENV_ID,
        num_envs=2,
        vectorization_mode="vector_entry_point",
        scenario="open_field",
        max_episode_steps=7,
    )
    assert vec.unwrapped.config.max_steps == 7
    vec.reset(seed=0)
    truncs = [vec.step(np.zeros((2, 2), np.float32))[3] for _ in range(7)]
    assert not np.any(truncs[:6]) and np.all(truncs[6])
    with pytest.raises(ValueError, match="max_episode_steps"):
        SingleCarVectorEnv(num_envs=1, max_episode_steps=0)
