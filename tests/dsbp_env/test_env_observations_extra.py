"""The optional neighbour parts (neighbor_ttca, neighbor_goals): exact values on the
intersection, the default observation untouched, and the vector env equal to the parallel env."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dsbp_env
from dsbp_env.envs.config import OBSERVATION_PART_NAMES, EnvConfig
from dsbp_env.errors import ConfigError

EXTRA = (*OBSERVATION_PART_NAMES, "neighbor_ttca", "neighbor_goals")


def test_default_observation_is_unchanged() -> None:
    assert EnvConfig().observations == ("ego", "goal", "lidar", "neighbors")
    base = dsbp_env.parallel_env("intersection")
    ext = dsbp_env.parallel_env("intersection", observations=EXTRA)
    d = base.observation_space("car_0").shape[0]
    assert d == 62 and ext.observation_space("car_0").shape == (d + 5 * 3,)
    o1, _ = base.reset(seed=0)
    o2, _ = ext.reset(seed=0)
    for _ in range(15):
        for a in o1:
            np.testing.assert_array_equal(o1[a], o2[a][:d])
        act = {a: np.array([0.1, 0.6]) for a in base.agents}
        o1, *_ = base.step(act)
        o2, *_ = ext.step(act)


def test_values_on_the_intersection_start() -> None:
    """Car 0 (13, 46) east at 10 m/s; car 1 (54, 5) north, car 3 (46, 95) south: both reach
    the closest approach after 4.1 s, car 1 head-on (0 m), car 3 at |(-8, 8)| m."""
    env = dsbp_env.parallel_env("intersection", observations=("neighbor_ttca", "neighbor_goals"))
    obs, _ = env.reset(seed=0)
    ttca, goals = obs["car_0"][:6], obs["car_0"][6:]
    np.testing.assert_allclose(ttca[:2], [4.1, 0.0], atol=1e-3)  # car 1, the nearest
    np.testing.assert_allclose(ttca[2:4], [4.1, math.hypot(8, 8)], atol=1e-3)  # car 3
    np.testing.assert_allclose(goals[:3], [0.0, 1.0, 90.0], atol=1e-3)  # north = ego left
    np.testing.assert_allclose(goals[3:6], [0.0, -1.0, 90.0], atol=1e-3)


def test_empty_slots_and_normalization() -> None:
    env = dsbp_env.parallel_env(
        "narrow_passage",
        k_nearest=3,
        normalize_observations=True,
        observations=("neighbor_ttca", "neighbor_goals"),
    )
    obs, _ = env.reset(seed=0)
    row = obs["car_0"]  # two cars: slots 2 and 3 are empty
    space = env.observation_space("car_0")
    assert space.contains(row)
    np.testing.assert_allclose(row[2:6:2], [1.0, 1.0])  # 10 s / 10 s
    np.testing.assert_array_equal(row[6 + 3 :], 0.0)


def test_vector_env_equals_parallel_env() -> None:
    vec = dsbp_env.vector_env("obstacle_rich", num_envs=2, observations=EXTRA)
    par = dsbp_env.parallel_env("obstacle_rich", observations=EXTRA)
    obs_v, _ = vec.reset(seed=5)
    obs_p, _ = par.reset(seed=6)  # world 1 is seed 5 + 1
    rng = np.random.default_rng(0)
    for _ in range(20):
        for i, a in enumerate(par.possible_agents):
            if a in obs_p:
                np.testing.assert_array_equal(obs_v[1, i], obs_p[a])
        actions = rng.uniform(-1, 1, (2, vec.n_agents, 2))
        if not par.agents:
            break
        obs_v, *_ = vec.step(actions)
        obs_p, *_ = par.step({a: actions[1, par.possible_agents.index(a)] for a in par.agents})


def test_unknown_part_names_the_optional_ones() -> None:
    with pytest.raises(ConfigError, match="neighbor_ttca"):
        EnvConfig(observations=("ego", "ttc"))
