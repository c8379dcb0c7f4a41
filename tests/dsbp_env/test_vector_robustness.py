"""The vector env under heavy random and wall-seeking play: finite, in-space observations."""

from __future__ import annotations

import numpy as np

import dsbp_env
from dsbp_env.geometry import beam_angles


def test_no_nan_or_inf_in_1e6_batched_agent_steps():
    # 2048 worlds x 4 cars on one procedural map, start jitter, short episodes with
    # autoresets. A quarter of the worlds play uniformly random actions, a quarter drive full
    # speed straight at whatever is ahead, a quarter full speed at full lock, and a quarter
    # seek walls: full speed, steering toward the nearest lidar return.
    b = 2048
    env = dsbp_env.vector_env(
        "procedural:4:20:3",
        num_envs=b,
        action_type="normalized",
        max_steps=40,
        start_jitter_xy=1.0,
        start_jitter_heading=0.3,
    )
    obs, infos = env.reset(seed=0)
    low, high = env.single_observation_space.low, env.single_observation_space.high
    rng = np.random.default_rng(0)
    q = b // 4
    beams = env.config.lidar_beams
    angles = np.angle(np.exp(1j * beam_angles(beams)))  # beam directions in (-pi, pi]
    agent_steps, crashes, goals = 0, 0, 0
    while agent_steps < 1_000_000:
        actions = rng.uniform(-1.0, 1.0, (b, env.n_agents, 2))
        actions[q:, :, 1] = 1.0
        actions[q : 2 * q, :, 0] = 0.0
        actions[2 * q : 3 * q, :, 0] = 1.0
        nearest = angles[obs[3 * q :, :, 9 : 9 + beams].argmin(axis=2)]
        actions[3 * q :, :, 0] = np.clip(nearest / (np.pi / 4), -1.0, 1.0)
        obs, rew, _, _, infos = env.step(actions)
        act = infos["active"]
        rows = obs[act]
        assert np.isfinite(rows).all() and np.isfinite(rew).all()
        assert ((rows >= low) & (rows <= high)).all()
        assert not obs[~act].any()
        agent_steps += int((act & ~infos["reset"][:, None]).sum())
        crashes += int((infos["collision"] > 0).sum())
        goals += int(infos["goal_reached"].sum())
    assert crashes > 1000 and goals >= 0
    state = env.state()
    assert np.isfinite(state).all() and env.observation_space.contains(obs)
