"""IRRT/RRT: returned paths reach the goal, are collision-free (exact geometry, dense) and
dynamically consistent (re-integrating the stored inputs reproduces the states)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.planning_worlds import BOUNDS, OBSTACLES, exact_clearance, slalom_problem, space_for

from dsbp_env.integrators import integrate
from dsbp_env.vehicle.params import DEFAULT_PARAMS
from planners import Budget, IRRTPlanner, PlannerStatus, RRTPlanner

# An iteration budget (not wall-clock seconds): the result does not depend on the load
# of the machine.
ITERATION_BUDGET = Budget(max_iterations=20_000, max_seconds=None)


@pytest.fixture(scope="module", params=["irrt", "rrt"])
def solved(request: pytest.FixtureRequest):
    problem = slalom_problem()
    cls = IRRTPlanner if request.param == "irrt" else RRTPlanner
    space = space_for(problem)
    results = [cls(space, seed=s).solve(problem, ITERATION_BUDGET) for s in range(3)]
    return problem, results


def test_every_run_reaches_the_goal(solved) -> None:
    problem, results = solved
    for res in results:
        assert res.status is PlannerStatus.EXACT and res.success
        end = res.path.positions[-1]
        assert np.hypot(*(end - problem.goal)) <= problem.goal_radius
        assert np.allclose(res.path.states[0], problem.start)
        assert res.stats.nodes == res.tree.n_nodes >= 2
        assert res.stats.iterations >= 1 and res.stats.seconds > 0


def test_paths_are_collision_free_when_sampled_densely(solved) -> None:
    _, results = solved
    sub = 20
    for res in results:
        tr = res.path
        dt = float(tr.t[1] - tr.t[0])
        # the true motion between samples: re-integrate each step with 20 substeps
        fine = integrate(
            "rk4",
            tr.states[:-1],
            tr.steer[:-1],
            dt / sub,
            sub,
            params=DEFAULT_PARAMS,
            return_trajectory=True,
        )  # (sub+1, M-1, 6)
        poses = fine[..., :3].reshape(-1, 3)
        clr = exact_clearance(poses, DEFAULT_PARAMS, BOUNDS, OBSTACLES)
        assert np.all(clr > 0.0), "a returned path collides"
        assert np.min(clr) >= 0.3 - 0.02  # and keeps (almost exactly) the margin


def test_reintegrating_the_inputs_reproduces_the_states(solved) -> None:
    problem, results = solved
    for res in results:
        tr = res.path
        dt = float(tr.t[1] - tr.t[0])
        assert np.allclose(np.diff(tr.t), dt)
        sub = IRRTPlanner(space_for(problem)).substeps_for(problem)
        x = tr.states[:1]
        for i in range(len(tr) - 1):
            x = integrate("rk4", x, tr.steer[i : i + 1], dt / sub, sub, params=DEFAULT_PARAMS)
            assert np.max(np.abs(x[0] - tr.states[i + 1])) < 1e-9
        assert np.all(np.abs(tr.steer) <= DEFAULT_PARAMS.max_steer + 1e-12)
        assert np.allclose(tr.states[:, 3], problem.speed)  # constant v_x


def test_tree_is_consistent(solved) -> None:
    _, results = solved
    tree = results[0].tree
    assert tree.parents[0] == -1 and np.all(tree.parents[1:] >= 0)
    assert np.all(tree.parents[1:] < np.arange(1, tree.n_nodes))
    seg = tree.segments()
    assert seg.ndim == 3 and seg.shape[1:] == (2, 2)


def test_same_seed_same_path() -> None:
    problem = slalom_problem()
    budget = Budget(max_iterations=4000, max_seconds=None)
    a = IRRTPlanner(space_for(problem), seed=7).solve(problem, budget)
    b = IRRTPlanner(space_for(problem), seed=7).solve(problem, budget)
    assert a.status == b.status and np.array_equal(a.path.states, b.path.states)


def test_irrt_grows_edges_from_ancestors_and_rrt_does_not() -> None:
    """IRRT's ancestors steer until the nearest node's extension ends, so some of its edges last
    longer than one horizon (10 steps); RRT's never do."""
    problem = slalom_problem()
    budget = Budget(max_iterations=400, max_seconds=None)
    irrt = IRRTPlanner(space_for(problem), seed=0).solve(problem, budget).tree
    rrt = RRTPlanner(space_for(problem), seed=0).solve(problem, budget).tree
    assert irrt.edges is not None and rrt.edges is not None
    assert irrt.edges.shape[1] - 1 > 10
    assert rrt.edges.shape[1] - 1 <= 10


@pytest.mark.parametrize("name", ["corridor", "bug_trap"])
def test_builtin_road_map_path_is_collision_free(name: str) -> None:
    import dsbp_env
    from planners import PlanningProblem

    sc = dsbp_env.load_scenario(name)
    problem = PlanningProblem.from_scenario(sc, 0)
    res = IRRTPlanner(space_for(problem), seed=1).solve(problem, ITERATION_BUDGET)
    assert res.success
    tr = res.path
    dt = float(tr.t[1] - tr.t[0])
    fine = integrate(
        "rk4",
        tr.states[:-1],
        tr.steer[:-1],
        dt / 10,
        10,
        params=DEFAULT_PARAMS,
        return_trajectory=True,
    )
    clr = exact_clearance(fine[..., :3].reshape(-1, 3), DEFAULT_PARAMS, sc.bounds, sc.obstacles)
    assert np.all(clr > 0.0)
