"""The one episode loop: hooks see every reset and step, may replace actions, and the loop's
stats agree with the env."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import dsbp_env
from dsbp_env.episode import EpisodeHook, RecordFrames, episode_frames, run_episode


class _Log(EpisodeHook):
    def __init__(self) -> None:
        self.calls: list[str] = []
        self.rewards: dict[str, float] = {}

    def on_reset(self, env: Any, observations: Any, infos: Any) -> None:
        self.calls.append("reset")

    def before_act(self, env: Any, step: int) -> None:
        self.calls.append(f"act{step}")

    def on_step(
        self, env: Any, actions: Any, rewards: Any, terminations: Any, truncations: Any, infos: Any
    ) -> None:
        self.calls.append("step")
        for a, r in rewards.items():
            self.rewards[a] = self.rewards.get(a, 0.0) + r

    def on_end(self, env: Any, stats: Any) -> None:
        self.calls.append("end")


class _Brake(EpisodeHook):
    def on_actions(self, env: Any, observations: Any, actions: Any) -> Any:
        return {a: np.array([0.0, -1.0]) for a in actions}  # steer 0, slowest speed


def _straight(observations: Any, env: Any) -> dict[str, np.ndarray]:
    return {a: np.array([0.0, 0.5]) for a in observations}


def test_hooks_see_every_step_in_order_and_the_stats_match() -> None:
    env = dsbp_env.parallel_env("intersection", max_steps=20)
    log = _Log()
    stats = run_episode(env, _straight, seed=3, hooks=[log])
    assert log.calls[0] == "reset" and log.calls[-1] == "end"
    assert log.calls[1:-1] == [c for k in range(stats.steps) for c in (f"act{k}", "step")]
    assert stats.steps == stats.decisions == 20 and stats.seed == 3
    assert stats.returns == pytest.approx(log.rewards)


def test_a_hook_may_replace_the_actions() -> None:
    env = dsbp_env.parallel_env("open_field", max_steps=10)
    fast = run_episode(env, _straight, seed=0)
    slow = run_episode(env, _straight, seed=0, hooks=[_Brake()])
    assert (
        slow.final_infos["car_0"]["distance_to_goal"]
        > fast.final_infos["car_0"]["distance_to_goal"]
    )


def test_policy_objects_are_reset_with_the_seed_and_max_steps_stops_early() -> None:
    class Policy:
        def __init__(self) -> None:
            self.seeds: list[int | None] = []

        def reset(self, env: Any, seed: int | None) -> None:
            self.seeds.append(seed)

        def act(self, observations: Any, env: Any) -> Any:
            return _straight(observations, env)

    env = dsbp_env.parallel_env("intersection")
    policy = Policy()
    stats = run_episode(env, policy, seed=5, max_steps=4)
    assert policy.seeds == [5] and stats.steps == 4 and env.agents
    with pytest.raises(ValueError, match="max_steps must be None or an int >= 0"):
        run_episode(env, Policy(), seed=5, max_steps=-1)
    with pytest.raises(TypeError, match="policy must have act"):
        run_episode(env, 3, seed=5)


def test_frames_are_the_start_and_one_per_step() -> None:
    env = dsbp_env.parallel_env(
        "intersection", max_steps=5, render_mode="rgb_array", render_width=64, render_height=64
    )
    record = RecordFrames()
    stats = run_episode(env, _straight, seed=0, hooks=[record])
    assert len(record.frames) == stats.steps + 1 == 6
    assert record.frames[0].shape == (64, 64, 3)
    streamed = list(episode_frames(env, _straight, seed=0))
    assert all(np.array_equal(a, b) for a, b in zip(streamed, record.frames, strict=True))
