"""Crossing-heavy curriculum maps: valid, reproducible, and with conflicting routes."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import dsbp_env
from dsbp_env.scenarios.curriculum import (
    KINDS,
    CurriculumScenarios,
    curriculum_map,
    curriculum_scenario,
)
from dsbp_env.scenarios.validation import validate_scenario


def _segments_min_distance(p0, p1, q0, q1, samples: int = 60) -> float:
    t = np.linspace(0.0, 1.0, samples)[:, None]
    a = np.asarray(p0) + t * (np.asarray(p1) - np.asarray(p0))
    b = np.asarray(q0) + t * (np.asarray(q1) - np.asarray(q0))
    return float(np.linalg.norm(a[:, None] - b[None], axis=-1).min())


def _closest_pair(scenario) -> float:
    routes = [(v.start[:2], v.goal) for v in scenario.vehicles]
    return min(
        _segments_min_distance(*routes[i], *routes[j])
        for i in range(len(routes))
        for j in range(i + 1, len(routes))
    )


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n", [2, 4, 8])
def test_maps_are_valid_reproducible_and_conflicting(kind: str, n: int) -> None:
    for seed in range(8):
        s = curriculum_scenario(kind, n, seed)
        validate_scenario(s)
        assert s.n_vehicles == n and s.bounds == (0.0, 0.0, 100.0, 100.0)
        assert s == curriculum_scenario(kind, n, seed)
        assert _closest_pair(s) < 6.0  # two straight routes pass within 6 m of each other
    assert curriculum_scenario(kind, n, 0).vehicles != curriculum_scenario(kind, n, 1).vehicles


def test_narrow_cars_cross_the_wall_and_merge_cars_end_past_the_funnel() -> None:
    for seed in range(8):
        s = curriculum_scenario("narrow", 4, seed)
        wall_x = np.mean([p[0][0] for p in s.obstacles]) + 2.0
        assert all((v.start[0] - wall_x) * (v.goal[0] - wall_x) < 0 for v in s.vehicles)
        m = curriculum_scenario("merge", 4, seed)
        assert all(v.start[0] < 45.0 and v.goal[0] > 80.0 for v in m.vehicles)


def test_factory_draws_its_kinds_and_runs_in_the_vector_env() -> None:
    factory = pickle.loads(pickle.dumps(CurriculumScenarios(("merge",), n_vehicles=3)))
    rng = np.random.default_rng(0)
    assert all(factory(rng).name.startswith("curriculum_merge") for _ in range(5))
    mixed = CurriculumScenarios(("crossing", "procedural"), n_vehicles=4, weights=(1, 1))
    assert {mixed(rng).name.split("_")[0] for _ in range(20)} == {"curriculum", "procedural"}
    env = dsbp_env.vector_env(scenario=mixed, num_envs=2, max_steps=5)
    obs, _ = env.reset(seed=0)
    assert obs.shape[:2] == (2, 4)
    for _ in range(6):
        obs, *_ = env.step(np.zeros((2, 4, 2)))


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="unknown kind 'roundabout'"):
        curriculum_map("roundabout", 4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="n_vehicles"):
        curriculum_scenario("crossing", 9, 0)
    with pytest.raises(ValueError, match="kinds must be"):
        CurriculumScenarios(("crossing", "ring"))
    with pytest.raises(ValueError, match="weights"):
        CurriculumScenarios(("crossing", "merge"), weights=(1.0, -1.0))
