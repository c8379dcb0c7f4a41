"""RLlib (new API stack): shared-policy PPO through ParallelPettingZooEnv, in this process and
with one remote env runner (RLlib's way of scaling sampling out over a Ray cluster)."""

from __future__ import annotations

import math

import numpy as np
import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")

from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv  # noqa: E402

from agents.marl.rllib_ppo import POLICY, DSBPMultiAgentEnv, ppo_config, train  # noqa: E402
from dsbp_env.envs.parallel import parallel_env  # noqa: E402
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec  # noqa: E402

ENV = {"scenario": "intersection", "max_steps": 60}
BATCH = 240


@pytest.fixture(scope="module")
def ray_local():
    ray.init(
        address="local",
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        _node_ip_address="127.0.0.1",
    )
    try:
        yield
    finally:
        ray.shutdown()


def _weights(algo) -> np.ndarray:
    state = algo.get_module(POLICY).get_state()
    return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in state.values()])


@pytest.mark.parametrize("runners", [0, 1])
def test_shared_policy_ppo_trains_two_iterations(ray_local, runners: int) -> None:
    config = ppo_config(
        ENV,
        num_env_runners=runners,
        seed=0,
        train_batch_size=BATCH,
        minibatch_size=120,
        num_epochs=1,
    )
    algo, rows = train(config, 2)
    try:
        before = _weights(algo)
        assert [r["iteration"] for r in rows] == [1.0, 2.0]
        assert rows[1]["env_steps"] >= 2 * BATCH  # every car's steps count (4 cars)
        assert all(math.isfinite(r["total_loss"]) for r in rows)
        assert math.isfinite(rows[1]["episode_return_mean"])  # episodes of 60 steps finished
        algo.train()
        assert not np.array_equal(before, _weights(algo))  # the shared policy learns
        assert set(algo.config.policies) == {POLICY}
        if runners:
            assert algo.env_runner_group.num_healthy_remote_workers() == 1
    finally:
        algo.stop()


def _wall_and_lane() -> Scenario:
    """car_0 faces the left boundary 8 m away (it crashes on step 8 at 5 m/s); car_1 drives."""
    return Scenario(
        name="wall_and_lane",
        bounds=(0.0, 0.0, 100.0, 100.0),
        obstacles=(),
        vehicles=(
            VehicleSpec(start=(8.0, 80.0, math.pi), goal=(60.0, 80.0)),
            VehicleSpec(start=(20.0, 20.0, 0.0), goal=(90.0, 20.0)),
        ),
    )


def _drive_to_the_end(env) -> tuple[dict, dict]:
    par = env.par_env
    env.reset(seed=0)
    for _ in range(8):
        actions = {
            a: par.unwrapped.action_type.from_physical([0.0, 5.0], par.possible_agents.index(a))
            for a in par.agents
        }
        _, _, terms, truncs, _ = env.step(actions)
    return terms, truncs


def test_episode_ends_when_the_last_cars_end_for_different_reasons() -> None:
    config = {"scenario": _wall_and_lane(), "max_steps": 8}  # car_0 crashes as time runs out
    terms, truncs = _drive_to_the_end(DSBPMultiAgentEnv(config))
    assert terms["car_0"] and truncs["car_1"]
    assert truncs["__all__"] and not terms["__all__"]  # the episode is over
    stock_terms, stock_truncs = _drive_to_the_end(ParallelPettingZooEnv(parallel_env(**config)))
    assert not stock_terms["__all__"] and not stock_truncs["__all__"]  # RLlib's wrapper: neither


def test_command_line_bad_input_is_one_line(capsys) -> None:
    from agents.cli import main

    assert main(["marl", "rllib", "--scenario", "atlantis", "--iterations", "1"]) == 2
    assert "atlantis" in capsys.readouterr().err
    assert main(["marl", "rllib", "--iterations", "0"]) == 2
    assert "argument --iterations: must be an integer in [1" in capsys.readouterr().err
