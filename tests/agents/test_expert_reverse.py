"""The DSBP expert tracks reverse segments: cars facing a wall back out and reach their goals."""

from __future__ import annotations

import numpy as np
import pytest

from agents.expert import DSBPExpert
from dsbp_env.envs.parallel import parallel_env
from planners.experiments.benchmark_set import make_instance


@pytest.mark.parametrize("goal_policy", ["leave", "park"])
def test_expert_backs_two_cars_out_of_their_bays_to_their_goals(goal_policy):
    sc = make_instance("wall_reverse", 1)  # each car faces its bay's wall 3-5 m away
    env = parallel_env(sc, start_speed="zero", goal_policy=goal_policy, max_steps=600)
    expert = DSBPExpert()
    observations, _ = env.reset(seed=1)
    expert.reset(env, 1)
    plans = expert.outcome.result.plans
    assert all(p.path_result.path.states[1, 3] < 0.0 for p in plans)  # both start backwards
    low_v = np.zeros(env.world.n)
    while env.agents:
        actions = expert.act(observations, env)
        for agent, a in actions.items():
            assert env.action_space(agent).contains(a)
        observations, *_ = env.step(actions)
        low_v = np.minimum(low_v, env.world.states[:, 3])
    world = env.world
    assert world.finished.all() and not world.crashed.any(), world.collision
    assert np.all(low_v <= -1.0)  # both really drove backwards
    assert np.all(low_v >= -sc.vehicles[0].params.max_reverse_speed - 1e-9)
