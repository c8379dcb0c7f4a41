"""DSBP: with exact geometry no two footprints ever overlap; failures name the car and why."""

from __future__ import annotations

import time

import numpy as np
import pytest

import dsbp_env
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from planners.dsbp import DSBPConfig, DSBPPlanner
from planners.result import Budget, PlannerStatus
from planners.rrt import IRRTConfig
from planners.separation import min_separation, pairwise_distances
from planners.timed_trajectory import TimedTrajectory

# An iteration budget (not wall-clock seconds): the result does not depend on the load
# of the machine.
ITERATION_BUDGET = Budget(max_iterations=20_000, max_seconds=None)


def _crossing_scenario() -> Scenario:
    return Scenario(
        name="synthetic_crossing",
        bounds=(0.0, 0.0, 80.0, 80.0),
        obstacles=(),
        vehicles=(
            VehicleSpec(start=(5.0, 40.0, 0.0), goal=(75.0, 40.0), speed=10.0, priority=0),
            VehicleSpec(start=(40.0, 5.0, np.pi / 2), goal=(40.0, 75.0), speed=10.0, priority=1),
        ),
    )


def _check_plan(result, margin: float) -> None:
    assert result.status is PlannerStatus.EXACT, result.message
    trajs = result.trajectories
    assert all(tr is not None for tr in trajs)
    assert min_separation(trajs, dt=0.02) >= 2 * margin - 1e-6
    top = result.plans[result.order[0]]
    assert top.vt_result is None
    np.testing.assert_allclose(top.timing.v_knots, top.timing.v_knots[0])
    for plan in result.plans:
        assert plan.path_result is not None and plan.path_result.success
        assert plan.timing.path_length == pytest.approx(plan.path_result.path.length)
    assert set(result.stage_seconds) == {"paths", "xobs", "vt"}
    with pytest.warns(DeprecationWarning, match="paths"):
        assert result.stage_seconds["irrt"] == result.stage_seconds["paths"]
    assert result.seconds >= sum(result.stage_seconds.values()) - 1e-6


def test_dsbp_synthetic_crossing_never_overlaps() -> None:
    sc = _crossing_scenario()
    res = DSBPPlanner.for_scenario(sc, seed=0).solve(sc, ITERATION_BUDGET)
    _check_plan(res, DSBPConfig().vt.margin)
    # at nominal speed along the same paths the two cars would collide
    naive = [TimedTrajectory.constant_speed(p.path_result.path, 10.0) for p in res.plans]
    assert min_separation(naive, dt=0.02) == 0.0


@pytest.mark.parametrize("name", ["obstacle_rich", "narrow_passage"])
@pytest.mark.parametrize("seed", [0, 1])
def test_dsbp_builtin_never_overlaps(name: str, seed: int) -> None:
    sc = dsbp_env.load_scenario(name)
    res = DSBPPlanner.for_scenario(sc, seed=seed).solve(sc, ITERATION_BUDGET)
    _check_plan(res, DSBPConfig().vt.margin)
    t, pairs, dist = pairwise_distances(res.trajectories, dt=0.02)
    assert pairs == [(0, 1)] and dist.shape == (t.size, 1)


def test_dsbp_is_deterministic_per_seed() -> None:
    sc = _crossing_scenario()
    a = DSBPPlanner.for_scenario(sc, seed=7).solve(sc)
    b = DSBPPlanner.for_scenario(sc, seed=7).solve(sc)
    for ta, tb in zip(a.trajectories, b.trajectories, strict=True):
        np.testing.assert_array_equal(ta.t_knots, tb.t_knots)
        np.testing.assert_array_equal(ta.path.states, tb.path.states)


def test_dsbp_reports_which_vehicle_cannot_be_timed_and_why() -> None:
    # car 1 starts beside car 0 (gap 0.4 m < twice the margin): X_obs covers its start; car 2
    # (lowest priority) is then not timed and says so
    sc = Scenario(
        name="side_by_side",
        bounds=(0.0, 0.0, 80.0, 80.0),
        obstacles=(),
        vehicles=(
            VehicleSpec(start=(5.0, 40.0, 0.0), goal=(75.0, 40.0), priority=0),
            VehicleSpec(start=(5.0, 42.2, 0.0), goal=(75.0, 42.2), priority=1),
            VehicleSpec(start=(40.0, 5.0, np.pi / 2), goal=(40.0, 75.0), priority=2),
        ),
    )
    res = DSBPPlanner.for_scenario(sc, seed=0).solve(sc, ITERATION_BUDGET)
    assert not res.success and res.status is PlannerStatus.INVALID_START
    (first,) = res.failures  # found at set-up, before any car is planned
    assert first.vehicle == 1 and first.stage == "setup"
    assert "vehicle 0" in first.reason
    assert res.attempts == 0 and res.seconds < 1.0
    assert all(p.timing is None and p.path_result is None for p in res.plans)
    assert "vehicle 1" in res.message


def test_dsbp_reports_path_failure() -> None:
    wall = tuple(
        ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
        for x0, y0, x1, y1 in (
            (55.0, 25.0, 78.0, 27.0),
            (55.0, 53.0, 78.0, 55.0),
            (55.0, 25.0, 57.0, 55.0),
            (76.0, 25.0, 78.0, 55.0),
        )
    )
    sc = Scenario(
        name="walled_goal",
        bounds=(0.0, 0.0, 80.0, 80.0),
        obstacles=wall,
        vehicles=(
            VehicleSpec(start=(5.0, 10.0, 0.0), goal=(66.0, 40.0), goal_radius=3.0, priority=0),
            VehicleSpec(start=(40.0, 5.0, np.pi / 2), goal=(40.0, 75.0), priority=1),
        ),
    )
    cpu = time.process_time()
    res = DSBPPlanner.for_scenario(sc, seed=0).solve(sc, Budget(max_seconds=2.0))
    cpu = time.process_time() - cpu  # CPU seconds: a loaded machine cannot fail the test
    assert not res.success and res.attempts == 0  # reported before any car is planned
    assert res.failures[0].vehicle == 0 and res.failures[0].stage == "setup"
    assert res.status is PlannerStatus.INFEASIBLE and cpu < 1.0


def test_dsbp_checks_every_start_and_goal_before_planning() -> None:
    # the last car's start is inside an obstacle and another's goal is outside: both are
    # reported at once, without spending the budget on the cars before them
    sc = Scenario(
        name="bad_last",
        bounds=(0.0, 0.0, 80.0, 80.0),
        obstacles=(((60.0, 60.0), (70.0, 60.0), (70.0, 70.0), (60.0, 70.0)),),
        vehicles=(
            VehicleSpec(start=(5.0, 40.0, 0.0), goal=(75.0, 40.0), priority=0),
            VehicleSpec(start=(40.0, 5.0, np.pi / 2), goal=(40.0, 95.0), priority=1),
            VehicleSpec(start=(65.0, 65.0, 0.0), goal=(5.0, 5.0), priority=2),
        ),
    )
    res = DSBPPlanner.for_scenario(sc, seed=0).solve(sc, ITERATION_BUDGET)
    assert res.seconds < 1.0 and res.attempts == 0
    got = {(f.vehicle, f.stage, f.status) for f in res.failures}
    assert got == {
        (1, "setup", PlannerStatus.INVALID_GOAL),
        (2, "setup", PlannerStatus.INVALID_START),
    }
    assert "margin" in next(f.reason for f in res.failures if f.vehicle == 2)


def test_dsbp_bad_input() -> None:
    with pytest.raises(ValueError, match="path_planner"):
        DSBPConfig(path_planner="astar")
    with pytest.raises(ValueError, match="unknown key"):
        DSBPConfig.from_dict({"planner": "rrt"})
    with pytest.raises(ValueError, match="k must be an int >= 1"):
        DSBPConfig(path_options=IRRTConfig(k=0))
    with (
        pytest.warns(DeprecationWarning, match="IRRTConfig"),
        pytest.raises(
            ValueError, match=r"DSBPConfig.path_options: IRRTConfig.k must be an int >= 1"
        ),
    ):
        DSBPConfig(path_options={"k": 0})
    with pytest.warns(DeprecationWarning, match="IRRTConfig"):
        assert DSBPConfig(path_options={"margin": 0.4}).path_config() == IRRTConfig(margin=0.4)
    assert DSBPConfig(path_planner="rrt").path_config().k == 1
    assert DSBPConfig.from_dict(
        {"path_planner": "rrt", "path_options": {"margin": 0.4}}
    ).path_config() == IRRTConfig(k=1, margin=0.4)
    with pytest.raises(ValueError, match="RRT has k = 1"):
        DSBPConfig(path_planner="rrt", path_options=IRRTConfig(k=3))
    with pytest.raises(ValueError, match="restarts"):
        DSBPConfig(restarts=-1)
    with pytest.raises(TypeError, match="Scenario"):
        DSBPPlanner.for_scenario(dsbp_env.load_scenario("obstacle_rich")).solve("obstacle_rich")  # type: ignore[arg-type]
    with pytest.warns(DeprecationWarning, match="PlanningSpace"):
        DSBPPlanner(seed=0)
    with pytest.raises(ValueError, match="other bounds or obstacles"):
        DSBPPlanner.for_scenario(dsbp_env.load_scenario("obstacle_rich")).solve(
            dsbp_env.load_scenario("narrow_passage")
        )
    assert DSBPConfig.from_dict({"vt": {"k": 6}}).vt.k == 6
