"""The DSBP expert drives the env: goals reached without collision, valid actions, exact
prediction of its own closed loop, normalized actions and cars starting at rest."""

from __future__ import annotations

import numpy as np
import pytest

from agents.expert import DSBPExpert
from agents.expert.rollout import run_episode
from dsbp_env.envs.parallel import parallel_env


def _drive(env, expert, seed):
    """Run one episode, checking every action; returns (actions seen, real states per step)."""
    observations, _ = env.reset(seed=seed)
    expert.reset(env, seed)
    states = [env.world.states.copy()]
    alive = [env.world.alive.copy()]
    while env.agents:
        actions = expert.act(observations, env)
        assert set(actions) == set(env.agents)
        for agent, a in actions.items():
            space = env.action_space(agent)
            assert a.shape == (2,) and a.dtype == np.float32
            assert np.all(np.isfinite(a))
            assert space.contains(a), (agent, a, space)
        observations, *_ = env.step(actions)
        states.append(env.world.states.copy())
        alive.append(env.world.alive.copy())
    return np.stack(states), np.stack(alive)


@pytest.mark.parametrize("seed", range(5))
def test_narrow_passage_all_cars_reach_goals(seed: int) -> None:
    env = parallel_env("narrow_passage")
    expert = DSBPExpert()
    states, alive = _drive(env, expert, seed)
    world = env.world
    assert world.finished.all(), f"seed {seed}: cars at goal {world.finished}"
    assert not world.crashed.any()
    assert expert.stats["decisions"] == states.shape[0] - 1
    # the verified prediction is what the env did: no drift, no replan
    pred = expert._prediction
    assert pred is not None and pred.success
    k = min(pred.steps, states.shape[0] - 1)
    both = pred.alive[: k + 1] & alive[: k + 1]
    np.testing.assert_allclose(pred.states[: k + 1][both], states[: k + 1][both], atol=1e-9)
    assert expert.stats["replans"] == 0


def test_normalized_actions_and_start_at_rest() -> None:
    env = parallel_env("obstacle_rich", action_type="normalized", start_speed="zero")
    expert = DSBPExpert()
    states, _ = _drive(env, expert, 3)
    assert np.all(states[0, :, 3] == 0.0)  # the cars really started at rest
    world = env.world
    assert world.finished.all() and not world.crashed.any()
    for tt in expert.trajectories.values():  # every timing starts from rest
        assert tt.v_knots[0] == pytest.approx(0.0, abs=1e-9)


def test_rollout_outcome_fields() -> None:
    env = parallel_env("narrow_passage")
    out = run_episode(env, DSBPExpert(), 0)
    assert out.success and out.n_cars == 2 and out.cars_at_goal == 2
    assert out.collisions == {"obstacle": 0, "vehicle": 0, "boundary": 0}
    assert 5.0 < out.makespan < 20.0
    assert out.decisions == out.steps > 0 and out.ms_per_decision > 0
