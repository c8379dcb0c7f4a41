"""X_obs: conservative against exact geometry in continuous (t, s), and not absurdly so."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from helpers.vt_synthetic import arc_path, rect_polygons, straight_path

from planners.timed_trajectory import TimedTrajectory
from planners.xobs import _rect_overlap, compute_xobs


def _crossing():
    a = straight_path((-30.0, 0.0), 0.0, 60.0)
    b = straight_path((0.0, -30.0), np.pi / 2, 60.0)
    return a, b, TimedTrajectory.constant_speed(a, 10.0, vehicle=0)


@pytest.mark.parametrize("curved", [False, True])
def test_xobs_contains_every_close_pair(curved: bool) -> None:
    _a, b, hp = _crossing()
    if curved:
        b = arc_path((-20.0, -25.0), 25.0, 0.2, 2.0)
    margin = 0.25
    grid = compute_xobs(b, [hp], margin=margin)
    rng = np.random.default_rng(0)
    t = rng.uniform(0.0, hp.t_end, 20000)
    s = rng.uniform(0.0, b.length, 20000)
    pa = rect_polygons(hp.pose_at(t), hp.length, hp.width)
    pb = rect_polygons(b.pose_at_s(s), 4.5, 1.8)
    close = shapely.distance(pa, pb) < 2.0 * margin
    assert close.sum() > 100
    rows = np.floor(t / grid.dt).astype(int)
    cols = np.minimum(np.floor(s / grid.ds).astype(int), grid.n_cols - 1)
    assert np.all(grid.occupied[rows[close], cols[close]])
    assert np.all(grid.blocker[rows[close], cols[close]] == 0)


def test_xobs_is_not_far_too_conservative() -> None:
    _a, b, hp = _crossing()
    grid = compute_xobs(b, [hp])
    # The crossing blocks a band around t = 3 s, s = 30 m only; a cell far from it is free.
    assert grid.occupied.sum() < 0.05 * grid.occupied.size
    assert not grid.occupied[round(0.5 / grid.dt), round(5.0 / grid.ds)]
    assert grid.occupied[round(3.0 / grid.dt), round(30.0 / grid.ds)]
    assert grid.t_clear == pytest.approx(hp.t_end, abs=grid.dt)


def test_xobs_sat_matches_shapely() -> None:
    rng = np.random.default_rng(1)
    n = 5000
    ca, cb = rng.uniform(-4, 4, (n, 2)), rng.uniform(-4, 4, (n, 2))
    tha, thb = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    ha, hb = rng.uniform(0.3, 3.0, (n, 2)), rng.uniform(0.3, 3.0, (n, 2))
    got = _rect_overlap(ca, tha, ha, cb, thb, hb)
    pa = np.column_stack([ca, tha])
    pb = np.column_stack([cb, thb])
    polys_a = [rect_polygons(pa[i : i + 1], 2 * ha[i, 0], 2 * ha[i, 1])[0] for i in range(n)]
    polys_b = [rect_polygons(pb[i : i + 1], 2 * hb[i, 0], 2 * hb[i, 1])[0] for i in range(n)]
    want = shapely.intersects(np.array(polys_a), np.array(polys_b))
    assert np.array_equal(got, want)


def test_xobs_range_query_and_bad_input() -> None:
    a, b, hp = _crossing()
    grid = compute_xobs(b, [hp])
    a_row = round(3.0 / grid.dt)
    assert grid.range_blocked(np.array([a_row]), np.array([0.0]), np.array([59.0]))[0]
    assert not grid.range_blocked(np.array([a_row]), np.array([0.0]), np.array([5.0]))[0]
    assert not grid.range_blocked(np.array([grid.n_rows + 5]), np.array([0.0]), np.array([60.0]))[0]
    with pytest.raises(ValueError, match="dt"):
        compute_xobs(b, [hp], dt=0.0)
    with pytest.raises(ValueError, match="margin"):
        compute_xobs(b, [hp], margin=-1.0)
    with pytest.raises(TypeError, match="obstacle 0"):
        compute_xobs(b, [a])  # a Trajectory is not a TimedTrajectory


def test_xobs_no_obstacles_is_empty() -> None:
    _, b, _ = _crossing()
    grid = compute_xobs(b, [])
    assert grid.n_rows == 0 and grid.t_clear == 0.0
