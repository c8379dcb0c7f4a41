"""AgileRL: IPPO through make_multi_agent_vect_envs, with AgileRL's own trainer and its
get_action / learn loop. AgileRL pads a finished car with NaN, which turns its loss into NaN;
``FixedAgents`` keeps finished cars in the dicts (frozen, zero reward), and the loss is finite."""

from __future__ import annotations

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("agilerl")

from agilerl.algorithms.ippo import IPPO  # noqa: E402
from agilerl.training.train_multi_agent_on_policy import train_multi_agent_on_policy  # noqa: E402
from agilerl.utils.utils import make_multi_agent_vect_envs  # noqa: E402

import dsbp_env  # noqa: E402
from agents.marl.fixed_agents import FixedAgents  # noqa: E402

ENV = {"scenario": "intersection", "max_steps": 60}
N_ENVS = 2
STEPS = 120  # vector steps per learn: two 60-step episodes per env


def _vec_env(wrappers=None):
    return make_multi_agent_vect_envs(
        dsbp_env.parallel_env, num_envs=N_ENVS, extra_wrappers=wrappers, **ENV
    )


def _ippo(env) -> IPPO:
    torch.manual_seed(0)  # IPPO samples its actions with torch
    agents = env.possible_agents
    return IPPO(
        observation_spaces=[env.single_observation_space(a) for a in agents],
        action_spaces=[env.single_action_space(a) for a in agents],
        agent_ids=agents,
        learn_step=128,
        batch_size=64,
        update_epochs=1,
    )


def _collect_and_learn(env, algo: IPPO, steps: int) -> tuple[dict, int, int]:
    """AgileRL's on-policy loop (as in its trainer): ``steps`` vector steps, then ``learn``.

    Returns the losses, the NaN rewards seen, and the car-steps of cars that had finished while
    others in their env still drove.
    """
    agents = algo.agent_ids
    obs, info = env.reset(seed=0)
    buf = {k: {a: [] for a in agents} for k in ("s", "a", "lp", "r", "d", "v")}
    done = {a: np.zeros(N_ENVS) for a in agents}
    nan_rewards = after_finish = 0
    for _ in range(steps):
        prev = np.array([done[a] for a in agents])
        after_finish += int(((prev == 1) & ~(prev == 1).all(0)[None, :]).sum())
        action, log_prob, _, value = algo.get_action(obs=obs, infos=info)
        clipped = {
            a: np.clip(x, env.single_action_space(a).low, env.single_action_space(a).high)
            for a, x in action.items()
        }
        next_obs, reward, term, trunc, info = env.step(clipped)
        for a in obs:
            for key, item in (
                ("s", obs[a]),
                ("a", action[a]),
                ("lp", log_prob[a]),
                ("r", reward[a]),
                ("d", done[a]),
                ("v", value[a]),
            ):
                buf[key][a].append(item)
            nan_rewards += int(np.isnan(np.asarray(reward[a], dtype=float)).sum())
        done = {
            a: np.logical_or(np.nan_to_num(term[a]), np.nan_to_num(trunc[a])).astype(float)
            for a in term
        }
        obs = next_obs
    loss = algo.learn((buf["s"], buf["a"], buf["lp"], buf["r"], buf["d"], buf["v"], obs, done))
    return loss, nan_rewards, after_finish


def _finite_weights(algo: IPPO) -> bool:
    return all(
        bool(np.isfinite(p.detach().numpy()).all())
        for actor in algo.actors.values()
        for p in actor.parameters()
    )


def test_ippo_trainer_runs_on_the_vector_env() -> None:
    env = _vec_env([FixedAgents])
    try:
        algo = _ippo(env)
        pop, fitness = train_multi_agent_on_policy(
            env, "dsbp", "IPPO", [algo], max_steps=512, evo_steps=256, eval_loop=1, verbose=False
        )
        assert len(fitness) == 1 and math.isfinite(fitness[0])
        assert pop[0].steps >= 512
        assert _finite_weights(pop[0])
    finally:
        env.close()


def test_fixed_agents_keep_the_ippo_loss_finite() -> None:
    env = _vec_env([FixedAgents])
    try:
        algo = _ippo(env)
        loss, nan_rewards, after_finish = _collect_and_learn(env, algo, STEPS)
        assert after_finish > 0  # finished cars rode along with frozen entries
        assert nan_rewards == 0
        assert all(math.isfinite(v) for v in loss.values())
        assert _finite_weights(algo)
    finally:
        env.close()


def test_without_the_wrapper_agilerl_pads_finished_cars_with_nan() -> None:
    env = _vec_env()
    try:
        algo = _ippo(env)
        loss, nan_rewards, _ = _collect_and_learn(env, algo, STEPS)
        assert nan_rewards > 0  # a car finished: AgileRL filled its slot with NaN
        assert any(math.isnan(v) for v in loss.values())  # AgileRL's limitation (README)
    finally:
        env.close()
