"""Goal policy "park": parked cars are static obstacles from their arrival on (X_obs, VT, DSBP),
paths do not end in another car's parking place, and dense exact checks hold with cars parked."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers.vt_synthetic import straight_path

from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from planners import (
    Budget,
    DSBPConfig,
    DSBPPlanner,
    PathTimeSpace,
    PlannerStatus,
    TimedTrajectory,
    TimingProblem,
    VTConfig,
    VTPlanner,
)
from planners.dp_timing import earliest_arrival
from planners.separation import min_separation
from planners.timing_lattice import TimingLattice
from planners.xobs import compute_xobs

# An iteration budget (not wall-clock seconds): the result does not depend on the load
# of the machine.
ITERATION_BUDGET = Budget(max_iterations=20_000, max_seconds=None)


def test_a_parked_car_is_present_for_ever_and_blocks_its_columns() -> None:
    hp_path = straight_path((0.0, 0.0), 0.0, 30.0)  # ends at (30, 0)
    hp = TimedTrajectory.constant_speed(hp_path, 10.0, vehicle=0)  # arrives at t = 3 s
    parked = dataclasses.replace(hp, parks=True)
    assert not hp.is_present(10.0) and parked.is_present(10.0)
    np.testing.assert_allclose(parked.pose_at(10.0), [30.0, 0.0, 0.0], atol=1e-9)
    mine = straight_path((30.0, -20.0), np.pi / 2, 40.0)  # crosses (30, 0) at s = 20 m
    leave = compute_xobs(mine, [hp])
    park = compute_xobs(mine, [parked])
    assert not leave.tail.any() and park.tail.any()
    cols = np.flatnonzero(park.tail)
    assert cols.min() * park.ds < 20.0 < (cols.max() + 1) * park.ds
    # the columns are blocked from the arrival row on, also far beyond the stored rows
    s_mid = np.full(3, 20.0)
    assert not park.range_blocked(np.array([0, 0, 0]), s_mid - 30, s_mid - 29).any()
    assert park.range_blocked(np.array([61, 200, 10**6]), s_mid, s_mid).all()
    assert not leave.range_blocked(np.array([200]), np.array([20.0]), np.array([20.0]))[0]
    assert park.end_clear_time() == 0.0 and leave.end_clear_time() == 0.0


def test_vt_waits_to_park_until_its_place_stays_clear() -> None:
    # the higher-priority car drives through the end of my path at t = 5.5..6.5 s; parked
    # there earlier I would be hit, so in park mode I may arrive only after it has passed
    hp = TimedTrajectory.constant_speed(straight_path((-60.0, 0.0), 0.0, 120.0), 10.0, vehicle=0)
    mine = straight_path((0.0, -30.0), np.pi / 2, 30.0)  # ends at (0, 0), reached at 3 s
    leave = VTPlanner(PathTimeSpace(mine, [hp], vehicle=1), VTConfig(), seed=0).solve(
        TimingProblem(), ITERATION_BUDGET
    )
    park_cfg = VTConfig(goal_policy="park")
    park = VTPlanner(PathTimeSpace(mine, [hp], vehicle=1), park_cfg, seed=0).solve(
        TimingProblem(), ITERATION_BUDGET
    )
    assert leave.success and park.success, (leave.message, park.message)
    assert park.timing.parks and not leave.timing.parks
    clear = park.xobs.end_clear_time()
    assert 5.5 < clear < 7.5
    assert leave.arrival_time < clear <= park.arrival_time + 1e-9
    assert min_separation([hp, park.timing], 0.02) >= 0.5 - 1e-6
    lat = TimingLattice.build(
        park.xobs, step=0.2, v_min=0.0, v_max=10.0, a_max=3.0, start_speed=10.0, parks=True
    )
    dp = earliest_arrival(lat)
    assert dp.feasible and clear - 1e-9 <= dp.arrival_time <= park.arrival_time + 1e-9


def test_vt_refuses_to_park_in_a_parked_cars_place() -> None:
    hp = TimedTrajectory.constant_speed(
        straight_path((-30.0, 0.0), 0.0, 30.0), 10.0, vehicle=0, parks=True
    )  # parks at (0, 0)
    mine = straight_path((0.0, -20.0), np.pi / 2, 19.0)  # ends 1 m from it
    res = VTPlanner(
        PathTimeSpace(mine, [hp], vehicle=1), VTConfig(goal_policy="park"), seed=0
    ).solve(TimingProblem(), ITERATION_BUDGET)
    assert res.status is PlannerStatus.INFEASIBLE and "parked" in res.message


def _parking_conflict() -> Scenario:
    # car 1 (lower priority) would park at (60, ~41), on car 0's lane, before car 0 passes
    return Scenario(
        name="park_on_lane",
        bounds=(0.0, 0.0, 100.0, 80.0),
        obstacles=(),
        vehicles=(
            VehicleSpec(start=(5.0, 40.0, 0.0), goal=(95.0, 40.0), goal_radius=3.0, priority=0),
            VehicleSpec(
                start=(60.0, 8.0, np.pi / 2), goal=(60.0, 44.0), goal_radius=3.0, priority=1
            ),
            VehicleSpec(
                start=(30.0, 72.0, -np.pi / 2), goal=(30.0, 42.0), goal_radius=3.0, priority=2
            ),
        ),
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dsbp_park_plans_are_apart_with_cars_parked(seed: int) -> None:
    sc = _parking_conflict()
    park = DSBPPlanner.for_scenario(sc, DSBPConfig(goal_policy="park"), seed=seed).solve(
        sc, ITERATION_BUDGET
    )
    assert park.status is PlannerStatus.EXACT, park.message
    trajs = park.trajectories
    assert all(tr.parks for tr in trajs)
    # dense exact check at 0.02 s with every car staying at its goal after arrival
    assert min_separation(trajs, dt=0.02) >= 2 * 0.25 - 1e-6
    ends = [tr.pose_at(tr.t_end) for tr in trajs]
    for i in range(3):  # no car ends in another's parking place
        for j in range(i + 1, 3):
            assert np.hypot(*(ends[i][:2] - ends[j][:2])) > 1.8


def test_leave_plans_judged_by_the_park_rule_can_collide() -> None:
    # the paper's "leave" plans ignore parked cars: judged with cars staying at their goals,
    # some of them let car 0 drive into parked car 1
    sc = _parking_conflict()
    gaps = []
    for seed in range(3):
        leave = DSBPPlanner.for_scenario(sc, seed=seed).solve(sc, ITERATION_BUDGET)
        assert leave.success and not any(tr.parks for tr in leave.trajectories)
        assert min_separation(leave.trajectories, dt=0.02) >= 0.5 - 1e-6
        as_parked = [dataclasses.replace(tr, parks=True) for tr in leave.trajectories]
        gaps.append(min_separation(as_parked, dt=0.02))
    assert min(gaps) == 0.0


def test_goal_policy_is_checked() -> None:
    with pytest.raises(ValueError, match="goal_policy"):
        DSBPConfig(goal_policy="stay")
    with pytest.raises(ValueError, match="goal_policy"):
        VTConfig(goal_policy="stay")
    with pytest.raises(ValueError, match="differs"):
        DSBPConfig(goal_policy="leave", vt=VTConfig(goal_policy="park"))
    assert DSBPConfig(goal_policy="park").vt.goal_policy == "park"


def test_irrt_paths_do_not_end_in_an_excluded_parking_place() -> None:
    from helpers.planning_worlds import slalom_problem, space_for

    from planners import IRRTPlanner
    from planners.xobs import rect_overlap

    base = slalom_problem()  # goal disc of 3 m around (55, 30)
    taken = np.array([[55.0, 28.5, 0.0, 2.25 + 1.0, 0.9 + 1.0]])  # a parked car, grown 1 m
    problem = base.excluding(taken)
    space = space_for(base)
    for seed in range(2):
        res = IRRTPlanner(space, seed=seed).solve(problem, ITERATION_BUDGET)
        assert res.success, res.message
        end = res.path.poses[-1]
        assert np.hypot(*(end[:2] - base.goal)) <= base.goal_radius
        assert not rect_overlap(
            end[None, :2],
            end[None, 2],
            np.array([[2.25, 0.9]]),
            taken[:, :2],
            taken[:, 2],
            taken[:, 3:],
        )[0]
