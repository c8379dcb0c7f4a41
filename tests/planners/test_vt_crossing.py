"""VT on a synthetic crossing: limits, monotonicity, X_obs avoided, exact footprints apart."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.vt_synthetic import arc_path, min_pair_distance, straight_path

from planners.dp_timing import earliest_arrival
from planners.result import Budget, PlannerStatus
from planners.timed_trajectory import TimedTrajectory
from planners.vt import VTConfig, VTPlanner

# An iteration budget (not wall-clock seconds): the result does not depend on the load
# of the machine.
ITERATION_BUDGET = Budget(max_iterations=20_000, max_seconds=None)

# the (t, s) planner through its deprecated form (no PathTimeSpace): kept working as a shim
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _crossing(offset: float = 0.0):
    a = straight_path((-30.0, 0.0), 0.0, 60.0)
    b = straight_path((0.0, -30.0 + offset), np.pi / 2, 60.0)
    return b, TimedTrajectory.constant_speed(a, 10.0, vehicle=0)


@pytest.mark.parametrize("seed", range(6))
def test_vt_timing_respects_limits_and_avoids_xobs(seed: int) -> None:
    path, hp = _crossing()
    cfg = VTConfig(v_min=0.0, a_max=3.0)
    res = VTPlanner(cfg, seed=seed).solve(path, [hp], ITERATION_BUDGET, vehicle=1)
    assert res.status is PlannerStatus.EXACT, res.message
    tt = res.timing
    assert tt is not None and tt.t_end == pytest.approx(res.arrival_time)
    t = np.arange(0.0, tt.t_end, 0.005)
    s, v = tt.s_at(t), tt.speed_at(t)
    assert np.all(np.diff(s) >= -1e-9)
    assert s[0] == 0.0 and tt.s_at(tt.t_end) == pytest.approx(path.length)
    assert np.all(v >= -1e-9) and np.all(v <= 10.0 + 1e-9)
    acc = np.diff(tt.v_knots) / np.diff(tt.t_knots)
    assert np.all(np.abs(acc) <= cfg.a_max + 1e-9)
    # the timing never enters X_obs (every dense (t, s) lies in a free cell)
    g = res.xobs
    rows = np.floor(t / g.dt).astype(int)
    cols = np.minimum(np.floor(s / g.ds).astype(int), g.n_cols - 1)
    inside = rows < g.n_rows
    assert not np.any(g.occupied[rows[inside], cols[inside]])
    # exact footprints never overlap (the higher-priority car drives through at 10 m/s)
    assert min_pair_distance([hp, tt], dt=0.02) >= 2 * cfg.margin - 1e-6
    # without VT (both at nominal speed) they would collide
    naive = TimedTrajectory.constant_speed(path, 10.0)
    assert min_pair_distance([hp, naive], dt=0.02) == 0.0


@pytest.mark.parametrize("seed", range(8))
def test_vt_over_dp_ratio_at_least_one(seed: int) -> None:
    path, hp = _crossing(offset=float(seed))
    line = "max" if seed % 2 else "slope"
    res = VTPlanner(seed=seed, line_sample_speed=line).solve(path, [hp], ITERATION_BUDGET)
    assert res.success
    dp = earliest_arrival(res.lattice)
    assert dp.feasible
    assert res.arrival_time / dp.arrival_time >= 1.0 - 1e-12
    # the DP optimum is itself a valid timing
    t_k, s_k, v_k = dp.knots
    opt = TimedTrajectory(path, t_k, s_k, v_k)
    assert opt.t_end == pytest.approx(dp.arrival_time)
    assert min_pair_distance([hp, opt], dt=0.02) > 0.0


def test_vt_free_path_goes_at_full_speed() -> None:
    path = arc_path((0.0, 0.0), 30.0, 0.0, 1.5)
    res = VTPlanner(seed=0).solve(path, [])
    assert res.success
    assert res.arrival_time == pytest.approx(path.length / 10.0, rel=0.02)
    dp = earliest_arrival(res.lattice).arrival_time
    assert dp <= res.arrival_time <= 1.01 * dp


def test_vt_cannot_wait_when_v_min_positive_reports_failure() -> None:
    # the higher-priority car sits across the path end for 6 s; with v_min > 0 the car cannot
    # wait long enough: VT's DP check proves it infeasible long before the 5 s budget
    path = straight_path((0.0, -30.0), np.pi / 2, 30.0)
    park = straight_path((-1.0, 0.0), 0.0, 2.0, v=0.5)
    hp = TimedTrajectory.constant_speed(park, 2.0 / 6.0, vehicle=0)
    res = VTPlanner(VTConfig(v_min=8.0), seed=0).solve(path, [hp], ITERATION_BUDGET)
    assert res.status is PlannerStatus.INFEASIBLE and res.timing is None
    assert "dynamic programming" in res.message and res.stats.seconds < 2.0
    assert not earliest_arrival(res.lattice).feasible
    short = VTPlanner(VTConfig(v_min=8.0, feasibility_check_after=10**6), seed=0).solve(
        path, [hp], Budget(max_seconds=0.2)
    )
    assert short.status is PlannerStatus.TIMEOUT and short.timing is None
    waited = VTPlanner(seed=0).solve(path, [hp], ITERATION_BUDGET)
    assert waited.success and waited.arrival_time > hp.t_end - 1.0


def test_vt_start_inside_xobs_is_invalid_start() -> None:
    path = straight_path((0.0, 0.0), 0.0, 30.0)
    other = straight_path((0.0, 1.0), 0.0, 30.0)
    hp = TimedTrajectory.constant_speed(other, 10.0, vehicle=3)
    res = VTPlanner(seed=0).solve(path, [hp])
    assert res.status is PlannerStatus.INVALID_START
    assert "vehicle 3" in res.message


@pytest.mark.filterwarnings("error::DeprecationWarning")
def test_vt_in_a_path_time_space_matches_the_old_form() -> None:
    from planners import PathTimeSpace, TimingProblem

    path, hp = _crossing()
    cfg = VTConfig()
    space = PathTimeSpace(path, [hp], vehicle=1)
    new = VTPlanner(space, cfg, seed=2).solve(TimingProblem(), ITERATION_BUDGET)
    with pytest.warns(DeprecationWarning, match="PathTimeSpace"):
        old_planner = VTPlanner(cfg, seed=2)
    old = old_planner.solve(path, [hp], ITERATION_BUDGET, vehicle=1)
    assert new.status is old.status is PlannerStatus.EXACT
    np.testing.assert_array_equal(new.timing.t_knots, old.timing.t_knots)
    assert new.timing.vehicle == 1 and new.success and isinstance(new.message, str)
    with pytest.raises(TypeError, match="TimingProblem"):
        VTPlanner(space, cfg).solve(path)  # type: ignore[arg-type]
