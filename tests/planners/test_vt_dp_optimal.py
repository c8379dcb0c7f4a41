"""The DP timing is the true earliest arrival on the lattice (brute force on a tiny grid)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.vt_synthetic import straight_path

from planners.dp_timing import earliest_arrival
from planners.timed_trajectory import TimedTrajectory
from planners.timing_lattice import TimingLattice
from planners.xobs import compute_xobs


def _brute_force(lat: TimingLattice, max_steps: int) -> float:
    """Earliest arrival by depth-first enumeration of every level sequence."""
    best = math.inf

    def dfs(i: int, b: int, c: int) -> None:
        nonlocal best
        if i >= max_steps or i * lat.step >= best:
            return
        for c2 in range(min(lat.c_max, c + lat.q), max(lat.c_min, c - lat.q) - 1, -1):
            one = np.array([i]), np.array([b]), np.array([c]), np.array([c2])
            if not lat.step_free(*one)[0]:
                continue
            x = lat.arrival_fraction(*one[1:])[0]
            if np.isfinite(x):
                best = min(best, (i + x) * lat.step)
            else:
                dfs(i + 1, b + c + c2, c2)

    dfs(0, 0, lat.c0)
    return best


@pytest.mark.parametrize("cross_time", [1.8, 2.4, 3.0])
def test_dp_matches_brute_force(cross_time: float) -> None:
    path = straight_path((0.0, -8.0), np.pi / 2, 12.0, v=4.0)
    lane = straight_path((-12.0, 0.0), 0.0, 24.0, v=4.0)
    hp = TimedTrajectory.constant_speed(lane, 12.0 / cross_time, length=2.0, width=1.0)
    grid = compute_xobs(path, [hp], length=2.0, width=1.0, dt=0.05, ds=0.2)
    assert grid.occupied.any()
    lat = TimingLattice.build(grid, step=0.4, v_min=0.0, v_max=4.0, a_max=2.0, start_speed=4.0)
    dp = earliest_arrival(lat)
    brute = _brute_force(lat, max_steps=16)
    assert dp.feasible
    assert dp.arrival_time == pytest.approx(brute, abs=1e-9)
    assert dp.arrival_time > 12.0 / 4.0 + 0.1  # the crossing car forces a delay
    # the returned profile reproduces the arrival and obeys the limits
    levels = dp.levels
    assert levels[0] == lat.c0 and np.all(np.abs(np.diff(levels)) <= lat.q)
    t_k, s_k, _v_k = dp.knots
    assert t_k[-1] == pytest.approx(dp.arrival_time) and s_k[-1] == pytest.approx(path.length)


def test_dp_reports_infeasible() -> None:
    path = straight_path((0.0, -10.0), np.pi / 2, 10.0, v=4.0)
    park = straight_path((-0.5, 0.0), 0.0, 1.0, v=0.1)
    hp = TimedTrajectory.constant_speed(park, 1.0 / 20.0)  # sits on the path end for 20 s
    grid = compute_xobs(path, [hp])
    lat = TimingLattice.build(grid, step=0.2, v_min=3.0, v_max=4.0, a_max=2.0, start_speed=4.0)
    dp = earliest_arrival(lat)
    assert not dp.feasible and math.isinf(dp.arrival_time) and dp.message
