"""The reverse gear: VehicleParams.max_reverse_speed lowers the speed bound of the ActionType."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers.env_scenarios import car, scenario

import dsbp_env
from dsbp_env.envs.action_types import NormalizedAction, physical_bounds
from dsbp_env.errors import ConfigError
from dsbp_env.integrators import speed_range_limit
from dsbp_env.integrators.speed_range import lateral_matrix
from dsbp_env.vehicle.params import VehicleParams

REVERSE = VehicleParams(max_reverse_speed=2.0)


def reverse_scenario(params=REVERSE):
    spec = dataclasses.replace(car(50.0, 50.0, goal=(150.0, 50.0), speed=5.0), params=params)
    return scenario(spec)


def test_max_reverse_speed_sets_the_lower_speed_bound_and_the_normalized_map():
    low, high = physical_bounds([VehicleParams(), REVERSE])
    np.testing.assert_array_equal(low[:, 1], [0.0, -2.0])
    np.testing.assert_array_equal(high[:, 1], [20.0, 20.0])
    at = NormalizedAction.from_params([VehicleParams(), REVERSE])
    np.testing.assert_allclose(
        at.to_physical([[0.0, -1.0], [0.0, -1.0]]), [[0.0, 0.0], [0.0, -2.0]]
    )
    stand = -1.0 + 2.0 * 2.0 / 22.0  # the normalized action of standstill with reverse
    np.testing.assert_allclose(at.to_physical([[0.0, stand]], cars=[1]), [[0.0, 0.0]], atol=1e-12)
    env = dsbp_env.parallel_env(reverse_scenario(), action_type="physical")
    assert env.action_space("car_0").low[1] == -2.0


def test_reverse_is_bounded_to_the_kinematic_regime_and_max_speed():
    with pytest.raises(ConfigError, match="max_reverse_speed"):
        VehicleParams(max_reverse_speed=3.5)  # above kinematic_speed_high (3 m/s)
    with pytest.raises(ConfigError, match="max_reverse_speed"):
        VehicleParams(max_reverse_speed=-1.0)
    assert VehicleParams(max_reverse_speed=3.0).max_reverse_speed == 3.0


def test_car_backs_up_kinematically_under_the_actuator_limits():
    env = dsbp_env.parallel_env(
        reverse_scenario(), action_type="physical", start_speed="zero", max_steps=100
    )
    env.reset(seed=0)
    world = env.world
    env.step({"car_0": np.array([0.0, -5.0])})  # clipped to -2 m/s
    # from rest, speeding up backwards is limited by max_accel (3 m/s^2), not max_brake
    assert world.states[0, 3] == pytest.approx(-0.3, abs=1e-12)
    for _ in range(20):
        env.step({"car_0": np.array([0.3, -2.0])})
    x = world.states[0]
    assert x[3] == pytest.approx(-2.0, abs=1e-12) and x[0] < 50.0
    # kinematic bicycle backwards: r = v_x tan(delta) / L, v_y = L_r r (negative yaw rate)
    r_kin = -2.0 * np.tan(world.steer[0]) / REVERSE.wheelbase
    assert x[5] == pytest.approx(r_kin, rel=1e-3) and x[5] < 0.0
    assert x[4] == pytest.approx(REVERSE.lr * r_kin, rel=1e-3)
    # braking the backward motion is a positive acceleration, limited by max_brake
    env.step({"car_0": np.array([0.3, 0.0])})
    assert world.states[0, 3] == pytest.approx(-2.0 + 6.0 * 0.1, abs=1e-12)


def test_reverse_lateral_matrix_is_the_rest_one_so_the_stability_rule_covers_it():
    for v in (-3.0, -1.0, -0.2):
        np.testing.assert_array_equal(
            lateral_matrix(v, 0.6, REVERSE), lateral_matrix(0.0, 0.6, REVERSE)
        )
    assert (
        speed_range_limit("rk4", REVERSE).substep
        == speed_range_limit("rk4", VehicleParams()).substep
    )


def test_default_cars_cannot_reverse_and_keep_their_mapping():
    env = dsbp_env.parallel_env("intersection")
    env.reset(seed=0)
    at = env.unwrapped.action_type
    assert (at.low[:, 1] == 0.0).all()
    env.step({a: np.array([0.0, -1.0], dtype=np.float32) for a in env.agents})
    assert (env.world.speed_command == 0.0).all()


def test_reverse_speed_round_trips_through_scenario_json(tmp_path):
    from dsbp_env.scenarios.io import read_scenario_file, save_scenario, scenario_to_dict

    sc = reverse_scenario()
    assert scenario_to_dict(sc)["vehicles"][0]["params"] == {"max_reverse_speed": 2.0}
    path = save_scenario(sc, tmp_path / "bay.json")
    assert read_scenario_file(path).vehicles[0].params == REVERSE
    default = scenario_to_dict(reverse_scenario(VehicleParams()))["vehicles"][0]
    assert "params" not in default  # default cars' JSON (and fingerprints) are unchanged
