"""Step-aside detours: pockets beside the path, tracked detours, and DSBP's step-aside mode."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from helpers.vt_synthetic import straight_path

from dsbp_env.geometry import footprint_corners
from planners import Budget, DSBPConfig, DSBPPlanner, PlannerStatus, PlanningProblem, PlanningSpace
from planners.experiments.benchmark_set import make_instance, verify
from planners.step_aside import detour_paths, find_pockets
from planners.timed_trajectory import TimedTrajectory


def _corridor() -> tuple[PlanningSpace, PlanningProblem, TimedTrajectory]:
    """swap2's corridor (y 17..23, a bay above), car 0's problem and car 1 driving head-on."""
    sc = make_instance("swap2", 0)
    space = DSBPConfig().path_space(PlanningSpace.from_scenario(sc), sc.vehicles[0].params)
    problem = PlanningProblem.from_scenario(sc, 0)
    start = sc.vehicles[1].start
    other = TimedTrajectory.constant_speed(
        straight_path(start[:2], np.pi, start[0] - 9.0, v=8.0), 8.0, vehicle=1
    )
    return space, problem, other


def _own_path(problem: PlanningProblem) -> object:
    return straight_path(
        problem.start[:2], 0.0, float(problem.goal[0] - problem.start[0]) - 2.0, v=problem.speed
    )


def test_pockets_lie_in_the_bay_and_clear_the_opposing_path() -> None:
    space, problem, other = _corridor()
    path = _own_path(problem)
    pockets = find_pockets(space, path, [other], clearance=1.0, max_pockets=6)
    assert pockets
    half = np.array([2.25 + 1.0, 0.9 + 1.0])
    for s, d in pockets:
        x, y, th = path.pose_at_s(s)
        assert d > 0 and y + d > 23.0 - 0.9  # above the corridor's upper wall: in the bay
        pocket = shapely.Polygon(footprint_corners(np.array([[x, y + d, th]]), *2 * half)[0])
        lane = shapely.LineString(other.path.positions).buffer(0.9 + 1e-6)
        assert not pocket.intersects(lane)
    assert not find_pockets(space, path, [], clearance=1.0, max_pockets=3)  # no need


def test_pockets_go_deeper_than_the_least_clear_offset_where_there_is_room() -> None:
    from planners.step_aside import DEPTH, OFFSET_STEP

    space, problem, other = _corridor()  # swap2's bay is 9 m deep: room to go deeper
    path = _own_path(problem)
    pockets = find_pockets(space, path, [other], clearance=1.0, max_pockets=6)
    half = np.array([2.25 + 1.0, 0.9 + 1.0])
    lane = shapely.LineString(other.path.positions).buffer(0.9 + 1e-6)
    for s, d in pockets:
        x, y, th = path.pose_at_s(s)
        least = d - DEPTH  # one offset step nearer is not clear
        nearer = footprint_corners(np.array([[x, y + least - OFFSET_STEP, th]]), *2 * half)[0]
        assert shapely.Polygon(nearer).intersects(lane)
        assert space.is_valid(np.array([[x, y + d, th], [x, y + least, th]])).all()


def test_a_short_alcove_is_deep_enough_for_a_single_pass() -> None:
    sc = make_instance("alcove", 1)  # its least clear offsets gave no timing in one pass
    res = DSBPPlanner.for_scenario(
        sc, DSBPConfig(mode="alternatives", goal_policy="park", restarts=0), seed=1
    ).solve(sc, Budget(max_seconds=60.0))
    assert res.status is PlannerStatus.EXACT, res.message
    assert all(verify(sc, list(res.trajectories)).values())


def test_detours_are_valid_tracked_paths_to_the_goal() -> None:
    space, problem, other = _corridor()
    out = detour_paths(space, problem, _own_path(problem), [other], clearance=0.55)
    assert out
    walls = shapely.union_all([shapely.Polygon(p) for p in space.obstacles])
    for res in out:
        path = res.path
        assert res.status is PlannerStatus.EXACT and "step-aside" in res.message
        assert np.hypot(*(path.positions[-1] - problem.goal)) <= problem.goal_radius
        assert np.all(np.diff(path.t) > 0) and np.allclose(path.states[:, 3], problem.speed)
        polys = shapely.polygons(footprint_corners(path.poses, 4.5 + 0.5, 1.8 + 0.5))
        assert not np.any(shapely.intersects(polys, walls))  # the static margin holds
    assert max(res.path.positions[:, 1].max() for res in out) > 22.5  # pulled over


@pytest.mark.parametrize(("category", "seed"), [("swap2", 0), ("alcove", 2)])
def test_step_aside_mode_solves_a_head_on_swap_verified(category: str, seed: int) -> None:
    sc = make_instance(category, seed)
    for policy in ("leave", "park"):
        res = DSBPPlanner.for_scenario(
            sc, DSBPConfig(mode="alternatives", goal_policy=policy), seed=seed
        ).solve(sc, Budget(max_seconds=60.0))
        assert res.status is PlannerStatus.EXACT, res.message
        checks = verify(sc, list(res.trajectories))
        assert checks["obstacle_clear"] and checks["cars_apart"]
        assert checks["cars_apart_parked"] or policy == "leave"
        detoured = [p for p in res.plans if "step-aside" in p.path_result.message]
        assert detoured  # some car pulled over (the paper's mode cannot do that)


def test_paper_mode_cannot_time_the_swap() -> None:
    sc = make_instance("swap2", 0)
    res = DSBPPlanner.for_scenario(sc, DSBPConfig(restarts=0), seed=0).solve(
        sc, Budget(max_seconds=30.0)
    )
    assert res.status is PlannerStatus.INFEASIBLE, res.message
    assert res.failures[0].stage == "timing"
