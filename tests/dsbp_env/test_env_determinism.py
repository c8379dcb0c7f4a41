"""Full-episode determinism and numerical robustness of DSBPParallelEnv."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.env_scenarios import many_cars_scenario

import dsbp_env


def record_episode(env, seed: int, action_seed: int, max_steps: int = 400):
    """(observations, rewards, terminations, truncations, infos) of every step of one episode."""
    rng = np.random.default_rng(action_seed)
    obs, infos = env.reset(seed=seed)
    trace = [(obs, infos)]
    for _ in range(max_steps):
        if not env.agents:
            break
        actions = {a: rng.uniform(-1.0, 1.0, 2) for a in env.agents}
        trace.append(env.step(actions))
    return trace


def assert_identical(t1, t2):
    assert len(t1) == len(t2)
    for step1, step2 in zip(t1, t2, strict=True):
        obs1, obs2 = step1[0], step2[0]
        assert obs1.keys() == obs2.keys()
        for a in obs1:
            assert obs1[a].dtype == obs2[a].dtype
            assert obs1[a].tobytes() == obs2[a].tobytes()  # bit-identical
        for d1, d2 in zip(step1[1:], step2[1:], strict=True):
            assert d1 == d2  # rewards, terminations, truncations, infos (exact floats)


@pytest.mark.parametrize(
    ("scenario", "config"),
    [
        ("intersection", {"action_type": "normalized"}),
        (
            "procedural",
            {
                "n_vehicles": 3,
                "n_obstacles": 8,
                "start_jitter_xy": 0.5,
                "start_jitter_heading": 0.05,
                "action_type": "normalized",
            },
        ),
    ],
)
def test_same_seed_and_actions_give_bit_identical_episodes(scenario, config):
    t1 = record_episode(dsbp_env.parallel_env(scenario, **config), seed=7, action_seed=1)
    t2 = record_episode(dsbp_env.parallel_env(scenario, **config), seed=7, action_seed=1)
    assert len(t1) > 5
    assert_identical(t1, t2)
    # and a reused env replays the same episode after reset(seed=...)
    env = dsbp_env.parallel_env(scenario, **config)
    record_episode(env, seed=3, action_seed=2)
    assert_identical(record_episode(env, seed=7, action_seed=1), t1)


def test_different_seeds_differ_for_drawn_scenarios():
    cfg = {"n_vehicles": 2, "n_obstacles": 4}
    env = dsbp_env.parallel_env("procedural", **cfg)
    t1 = record_episode(env, seed=1, action_seed=0, max_steps=3)
    t2 = record_episode(env, seed=2, action_seed=0, max_steps=3)
    assert t1[0][0]["car_0"].tobytes() != t2[0][0]["car_0"].tobytes()


def test_no_nan_in_1e5_random_agent_steps():
    # 64 cars on a grid with obstacles, random normalized actions (20% full lock + full brake),
    # wrecks remain: 10^5 agent-steps (live agents only) in a few thousand batched env steps.
    env = dsbp_env.parallel_env(many_cars_scenario(8, 8), action_type="normalized", max_steps=60)
    rng = np.random.default_rng(0)
    agent_steps, episode = 0, 0
    lows = env.observation_space("car_0").low
    highs = env.observation_space("car_0").high
    while agent_steps < 100_000:
        obs, _ = env.reset(seed=episode)
        episode += 1
        while env.agents and agent_steps < 100_000:
            u = rng.uniform(-1.0, 1.0, (len(env.agents), 2))
            u[rng.random(len(env.agents)) < 0.2] = np.array([1.0, -1.0])  # lock + stop
            obs, rew, _, _, _ = env.step(dict(zip(env.agents, u, strict=True)))
            agent_steps += len(obs)
            block = np.stack(list(obs.values()))
            assert np.isfinite(block).all()
            assert (block >= lows).all() and (block <= highs).all()
            assert np.isfinite(list(rew.values())).all()
        assert np.isfinite(env.world.states).all()
    assert episode >= 2
