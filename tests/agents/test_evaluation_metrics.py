"""Per-episode metrics on hand-made cases: outcomes, makespan, path length, separation, return."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from helpers.evaluation import LANE_GAP, StraightPolicy, parallel_lanes, wall_ahead

import dsbp_env
from agents.evaluation.episode import run_episode
from agents.evaluation.metrics import (
    OUTCOMES,
    EpisodeMetrics,
    min_footprint_separation,
    path_lengths,
)
from agents.policies import NaivePolicy, RandomPolicy
from dsbp_env.geometry import footprint_corners


def test_separation_of_two_side_by_side_cars_is_the_gap_between_footprints() -> None:
    poses = np.array([[[0.0, 0.0, 0.0], [0.0, 5.0, 0.0]]])  # (T=1, N=2, 3)
    d = min_footprint_separation(
        poses, np.ones((1, 2), bool), np.array([4.0, 4.0]), np.array([2.0, 2.0])
    )
    assert d == pytest.approx(5.0 - 2.0)
    # nose to tail on one axis: gap = 10 - length
    poses = np.array([[[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]])
    d = min_footprint_separation(
        poses, np.ones((1, 2), bool), np.array([4.0, 4.0]), np.array([2.0, 2.0])
    )
    assert d == pytest.approx(6.0)


def test_separation_is_zero_on_overlap_and_ignores_inactive_cars() -> None:
    poses = np.array(
        [
            [[0.0, 0.0, 0.3], [1.0, 0.5, -0.4], [30.0, 0.0, 0.0]],
            [[0.0, 0.0, 0.3], [20.0, 0.0, 0.0], [30.0, 0.0, 0.0]],
        ]
    )
    ones = np.full(3, 4.0), np.full(3, 2.0)
    assert min_footprint_separation(poses, np.ones((2, 3), bool), *ones) == 0.0
    # without car 1 at sample 0, only the far pairs count
    active = np.array([[True, False, True], [True, True, True]])
    d = min_footprint_separation(poses, active, *ones)
    assert d == pytest.approx(30.0 - 20.0 - 4.0)
    assert min_footprint_separation(poses, np.eye(2, 3, dtype=bool), *ones) is None
    assert min_footprint_separation(poses[:, :1], np.ones((2, 1), bool), *ones) is None


def test_separation_matches_shapely_on_random_rotated_pairs() -> None:
    rng = np.random.default_rng(0)
    poses = np.column_stack((rng.uniform(0, 12, (200, 2)), rng.uniform(-np.pi, np.pi, 200)))
    poses = poses.reshape(100, 2, 3)
    got = [
        min_footprint_separation(
            p[None], np.ones((1, 2), bool), np.array([4.5, 4.5]), np.array([1.8, 1.8])
        )
        for p in poses
    ]
    c = footprint_corners(poses.reshape(-1, 3), 4.5, 1.8).reshape(100, 2, 4, 2)
    want = shapely.distance(shapely.polygons(c[:, 0]), shapely.polygons(c[:, 1]))
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_path_lengths_of_polylines() -> None:
    t = np.linspace(0.0, 1.0, 11)
    pos = np.stack([np.column_stack((3 * t, 4 * t)), np.column_stack((t * 0, t * 0))], axis=1)
    np.testing.assert_allclose(path_lengths(pos), [5.0, 0.0])
    assert path_lengths(pos[:1]).tolist() == [0.0, 0.0]


def test_naive_on_narrow_passage_collides_as_vehicle() -> None:
    env = dsbp_env.parallel_env("narrow_passage")
    m = run_episode(env, NaivePolicy(), seed=0, group="narrow_passage")
    assert m.outcomes == ("vehicle", "vehicle")
    assert m.collisions_vehicle == 2 and m.collisions_obstacle == m.collisions_boundary == 0
    assert not m.success and m.per_car_success == (False, False)
    assert m.makespan_s is None and m.mean_path_length_m is None
    assert m.min_separation_m == 0.0  # the footprints touch at the crash
    assert m.episode_return < 0  # collision penalties
    assert m.decisions == m.steps > 0
    assert all(x > 0 for x in m.path_length_m)


def test_random_policy_episode_is_finite_and_consistent() -> None:
    env = dsbp_env.parallel_env("obstacle_rich", max_steps=200)
    m = run_episode(env, RandomPolicy(), seed=3)
    assert math.isfinite(m.episode_return)
    assert m.episode_return == pytest.approx(sum(m.returns))
    assert set(m.outcomes) <= set(OUTCOMES)
    assert m.steps <= 200 and m.sim_time_s == pytest.approx(0.1 * m.steps)
    assert all(math.isfinite(x) and x >= 0 for x in m.path_length_m)
    assert m.compute_ms_per_decision >= 0
    json.dumps(m.to_dict(), allow_nan=False)  # JSON without NaN


def test_successful_parallel_lanes_makespan_path_and_exact_separation() -> None:
    env = dsbp_env.parallel_env(parallel_lanes())
    m = run_episode(env, StraightPolicy(), seed=0)
    assert m.success and m.outcomes == ("goal", "goal")
    # 50 m to the goal centre, the goal disc of radius 3 m is entered after 47 m at 10 m/s
    assert m.arrival_times_s[0] == pytest.approx(4.7, abs=0.051)
    assert m.makespan_s == pytest.approx(max(m.arrival_times_s))
    assert m.mean_path_length_m == pytest.approx(47.0, abs=0.6)  # sampled every 0.1 s
    width = dsbp_env.VehicleParams().width
    assert m.min_separation_m == pytest.approx(LANE_GAP - width, abs=1e-6)
    assert m.episode_return > 0


def test_boundary_and_obstacle_crashes_and_timeouts() -> None:
    env = dsbp_env.parallel_env(wall_ahead())
    m = run_episode(env, StraightPolicy(), seed=0)
    assert m.outcomes == ("boundary", "obstacle")
    assert (m.collisions_boundary, m.collisions_obstacle) == (1, 1)
    env = dsbp_env.parallel_env(parallel_lanes(), max_steps=10)
    m = run_episode(env, StraightPolicy(), seed=0)
    assert m.outcomes == ("timeout", "timeout") and m.timeouts == 2 and m.steps == 10
    assert m.makespan_s is None


def test_episode_record_round_trip() -> None:
    env = dsbp_env.parallel_env("narrow_passage")
    m = run_episode(
        env, NaivePolicy(), seed=1, group="g", scenario_index=2, episode=5, label="naive_x"
    )
    back = EpisodeMetrics.from_dict(json.loads(json.dumps(m.to_dict())))
    assert back == m and back.key == ("g", 2, "naive_x", 5)
    with pytest.raises(ValueError, match="unknown key"):
        EpisodeMetrics.from_dict({**m.to_dict(), "bogus": 1})
    assert "compute_ms_per_decision" not in m.deterministic_dict()
