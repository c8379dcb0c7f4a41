"""agents.marl without the client libraries: importable, clear errors naming the extra, and
the FixedAgents wrapper (PettingZoo only) that keeps finished cars in the step dicts."""

from __future__ import annotations

import importlib
import importlib.util

import numpy as np
import pytest
from gymnasium.error import DependencyNotInstalled

import dsbp_env
from agents.marl.fixed_agents import FixedAgents


def test_agents_marl_imports_without_the_libraries() -> None:
    module = importlib.import_module("agents.marl")
    assert callable(module.require)
    assert module.FixedAgents is FixedAgents
    if importlib.util.find_spec("benchmarl") is None:
        with pytest.raises(DependencyNotInstalled, match=r"dsbp\[marl\]"):
            module.DSBPTask  # noqa: B018 (the lazy import is the point)


@pytest.mark.parametrize(
    ("module", "library", "extra"),
    [
        ("agents.marl.benchmarl_task", "benchmarl", "marl"),
        ("agents.marl.torchrl_vector", "torchrl.envs", "marl"),
        ("agents.marl.rllib_ppo", "ray.rllib.env.wrappers.pettingzoo_env", "rllib"),
    ],
)
def test_a_missing_library_names_its_extra(module: str, library: str, extra: str) -> None:
    try:
        importlib.import_module(library)
    except ImportError:
        pass
    else:
        pytest.skip(f"{library} is installed here")
    with pytest.raises(DependencyNotInstalled, match=rf"pip install 'dsbp\[{extra}\]'"):
        importlib.import_module(module)


def test_benchmarl_run_without_benchmarl_is_one_line(capsys) -> None:
    if importlib.util.find_spec("benchmarl") is not None:
        pytest.skip("benchmarl is installed here")
    from agents.cli import main

    assert main(["marl", "benchmarl", "--algo", "mappo", "--frames", "10"]) == 2
    assert "dsbp[marl]" in capsys.readouterr().err


def test_fixed_agents_keep_every_car_until_the_last_finishes() -> None:
    env = FixedAgents(dsbp_env.parallel_env("intersection", max_steps=60))
    env.reset(seed=2)
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(i)
    finished: dict[str, np.ndarray] = {}
    finish_step: dict[str, int] = {}
    steps = 0
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terms, truncs, infos = env.step(actions)
        steps += 1
        assert list(obs) == list(env.possible_agents) == list(infos)  # every car, every step
        for agent in env.possible_agents:
            if agent in finished:
                assert rewards[agent] == 0.0 and (terms[agent] or truncs[agent])
                np.testing.assert_array_equal(obs[agent], finished[agent])
            elif terms[agent] or truncs[agent]:
                finished[agent] = obs[agent].copy()
                finish_step[agent] = steps
    assert len(set(finish_step.values())) > 1  # cars finished at different steps
    assert set(finished) == set(env.possible_agents)
    assert not env.unwrapped.agents and steps <= 60
    obs, _ = env.reset(seed=3)  # a new episode: every car live again
    assert list(obs) == env.agents == list(env.possible_agents)
