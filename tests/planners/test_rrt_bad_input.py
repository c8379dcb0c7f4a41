"""IRRT/RRT bad input: clear statuses or errors, never a hang."""

from __future__ import annotations

import time

import numpy as np
import pytest
from helpers.planning_worlds import BOUNDS, OBSTACLES, slalom_problem, space_for

from planners import Budget, IRRTPlanner, PlannerStatus, PlanningProblem, RRTPlanner


def _walled_box() -> tuple:
    """A hollow square (1 m walls) around the point (48, 28)."""
    outer = shapely_ring(39.0, 19.0, 57.0, 37.0)
    return (*OBSTACLES[:1], *outer)


def shapely_ring(x0: float, y0: float, x1: float, y1: float) -> tuple:
    w = 1.0
    return (
        ((x0, y0), (x1, y0), (x1, y0 + w), (x0, y0 + w)),
        ((x0, y1 - w), (x1, y1 - w), (x1, y1), (x0, y1)),
        ((x0, y0), (x0 + w, y0), (x0 + w, y1), (x0, y1)),
        ((x1 - w, y0), (x1, y0), (x1, y1), (x1 - w, y1)),
    )


def test_start_in_collision() -> None:
    problem = PlanningProblem.from_poses((20.0, 10.0, 0.0), (55.0, 30.0), BOUNDS, OBSTACLES)
    res = IRRTPlanner(space_for(problem), seed=0).solve(problem, Budget(max_seconds=1.0))
    assert res.status is PlannerStatus.INVALID_START and not res.success
    assert res.path.is_empty and "start" in res.message


def test_start_touching_the_bounds() -> None:
    problem = PlanningProblem.from_poses((1.0, 20.0, 0.0), (55.0, 30.0), BOUNDS, OBSTACLES)
    assert IRRTPlanner(space_for(problem)).solve(problem).status is PlannerStatus.INVALID_START


@pytest.mark.parametrize("goal", [(70.0, 10.0), (20.0, 10.0), (-5.0, 45.0)])
def test_goal_outside_or_inside_an_obstacle(goal: tuple[float, float]) -> None:
    problem = PlanningProblem.from_poses((5.0, 5.0, 0.0), goal, BOUNDS, OBSTACLES)
    res = RRTPlanner(space_for(problem), seed=0).solve(problem, Budget(max_seconds=1.0))
    assert res.status is PlannerStatus.INVALID_GOAL and res.path.is_empty


def test_walled_off_goal_is_infeasible_quickly() -> None:
    problem = PlanningProblem.from_poses(
        (5.0, 5.0, 0.0), (48.0, 28.0), BOUNDS, _walled_box(), goal_radius=2.0
    )
    t0 = time.perf_counter()
    res = IRRTPlanner(space_for(problem), seed=0).solve(problem, Budget(max_seconds=2.0))
    assert res.status is PlannerStatus.INFEASIBLE and res.path.is_empty
    assert time.perf_counter() - t0 < 2.0


def test_budget_runs_out_without_hanging() -> None:
    problem = slalom_problem()
    budget = Budget(max_iterations=3, max_seconds=None)
    res = IRRTPlanner(space_for(problem), seed=0).solve(problem, budget)
    assert res.status in (PlannerStatus.APPROXIMATE, PlannerStatus.TIMEOUT)
    assert res.stats.iterations == 3
    if res.status is PlannerStatus.APPROXIMATE:
        end = res.path.positions[-1]
        assert np.hypot(*(end - problem.goal)) < np.hypot(*(problem.start[:2] - problem.goal))
    t0 = time.perf_counter()
    res = RRTPlanner(space_for(problem), seed=0).solve(problem, Budget(max_seconds=0.05))
    assert time.perf_counter() - t0 < 0.5
    assert res.status in (PlannerStatus.EXACT, PlannerStatus.APPROXIMATE, PlannerStatus.TIMEOUT)


def test_start_in_goal_is_exact() -> None:
    problem = PlanningProblem.from_poses(
        (52.0, 30.0, 0.0), (55.0, 30.0), BOUNDS, OBSTACLES, goal_radius=4.0
    )
    res = IRRTPlanner(space_for(problem)).solve(problem)
    assert res.success and len(res.path) == 1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"k": 0}, "k must be"),
        ({"horizon": 0.0}, "horizon"),
        ({"horizon": -1.0}, "horizon"),
        ({"dt": 0.0}, "dt"),
        ({"goal_box": -2.0}, "goal_box"),
        ({"goal_bias": 1.5}, "goal_bias"),
        ({"integrator": "leapfrog"}, r"IRRTConfig.integrator must be one of \(.*got .leapfrog."),
        ({"margin": -0.1}, "margin"),
        ({"bogus": 1}, "unknown key"),
    ],
)
def test_bad_planner_settings_raise(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        IRRTPlanner(space_for(slalom_problem()), **kwargs)


def test_rrt_refuses_k_and_bad_budgets() -> None:
    with pytest.raises(ValueError, match="k = 1"):
        RRTPlanner(space_for(slalom_problem()), k=3)
    with pytest.raises(ValueError, match="max_iterations or max_seconds"):
        Budget(max_iterations=None, max_seconds=None)
    with pytest.raises(ValueError, match="max_seconds"):
        Budget(max_seconds=-1.0)
    with pytest.raises(ValueError, match="max_iterations"):
        Budget(max_iterations=0)
    with pytest.raises(TypeError, match="PlanningProblem"):
        IRRTPlanner(space_for(slalom_problem())).solve("slalom")  # type: ignore[arg-type]


def test_old_constructors_warn_and_still_plan() -> None:
    problem = slalom_problem()
    with pytest.warns(DeprecationWarning, match="PlanningSpace"):
        old = IRRTPlanner(k=4, seed=3)
    with pytest.warns(DeprecationWarning, match="PlanningSpace"):
        RRTPlanner(seed=3)
    budget = Budget(max_iterations=300, max_seconds=None)
    new = IRRTPlanner(space_for(problem), {"k": 4}, seed=3)
    a, b = old.solve(problem, budget), new.solve(problem, budget)
    assert a.status == b.status and np.array_equal(a.path.states, b.path.states)
    with pytest.raises(TypeError, match="holds no world"):
        old.solve(PlanningProblem(problem.start, problem.goal, 3.0), budget)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"speed": 0.0}, "speed"),
        ({"goal_radius": -1.0}, "goal_radius"),
        ({"bounds": (0, 0, -1, 5)}, "bounds"),
    ],
)
def test_bad_problems_raise(kwargs: dict, match: str) -> None:
    args = {"start": (1.0, 1.0, 0.0), "goal": (5.0, 5.0), "bounds": BOUNDS, **kwargs}
    bounds = args.pop("bounds")
    with pytest.raises(ValueError, match=match):
        PlanningProblem.from_poses(args.pop("start"), args.pop("goal"), bounds, (), **args)


def _big_map(side: float, goal_radius: float) -> PlanningProblem:
    posts = tuple(
        (
            (100.0 + 50 * i, 100.0),
            (110.0 + 50 * i, 100.0),
            (110.0 + 50 * i, 600.0),
            (100.0 + 50 * i, 600.0),
        )
        for i in range(10)
    )
    return PlanningProblem.from_poses(
        (10.0, 10.0, 0.0),
        (side - 20, side - 20),
        (0.0, 0.0, side, side),
        posts,
        goal_radius=goal_radius,
    )


@pytest.mark.parametrize("goal_radius", [5.0, 600.0, 1e6])
def test_large_map_set_up_is_lazy(goal_radius: float) -> None:
    # a 700 m map has 49 M cells: only the tiles the search touches are built, the goal disc is
    # clipped to the map, and the whole field (connectivity proof) is skipped on a short budget
    from planners.validity import DistanceFieldChecker

    problem = _big_map(700.0, goal_radius)
    tiles = DistanceFieldChecker(problem).tiles  # shared by every planner on this world
    before = tiles.tiles_built
    # an iteration cap as well, so that a fast machine's search does not reach more tiles
    budget = Budget(max_iterations=200, max_seconds=0.1)
    res = IRRTPlanner(space_for(problem), seed=0).solve(problem, budget)
    assert res.status in (PlannerStatus.APPROXIMATE, PlannerStatus.TIMEOUT, PlannerStatus.EXACT)
    assert tiles.tiles_built - before < 0.05 * tiles._slot.size
