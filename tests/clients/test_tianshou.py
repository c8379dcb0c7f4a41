"""Tianshou: its PettingZoo (AEC) wrapper and a Collector. The wrapper reports the episode as
over when the FIRST car ends (documented in the README)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("tianshou")

from tianshou.algorithm.algorithm_base import RandomActionPolicy
from tianshou.algorithm.multiagent.marl import MultiAgentPolicy
from tianshou.data import Collector, VectorReplayBuffer
from tianshou.env import DummyVectorEnv, PettingZooEnv

import dsbp_env


def _make() -> PettingZooEnv:
    return PettingZooEnv(dsbp_env.env("intersection", max_steps=100))


def test_collector_gathers_episodes_of_every_car() -> None:
    env = _make()
    policy = MultiAgentPolicy({a: RandomActionPolicy(env.action_space) for a in env.agents})
    policy.agent_idx = env.agent_idx  # read by MultiAgentPolicy.forward for the reward column
    buffer = VectorReplayBuffer(2000, 2)
    collector = Collector(policy, DummyVectorEnv([_make, _make]), buffer)
    collector.reset()
    stats = collector.collect(n_episode=4, reset_before_collect=True)
    assert stats.n_collected_episodes == 4
    assert stats.returns.shape == (4, 4)  # one return per car
    assert np.isfinite(stats.returns).all()
    assert len(buffer) == stats.n_collected_steps
    stored = buffer[buffer.sample_indices(0)]
    assert set(stored.obs.agent_id.tolist()) == set(env.agents)  # every car acted


def test_the_episode_ends_when_the_first_car_ends() -> None:
    env = _make()
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(4 * 100):
        _, _, term, trunc, _ = env.step(rng.uniform(env.action_space.low, env.action_space.high))
        if term or trunc:
            break
    assert term or trunc
    aec = env.env
    driving = [a for a in aec.agents if not (aec.terminations[a] or aec.truncations[a])]
    assert driving  # cars were still driving when Tianshou reported the end
    env.close()
