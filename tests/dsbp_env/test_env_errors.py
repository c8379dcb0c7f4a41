"""Every bad input of the environments raises a clear error naming the offending thing."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.env_scenarios import car, head_on_scenario, scenario, wreck_scenario

import dsbp_env
from dsbp_env.envs.config import EnvConfig
from dsbp_env.errors import ScenarioError


@pytest.fixture
def env():
    e = dsbp_env.parallel_env(head_on_scenario())
    e.reset(seed=0)
    return e


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_names_the_agent(env, bad):
    with pytest.raises(ValueError, match=r"car_1.*not finite"):
        env.step({"car_0": np.array([0.0, 5.0]), "car_1": np.array([bad, 5.0])})


def test_wrong_shape_action_names_the_agent(env):
    with pytest.raises(ValueError, match=r"car_0.*shape \(2,\)"):
        env.step({"car_0": np.array([0.0, 5.0, 1.0])})
    with pytest.raises(ValueError, match=r"car_1.*shape"):
        env.step({"car_0": [0.0, 1.0], "car_1": "fast"})


def test_unknown_agent_action(env):
    with pytest.raises(ValueError, match="unknown agent 'car_7'"):
        env.step({"car_7": np.zeros(2)})
    with pytest.raises(ValueError, match="unknown agent"):
        env.action_space("bus_0")


def test_action_for_a_dead_agent_names_it_under_strict_actions():
    env = dsbp_env.parallel_env(wreck_scenario(), strict_actions=True)
    env.reset(seed=0)
    while "car_0" in env.agents:
        env.step({})
    assert env.agents == ["car_1"]
    with pytest.raises(ValueError, match=r"car_0.*no longer alive"):
        env.step({"car_0": np.zeros(2), "car_1": np.zeros(2)})


def test_action_for_an_unknown_agent_names_it_even_when_not_strict():
    env = dsbp_env.parallel_env(wreck_scenario())
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"unknown agent 'car_9'"):
        env.step({"car_9": np.zeros(2)})


def test_unknown_config_key():
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['lidar_beam'\]"):
        dsbp_env.parallel_env("intersection", lidar_beam=16)
    with pytest.raises(ValueError, match="unknown key"):
        EnvConfig.from_dict({"control_period": 0.1, "colour": "red"})


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("control_period", 0.07, "whole multiple"),
        ("substep", -0.1, r"in \[0.0001, 60\], got -0.1"),
        ("action_type", "torque", "action_type"),
        ("wreck_policy", "explode", "wreck_policy"),
        ("observations", ("ego", "radar"), "radar"),
        ("observations", "ego", "tuple"),
        ("lidar_beams", 0, "lidar_beams"),
        ("max_steps", 1.5, "max_steps"),
        ("reward_goal", float("nan"), "reward_goal"),
    ],
)
def test_bad_config_values(key, value, match):
    with pytest.raises((ValueError, TypeError), match=match):
        EnvConfig(**{key: value})


def test_bad_integrator_name():
    with pytest.raises(ValueError, match="rk5"):
        dsbp_env.parallel_env("intersection", integrator="rk5")


def test_bad_scenario_name_propagates_a_clear_error():
    with pytest.raises(ScenarioError, match="unknown scenario 'crossroads'"):
        dsbp_env.parallel_env("crossroads")
    with pytest.raises(ScenarioError, match="scenario must be"):
        dsbp_env.parallel_env(42)
    with pytest.raises(ScenarioError, match="factory must return a dsbp_env"):
        dsbp_env.parallel_env(lambda rng: "maze")


def test_factory_must_keep_the_number_of_cars():
    calls = []

    def factory(rng):
        calls.append(1)
        n = 1 if len(calls) == 1 else 2
        return scenario(*[car(10.0, 20.0 + 30 * i) for i in range(n)])

    env = dsbp_env.parallel_env(factory)
    with pytest.raises(ScenarioError, match="returned 2 cars"):
        env.reset(seed=0)


def test_single_car_env_rejects_multi_car_scenarios():
    with pytest.raises(ValueError, match=r"single-car scenario.*intersection.*4 cars"):
        dsbp_env.SingleCarEnv("intersection")


def test_bad_render_mode():
    with pytest.raises(ValueError, match="render_mode"):
        dsbp_env.parallel_env("intersection", render_mode="ansi")


def test_actions_must_be_a_dict(env):
    with pytest.raises(TypeError, match="dict"):
        env.step([np.zeros(2), np.zeros(2)])


def test_scenario_object_with_a_start_inside_an_obstacle_is_rejected():
    bad = dsbp_env.Scenario(
        name="start_in_block",
        bounds=(0.0, 0.0, 50.0, 50.0),
        obstacles=(((10.0, 10.0), (20.0, 10.0), (20.0, 20.0), (10.0, 20.0)),),
        vehicles=(dsbp_env.VehicleSpec(start=(15.0, 15.0, 0.0), goal=(40.0, 40.0)),),
    )
    with pytest.raises(ValueError, match=r"vehicles\[0\]\.start.*obstacle 0"):
        dsbp_env.parallel_env(bad)


def test_scenario_factory_whose_template_overlaps_starts_is_rejected():
    spec = dsbp_env.VehicleSpec(start=(10.0, 10.0, 0.0), goal=(40.0, 40.0))
    overlapping = dsbp_env.Scenario("twins", (0.0, 0.0, 50.0, 50.0), (), (spec, spec))
    with pytest.raises(ValueError, match=r"vehicles\[1\]\.start"):
        dsbp_env.parallel_env(lambda rng: overlapping)
