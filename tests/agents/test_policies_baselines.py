"""Random and naive policies: the protocol, action spaces, seeding, and naive collisions."""

from __future__ import annotations

import numpy as np
import pytest

import dsbp_env
from agents.policies import BasePolicy, NaivePolicy, Policy, RandomPolicy, policy_overlays
from agents.policies.actions import agent_indices, normalized_to_env, physical_to_env


def run_episode(env, policy, seed: int = 0) -> dict[str, dict]:
    observations, _ = env.reset(seed=seed)
    policy.reset(env, seed)
    final: dict[str, dict] = {}
    while env.agents:
        actions = policy.act(observations, env)
        assert set(actions) == set(env.agents)
        for a, act in actions.items():
            assert env.action_space(a).contains(act), (a, act)
        observations, _, term, trunc, infos = env.step(actions)
        final.update({a: infos[a] for a in infos if term[a] or trunc[a]})
    return final


@pytest.mark.parametrize("policy", [RandomPolicy(0), NaivePolicy()])
def test_protocol_and_helpers(policy: BasePolicy) -> None:
    assert isinstance(policy, Policy)
    assert policy_overlays(policy) == ()
    assert policy.env_overrides() == {}
    env = dsbp_env.parallel_env("intersection")
    obs, _ = env.reset(seed=0)
    assert set(policy(obs, env)) == set(env.agents)  # callable for record_episode


@pytest.mark.parametrize("action_type", ["physical", "normalized"])
def test_random_actions_fill_the_space_and_are_seeded(action_type: str) -> None:
    env = dsbp_env.parallel_env("intersection", action_type=action_type, max_steps=30)
    run_episode(env, RandomPolicy(1))  # contains() checked at every step
    obs, _ = env.reset(seed=0)
    a = [RandomPolicy(5).act(obs, env)["car_0"] for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
    pol = RandomPolicy()
    pol.reset(env, seed=9)
    x = np.stack([pol.act(obs, env)["car_0"] for _ in range(400)])
    pol.reset(env, seed=9)
    np.testing.assert_array_equal(pol.act(obs, env)["car_0"], x[0])
    low, high = env.action_space("car_0").low, env.action_space("car_0").high
    assert np.all(x.min(axis=0) < low + 0.05 * (high - low))
    assert np.all(x.max(axis=0) > high - 0.05 * (high - low))


def test_policies_skip_agents_that_just_finished() -> None:
    env = dsbp_env.parallel_env("intersection")
    obs, _ = env.reset(seed=0)
    env.agents = env.agents[1:]  # as after car_0 terminated: its obs is still in the dict
    for pol in (RandomPolicy(0), NaivePolicy()):
        assert set(pol.act(obs, env)) == {"car_1", "car_2", "car_3"}


@pytest.mark.parametrize("scenario", ["narrow_passage", "obstacle_rich", "intersection"])
def test_naive_collides_on_crossing_scenarios(scenario: str) -> None:
    final = run_episode(dsbp_env.parallel_env(scenario), NaivePolicy())
    kinds = {dsbp_env.collision_name(info["collision"]) for info in final.values()}
    assert "vehicle" in kinds
    assert not all(info["goal_reached"] for info in final.values())


def test_naive_reaches_the_goal_alone_and_commands_nominal_speed() -> None:
    from dsbp_env.scenarios.scenario import Scenario, VehicleSpec

    scenario = Scenario(
        "alone",
        (0.0, 0.0, 100.0, 100.0),
        (),
        (VehicleSpec(start=(20.0, 20.0, 0.0), goal=(60.0, 80.0), speed=8.0),),
    )
    env = dsbp_env.parallel_env(scenario, action_type="physical")
    obs, _ = env.reset(seed=0)
    act = NaivePolicy().act(obs, env)["car_0"]
    assert act[1] == pytest.approx(env.scenario.vehicles[0].speed)
    final = run_episode(env, NaivePolicy())
    assert final["car_0"]["goal_reached"]


def test_naive_steers_toward_the_goal_side() -> None:
    from dsbp_env.scenarios.scenario import Scenario, VehicleSpec

    scenario = Scenario(
        "turn",
        (0.0, 0.0, 100.0, 100.0),
        (),
        (
            VehicleSpec(start=(50.0, 50.0, 0.0), goal=(50.0, 90.0)),  # goal to the left
            VehicleSpec(start=(50.0, 20.0, 0.0), goal=(50.0, 5.0)),  # goal to the right
        ),
    )
    env = dsbp_env.parallel_env(scenario, action_type="physical")
    obs, _ = env.reset(seed=0)
    act = NaivePolicy().act(obs, env)
    max_steer = env.scenario.vehicles[0].params.max_steer
    assert act["car_0"][0] == pytest.approx(max_steer)  # saturated left turn
    assert act["car_1"][0] == pytest.approx(-max_steer)


def test_action_conversions_round_trip() -> None:
    phys_env = dsbp_env.parallel_env("intersection", action_type="physical")
    norm_env = dsbp_env.parallel_env("intersection", action_type="normalized")
    for env in (phys_env, norm_env):
        env.reset(seed=0)
    idx = agent_indices(norm_env, ["car_0", "car_2"])
    u = np.array([[-1.0, -1.0], [0.5, 0.0]])
    phys = normalized_to_env(phys_env, idx, u)
    np.testing.assert_allclose(phys, [[-0.6, 0.0], [0.3, 10.0]], atol=1e-6)
    np.testing.assert_allclose(physical_to_env(norm_env, idx, phys), u, atol=1e-6)
    np.testing.assert_allclose(normalized_to_env(norm_env, idx, u), u)
    with pytest.raises(ValueError, match="car_9"):
        agent_indices(norm_env, ["car_9"])


def test_naive_gain_must_be_positive() -> None:
    with pytest.raises(ValueError, match="gain"):
        NaivePolicy(gain=0.0)


def test_rollout_stats_of_the_naive_policy() -> None:
    from agents.rl.rollout import rollout_stats

    stats = rollout_stats(NaivePolicy(), "intersection", 1)
    assert stats["car_success_rate"] == 0.0 and stats["all_cars_success_rate"] == 0.0
    assert stats["collision_rate"]["vehicle"] == 1.0
    with pytest.raises(ValueError, match="episodes"):
        rollout_stats(NaivePolicy(), "intersection", 0)
