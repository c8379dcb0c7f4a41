"""DSBP mode "alternatives": via-point paths chosen by VT and the priority search."""

from __future__ import annotations

import numpy as np
import pytest

from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from planners import Budget, DSBPConfig, DSBPPlanner, PlannerStatus, PlanningSpace
from planners.alternatives import join, promote, sample_via_point
from planners.separation import min_separation


def _box(x0: float, y0: float, x1: float, y1: float) -> tuple:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _head_on() -> Scenario:
    # a 12 m corridor with a 20 m x 14 m bay: the two cars drive head-on along its axis
    return Scenario(
        name="head_on_bay",
        bounds=(0.0, 0.0, 80.0, 40.0),
        obstacles=(_box(0, 0, 80, 14), _box(0, 26, 30, 40), _box(50, 26, 80, 40)),
        vehicles=(
            VehicleSpec(start=(5.0, 20.0, 0.0), goal=(75.0, 20.0), goal_radius=3.0),
            VehicleSpec(start=(75.0, 20.0, np.pi), goal=(5.0, 20.0), goal_radius=3.0, priority=1),
        ),
    )


@pytest.mark.parametrize("seed", [2, 3])
def test_alternatives_time_a_head_on_swap_in_one_pass(seed: int) -> None:
    sc = _head_on()
    res = DSBPPlanner.for_scenario(sc, DSBPConfig(mode="alternatives"), seed=seed).solve(
        sc, Budget(max_seconds=60.0)
    )  # a few seconds; generous for a loaded machine
    assert res.status is PlannerStatus.EXACT, res.message
    assert res.attempts == 1  # no restart with fresh paths was needed
    assert min_separation(res.trajectories, dt=0.02) >= 2 * 0.25 - 1e-6
    for plan in res.plans:  # every path, alternative or not, is a consistent timed path
        path = plan.path_result.path
        assert np.all(np.diff(path.t) > 0) and plan.timing.path_length == pytest.approx(path.length)


def test_promote_moves_a_car_before_its_highest_blocker() -> None:
    assert promote((0, 1, 2, 3), 3, {1, 2}) == (0, 3, 1, 2)
    assert promote((0, 1, 2), 2, {0}) == (2, 0, 1)
    assert promote((0, 1, 2), 1, set()) == (0, 1, 2)
    assert promote((0, 1, 2), 0, {2}) == (0, 1, 2)  # blockers of lower priority: no change


def test_via_points_fit_the_car_and_keep_away_from_other_paths() -> None:
    sc = _head_on()
    space = PlanningSpace.from_scenario(sc, 1)
    line = np.column_stack([np.linspace(5, 75, 200), np.full(200, 20.0)])
    from planners.trajectory import Trajectory

    path = Trajectory(
        np.arange(200) * 0.1, np.column_stack([line, np.zeros((200, 4))]), np.zeros(200)
    )
    rng = np.random.default_rng(0)
    for _ in range(20):
        w = sample_via_point(rng, space, path, line, 3.0)
        assert w is not None
        assert space.checker.clearance(w[None])[0] >= 2.25 + 0.3
        assert np.min(np.hypot(*(line - w).T)) >= 3.0 + 1.0
    both = join(path, path)
    assert len(both) == 2 * len(path) - 1 and np.all(np.diff(both.t) > 0)


def test_leaders_come_before_the_cars_behind_them() -> None:
    from planners.alternatives import leaders_first
    from planners.experiments.benchmark_set import make_instance
    from planners.result import PlanResult, PlanStats, Tree

    sc = make_instance("swap4", 0)  # east: 0 behind 2; west: 1 behind 3
    line = {}
    for v, spec in enumerate(sc.vehicles):
        heading = spec.start[2]
        length = abs(spec.goal[0] - spec.start[0])
        from helpers.vt_synthetic import straight_path

        line[v] = PlanResult(
            PlannerStatus.EXACT,
            straight_path(spec.start[:2], heading, length),
            Tree.empty(),
            PlanStats(0, 0, 0.0),
        )
    out = leaders_first((0, 1, 2, 3), sc, line)
    assert out.index(2) < out.index(0) and out.index(3) < out.index(1)
    assert leaders_first((2, 3, 0, 1), sc, line) == (2, 3, 0, 1)  # already so: unchanged
    assert leaders_first((1, 0), make_instance("swap2", 0), {0: line[0], 1: line[1]}) == (1, 0)


def test_step_aside_mode_keeps_the_papers_plan_when_vt_times_every_car() -> None:
    from planners.experiments.benchmark_set import make_instance

    sc = make_instance("open10", 0)  # ten cars, no obstacles: VT times every car at once
    runs = {
        mode: DSBPPlanner.for_scenario(sc, DSBPConfig(mode=mode), seed=0).solve(
            sc, Budget(max_seconds=120.0)
        )
        for mode in ("paper", "alternatives")
    }
    paper, step = runs["paper"], runs["alternatives"]
    assert paper.success and step.success and step.attempts == 1
    assert step.order == paper.order  # no leader moved, no car promoted
    cfg = DSBPConfig(mode="alternatives").timing_config()
    assert not cfg.dp_fallback and cfg.feasibility_check_after == 50  # DP alongside VT
    for a, b in zip(paper.plans, step.plans, strict=True):  # the same plan, car by car: the
        # DP alongside VT draws no random numbers, and VT arrives before the DP ends here
        assert np.array_equal(a.path_result.path.states, b.path_result.path.states)
        assert np.array_equal(a.timing.t_knots, b.timing.t_knots)
        assert np.array_equal(a.timing.s_knots, b.timing.s_knots)


def test_detours_leave_time_for_the_priority_search(monkeypatch: pytest.MonkeyPatch) -> None:
    # every detour timing "costs" 20 s (a fake clock): a car's detours stop once they have
    # used DETOUR_SHARE of the seconds left, so the priority search keeps the rest
    import math
    import time

    import planners.dsbp as dsbp

    real = time.perf_counter
    offset = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: real() + offset[0])
    batches: list[list[float]] = []  # per _detours call: seconds left, then one 0 per timing
    inside = [False]
    time_car, detours = dsbp.DSBPPlanner._time_car, dsbp.DSBPPlanner._detours

    def slow_time_car(self, ctx, v, rank, res, timed, whole_dp=False):
        plan = time_car(self, ctx, v, rank, res, timed, whole_dp)
        if not whole_dp:
            return plan
        if inside[0]:
            batches[-1].append(0.0)
        offset[0] += 20.0
        return dsbp.VehiclePlan(v, rank, res, None)  # no detour can be timed

    def counted_detours(self, ctx, *args):
        left = ctx.remaining()
        batches.append([math.inf if left is None else left.max_seconds])
        inside[0] = True
        try:
            return detours(self, ctx, *args)
        finally:
            inside[0] = False

    monkeypatch.setattr(dsbp.DSBPPlanner, "_time_car", slow_time_car)
    monkeypatch.setattr(dsbp.DSBPPlanner, "_detours", counted_detours)
    sc = _head_on()
    DSBPPlanner.for_scenario(sc, DSBPConfig(mode="alternatives"), seed=2).solve(
        sc, Budget(max_seconds=100.0)
    )
    timed = [b for b in batches if len(b) > 1]
    assert timed, "no detour was timed"
    for left, *calls in timed:  # at most one timing starts after the share is used
        assert 20.0 * (len(calls) - 1) < dsbp.DETOUR_SHARE * left
