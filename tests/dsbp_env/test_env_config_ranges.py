"""Every config field is range-checked with a ConfigError; NumPy integer seeds are accepted."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dsbp_env
from dsbp_env.envs.config import CONFIG_RANGES, EnvConfig
from dsbp_env.errors import ConfigError
from dsbp_env.vehicle.params import PARAM_RANGES, VehicleParams


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"substep": 1e-320, "control_period": 1e-320}, "control_period"),
        ({"substep": 1e-320}, "substep"),
        ({"substep": 1e-4, "control_period": 10.0}, "substep"),  # 100,000 substeps
        ({"lidar_beams": 10**9}, "lidar_beams"),
        ({"lidar_range": 1e308}, "lidar_range"),
        ({"max_steps": 10**12}, "max_steps"),
        ({"n_vehicles": 10**6}, "n_vehicles"),
        ({"render_width": 10**6}, "render_width"),
        ({"reward_goal": 1e300}, "reward_goal"),
        ({"substep": "0.05"}, "substep"),  # a wrong type is a ConfigError too
        ({"render_lidar": 1}, "render_lidar"),
        ({"integrator": 4}, "integrator"),
    ],
)
def test_out_of_range_values_are_config_errors(changes: dict, field: str) -> None:
    with pytest.raises(ConfigError, match=rf"EnvConfig\.{field}"):
        EnvConfig(**changes)


def test_every_numeric_field_has_a_range_that_holds_its_default() -> None:
    cfg = EnvConfig()
    for name, (lo, hi) in CONFIG_RANGES.items():
        assert lo <= getattr(cfg, name) <= hi
    p = VehicleParams()
    assert set(PARAM_RANGES) == set(p.to_dict())
    for name, (lo, hi) in PARAM_RANGES.items():
        # 0 is a meaningful value only for max_reverse_speed (no reverse gear)
        assert (0 < lo or name == "max_reverse_speed") and lo <= getattr(p, name) <= hi < math.inf


def test_env_config_errors_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="config must be an EnvConfig"):
        dsbp_env.parallel_env("intersection", config=[1])
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \[1\]"):
        EnvConfig.from_dict({1: 2})
    with pytest.raises(ConfigError, match=r"VehicleParams\.width"):
        VehicleParams(width=1e-320)


@pytest.mark.parametrize("seed", [np.int64(7), np.int32(7), np.uint8(7)])
def test_numpy_integer_seeds(seed) -> None:
    env = dsbp_env.parallel_env("intersection")
    obs_np, _ = env.reset(seed=seed)
    obs_int, _ = env.reset(seed=7)
    assert all(np.array_equal(obs_np[a], obs_int[a]) for a in obs_int)
    assert env.np_random_seed == 7
    single = dsbp_env.SingleCarEnv("slalom", start_jitter_xy=1.0)
    a, _ = single.reset(seed=seed)
    b, _ = single.reset(seed=7)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("seed", [-1, 1.5, "7", True])
def test_bad_seeds_name_the_seed(seed) -> None:
    env = dsbp_env.parallel_env("intersection")
    with pytest.raises(ValueError, match="seed must be None or an int >= 0"):
        env.reset(seed=seed)
