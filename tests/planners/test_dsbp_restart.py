"""DSBP restarts: ``replan="failed"`` keeps every path but the failed car's; plans stay valid."""

from __future__ import annotations

import numpy as np
import pytest

import dsbp_env
from planners.dsbp import DSBPConfig, DSBPPlanner, _Carry, _keeps_path
from planners.problem import PlanningProblem
from planners.result import Budget, PlannerStatus
from planners.separation import min_separation

# An iteration budget: the outcome does not depend on the load of the machine.
BUDGET = Budget(max_iterations=20_000, max_seconds=None)


def _scenario(seed: int):  # type: ignore[no-untyped-def]
    # four cars on a 50 m map with three obstacles; seeds 2 and 3 need restarts
    return dsbp_env.procedural_scenario(4, 3, seed, 50.0)


@pytest.mark.parametrize("seed", [2, 3])
def test_failed_policy_keeps_the_other_paths_and_succeeds(seed: int) -> None:
    sc = _scenario(seed)
    one = DSBPPlanner.for_scenario(sc, seed=seed, restarts=0).solve(sc, BUDGET)
    assert one.status is PlannerStatus.INFEASIBLE and one.attempts == 1
    failed = one.failures[0].vehicle
    res = DSBPPlanner.for_scenario(sc, seed=seed).solve(sc, BUDGET)
    assert res.success, res.message
    assert res.attempts > 1
    assert min_separation(res.trajectories, dt=0.02) >= 2 * DSBPConfig().vt.margin - 1e-6
    if res.attempts == 2:  # one restart: only the failed car has a new path
        for v in range(sc.n_vehicles):
            same = np.array_equal(
                res.plans[v].path_result.path.states, one.plans[v].path_result.path.states
            )
            assert same == (v != failed), v


def test_all_policy_replans_every_path() -> None:
    sc = _scenario(2)
    one = DSBPPlanner.for_scenario(sc, seed=2, restarts=0).solve(sc, BUDGET)
    res = DSBPPlanner.for_scenario(sc, seed=2, replan="all").solve(sc, BUDGET)
    assert res.success and res.attempts > 1
    for v in range(sc.n_vehicles):
        assert not np.array_equal(
            res.plans[v].path_result.path.states, one.plans[v].path_result.path.states
        )


def test_failed_policy_is_deterministic_per_seed() -> None:
    sc = _scenario(3)
    a = DSBPPlanner.for_scenario(sc, seed=3).solve(sc, BUDGET)
    b = DSBPPlanner.for_scenario(sc, seed=3).solve(sc, BUDGET)
    assert a.attempts == b.attempts
    for ta, tb in zip(a.trajectories, b.trajectories, strict=True):
        np.testing.assert_array_equal(ta.t_knots, tb.t_knots)
        np.testing.assert_array_equal(ta.path.states, tb.path.states)


def test_a_changed_path_forgets_the_plans_behind_it() -> None:
    carry = _Carry(cache={(0,): None, (0, 1): None, (0, 1, 2): None, (0, 2): None})  # type: ignore[dict-item]
    carry.forget({1})
    assert set(carry.cache) == {(0,), (0, 2)}


def test_replan_policy_is_checked() -> None:
    with pytest.raises(ValueError, match="replan"):
        DSBPConfig(replan="some")


def test_a_kept_path_that_ends_in_a_new_parking_place_is_planned_anew() -> None:
    sc = _scenario(2)
    res = DSBPPlanner.for_scenario(sc, seed=2, goal_policy="park").solve(sc, BUDGET)
    assert res.success, res.message
    paths = {v: p.path_result for v, p in enumerate(res.plans)}
    v = res.order[-1]
    end = paths[v].path.poses[-1]
    free = PlanningProblem.from_scenario(sc, v)
    assert _keeps_path(v, {res.order[0]}, paths, free, sc)  # not to re-plan, ends where allowed
    assert not _keeps_path(v, {v}, paths, free, sc)  # to re-plan
    assert not _keeps_path(v, None, paths, free, sc)  # every car re-planned
    taken = free.excluding(np.array([[end[0], end[1], end[2], 2.5, 1.0]]))
    assert not _keeps_path(v, {res.order[0]}, paths, taken, sc)  # its end is now a car's place
