"""Every phase that can outlast a budget checks the deadline between bounded chunks of work.

Fake clocks only (no wall-clock timing): ``time.perf_counter`` is replaced by a counter, or by
the real clock plus an offset that the phase under test advances per chunk of its work. Cause
of the overshoot on the 700 m and 1 km maps (``benchmarks/planner_budget.py``): X_obs of a
1.2 km path among cars driving for two minutes (about 1.6 x 10^7 cells) was built with no
check, up to 0.6 s past the deadline, most of it first touches of fresh memory.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from helpers.vt_synthetic import straight_path

import dsbp_env
import planners.dp_timing as dp_timing
import planners.vt as vt
import planners.xobs as xobs
from planners.dsbp import DSBPPlanner
from planners.path_time_space import PathTimeSpace, TimingProblem
from planners.result import Budget, DeadlinePassed, PlannerStatus
from planners.timed_trajectory import TimedTrajectory
from planners.vt import VTConfig, VTPlanner
from planners.xobs import compute_xobs


def _crossing() -> tuple:
    """A 60 m path crossed by a car that drives 120 m at 2 m/s (60 s: 1200 rows, 300 cols)."""
    path = straight_path((0.0, -30.0), np.pi / 2, 60.0, v=10.0)
    lane = straight_path((-60.0, 0.0), 0.0, 120.0, v=2.0)
    return path, [TimedTrajectory.constant_speed(lane, 2.0, vehicle=0)]


def test_xobs_stops_at_the_first_check_past_its_deadline(monkeypatch: pytest.MonkeyPatch) -> None:
    path, cars = _crossing()
    full = compute_xobs(path, cars)
    monkeypatch.setattr(xobs, "CHUNK_CELLS", 4096)  # many chunks on a small grid
    reads = itertools.count()  # the clock: one tick per read
    monkeypatch.setattr(time, "perf_counter", lambda: float(next(reads)))
    grid = compute_xobs(path, cars)  # no deadline: the same grid
    assert np.array_equal(grid.occupied, full.occupied)
    assert np.array_equal(grid.blocker, full.blocker)
    assert np.array_equal(grid._cum, full._cum)
    checks = next(reads)
    # a check before each chunk: the work between two checks is at most CHUNK_CELLS cells
    assert checks >= 2 * math.ceil(grid.n_rows * grid.n_cols / 4096) > 100
    for k in (0, 5, checks // 2, checks - 2):
        start = next(reads) + 1  # the first read of the call below
        with pytest.raises(DeadlinePassed, match="X_obs"):
            compute_xobs(path, cars, deadline=start + k)
        assert next(reads) == start + k + 1  # it stopped at the first check past the deadline


def test_dsbp_xobs_past_the_deadline_is_a_timeout(monkeypatch: pytest.MonkeyPatch) -> None:
    # every chunk of X_obs work "costs" 1 s (a fake clock): DSBP stops at the first check
    # past its budget and reports the car whose timing the budget did not reach as TIMEOUT
    real = time.perf_counter
    offset = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: real() + offset[0])
    monkeypatch.setattr(xobs, "CHUNK_CELLS", 256)
    check = xobs.check_deadline
    after = []  # chunks started past the deadline

    def costly_check(deadline: float, phase: str) -> None:
        offset[0] += 1.0
        if time.perf_counter() >= deadline:
            after.append(phase)
        check(deadline, phase)

    monkeypatch.setattr(xobs, "check_deadline", costly_check)
    sc = dsbp_env.procedural_scenario(2, 3, 0, 50.0)
    budget = 30.0
    res = DSBPPlanner.for_scenario(sc, seed=0).solve(
        sc, Budget(max_iterations=20_000, max_seconds=budget)
    )
    assert res.status is PlannerStatus.TIMEOUT, res.message
    (fail,) = res.failures
    assert fail.stage == "timing" and "ran out before its timing" in fail.reason
    assert res.plans[res.order[0]].success  # the top car keeps its plan
    assert after == ["X_obs"]  # the one check that saw the deadline, no work after it
    assert res.seconds < budget + 1.0 + 5.0  # one chunk's fake second, and real slack
    assert res.stage_seconds["xobs"] >= budget - res.stage_seconds["paths"] - 5.0


def test_whole_dp_stops_at_its_deadline(monkeypatch: pytest.MonkeyPatch) -> None:
    # VT's whole DP (dp_fallback, as for step-aside and reverse paths) runs DP_CHUNK_STATES
    # states at a time; each call "costs" 1 s: it stops at the budget, as a TIMEOUT
    path, cars = _crossing()
    space = PathTimeSpace(path, cars)
    cfg = VTConfig(dp_fallback=True, feasibility_check_after=1)
    whole = VTPlanner(space, cfg, seed=0).solve(
        TimingProblem(10.0), Budget(max_iterations=10, max_seconds=None)
    )
    assert whole.status is PlannerStatus.EXACT  # the DP's timing, in many chunks below
    monkeypatch.setattr(vt, "DP_CHUNK_STATES", 16)
    real = time.perf_counter
    offset = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: real() + offset[0])
    advance = dp_timing.DPSearch.advance
    calls = []

    def costly_advance(self: dp_timing.DPSearch, limit: int = -1) -> None:
        calls.append(limit)
        advance(self, limit)
        offset[0] += 1.0

    monkeypatch.setattr(dp_timing.DPSearch, "advance", costly_advance)
    same = VTPlanner(space, cfg, seed=0).solve(
        TimingProblem(10.0), Budget(max_iterations=10, max_seconds=None)
    )
    assert len(calls) > 20 and set(calls) == {16}  # the whole DP, 16 states at a time
    np.testing.assert_array_equal(same.timing.t_knots, whole.timing.t_knots)
    calls.clear()
    res = VTPlanner(space, cfg, seed=0).solve(TimingProblem(10.0), Budget(max_seconds=5.0))
    assert res.status is PlannerStatus.TIMEOUT, res.message
    assert len(calls) == 5  # the call that passed the deadline was the last
