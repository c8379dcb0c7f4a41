"""The compiled VT iterations equal the NumPy formulation, and X_obs pruning is exact."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.vt_reference import ReferenceVTPlanner, reference_earliest_arrival
from helpers.vt_synthetic import arc_path, straight_path

from planners.dp_timing import DPSearch, earliest_arrival
from planners.path_time_space import PathTimeSpace, TimingProblem
from planners.result import Budget
from planners.timed_trajectory import TimedTrajectory
from planners.timing_lattice import TimingLattice
from planners.trajectory import Trajectory
from planners.vt import VTConfig, VTPlanner
from planners.xobs import compute_xobs


def _instance(
    seed: int, n_obstacles: int | None = None, parks: bool | None = None
) -> tuple[Trajectory, list[TimedTrajectory]]:
    """A random path (straight or an arc) crossed by a few higher-priority cars."""
    rng = np.random.default_rng(seed)
    if rng.random() < 0.5:
        path = straight_path((0.0, 0.0), 0.0, float(rng.uniform(30.0, 70.0)))
    else:
        path = arc_path((0.0, 25.0), 25.0, -np.pi / 2, float(rng.uniform(-1.2, 0.3)))
    n_obstacles = int(rng.integers(1, 5)) if n_obstacles is None else n_obstacles
    obstacles = []
    for j in range(n_obstacles):
        x = float(rng.uniform(8.0, 30.0))
        heading = float(rng.uniform(0.3, np.pi - 0.3))
        start = (x - 25.0 * np.cos(heading), -25.0 * np.sin(heading))
        ob = straight_path(start, heading, float(rng.uniform(35.0, 60.0)))
        speed = float(rng.uniform(4.0, 10.0))
        stays = bool(rng.random() < 0.3) if parks is None else parks
        tt = TimedTrajectory.constant_speed(ob, speed, vehicle=j)
        obstacles.append(
            TimedTrajectory(ob, tt.t_knots, tt.s_knots, tt.v_knots, vehicle=j, parks=stays)
        )
    return path, obstacles


def _config(seed: int) -> VTConfig:
    rng = np.random.default_rng(1000 + seed)
    return VTConfig(
        k=int(rng.choice([1, 4, 7, 10])),
        speed_levels_per_step=int(rng.choice([1, 2])),
        max_edge_time=float(rng.choice([0.2, 0.6, 1.0])),
        line_sample_speed=str(rng.choice(["slope", "max"])),
        feasibility_check_after=int(rng.choice([30, 500])),
        goal_policy=str(rng.choice(["leave", "park"])),
        dp_when_stuck=False,
        dp_states_per_iteration=10**9,  # the whole DP at the check, as in the reference
    )


def _same(a, b) -> None:
    """Same VT outcome. An INFEASIBLE proof may come later in ``a`` (the DP runs alongside VT
    there, all at once in the reference): then ``a``'s tree extends ``b``'s."""
    assert a.status is b.status
    n = b.stats.nodes
    if a.status.value == "infeasible":
        assert a.stats.iterations >= b.stats.iterations and a.stats.nodes >= n
    else:
        assert a.stats.iterations == b.stats.iterations and a.stats.nodes == n
    assert np.array_equal(a.tree.positions[:n], b.tree.positions)
    assert np.array_equal(a.tree.parents[:n], b.tree.parents)
    assert np.array_equal(a.tree.edges[:n], b.tree.edges)
    if a.timing is None:
        assert b.timing is None
        return
    assert a.arrival_time == b.arrival_time
    for name in ("t_knots", "s_knots", "v_knots"):
        assert np.array_equal(getattr(a.timing, name), getattr(b.timing, name))


@pytest.mark.parametrize("seed", range(24))
def test_compiled_vt_equals_numpy_formulation(seed: int) -> None:
    path, obstacles = _instance(seed)
    cfg = _config(seed)
    space = PathTimeSpace(path, obstacles)
    budget = Budget(
        max_iterations=int(np.random.default_rng(seed).choice([7, 64, 65, 1500])), max_seconds=None
    )
    fast = VTPlanner(space, cfg, seed=seed)
    ref = ReferenceVTPlanner(space, cfg, seed=seed)
    _same(fast.solve(TimingProblem(10.0), budget), ref.solve(TimingProblem(10.0), budget))
    # the generators are left in the same place (the draws of the iterations made)
    assert fast.rng.random() == ref.rng.random()


@pytest.mark.parametrize("seed", range(16))
def test_xobs_pruning_is_exact(seed: int) -> None:
    path, obstacles = _instance(100 + seed, n_obstacles=int(seed % 5) + 1)
    pruned = compute_xobs(path, obstacles, prune=True)
    dense = compute_xobs(path, obstacles, prune=False)
    for name in ("occupied", "blocker", "tail", "tail_blocker"):
        assert np.array_equal(getattr(pruned, name), getattr(dense, name)), name
    # so VT times the car identically (timing, or the same failure) under both goal policies
    for policy in ("leave", "park"):
        cfg = VTConfig(goal_policy=policy, feasibility_check_after=200, dp_when_stuck=False)
        results = []
        for grid in (pruned, dense):
            space = PathTimeSpace(path, obstacles, xobs=grid)
            results.append(
                VTPlanner(space, cfg, seed=seed).solve(
                    TimingProblem(10.0), Budget(max_iterations=2000, max_seconds=None)
                )
            )
        _same(*results)


def test_xobs_pruning_skips_far_pairs_but_keeps_near_ones() -> None:
    path = straight_path((0.0, 0.0), 0.0, 60.0)
    far = TimedTrajectory.constant_speed(straight_path((0.0, 40.0), 0.0, 60.0), 10.0, vehicle=0)
    cross = TimedTrajectory.constant_speed(
        straight_path((30.0, -20.0), np.pi / 2, 40.0), 10.0, vehicle=1
    )
    grid = compute_xobs(path, [far, cross])
    assert not np.any(grid.blocker == 0)
    assert np.any(grid.blocker == 1)
    assert np.array_equal(grid.occupied, compute_xobs(path, [far, cross], prune=False).occupied)


@pytest.mark.parametrize("seed", range(16))
def test_compiled_dp_equals_numpy_formulation(seed: int) -> None:
    path, obstacles = _instance(200 + seed)
    cfg = _config(seed)
    grid = compute_xobs(path, obstacles)
    start = float(np.random.default_rng(seed).choice([0.0, 4.0, 10.0]))
    lat = TimingLattice.build(
        grid,
        step=cfg.time_step,
        v_min=cfg.v_min,
        v_max=10.0,
        a_max=cfg.a_max,
        start_speed=start,
        q=cfg.speed_levels_per_step,
        parks=cfg.goal_policy == "park",
    )
    fast, ref = earliest_arrival(lat), reference_earliest_arrival(lat)
    assert (
        fast.feasible,
        fast.arrival_time,
        fast.arrival_fraction,
        fast.message,
        fast.states_expanded,
    ) == (ref.feasible, ref.arrival_time, ref.arrival_fraction, ref.message, ref.states_expanded)
    assert np.array_equal(fast.levels, ref.levels)
    for a, b in zip(fast.knots, ref.knots, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("seed", range(6))
def test_dp_in_pieces_equals_one_run(seed: int) -> None:
    path, obstacles = _instance(300 + seed)
    lat = TimingLattice.build(
        compute_xobs(path, obstacles), step=0.2, v_min=0.0, v_max=10.0, a_max=3.0, start_speed=10.0
    )
    whole = earliest_arrival(lat)
    pieces = DPSearch(lat)
    while not pieces.done:
        pieces.advance(int(np.random.default_rng(seed).integers(1, 500)))
    res = pieces.result()
    assert (res.feasible, res.arrival_time, res.message, res.states_expanded) == (
        whole.feasible,
        whole.arrival_time,
        whole.message,
        whole.states_expanded,
    )
    assert np.array_equal(res.levels, whole.levels)


def test_vt_returns_the_dp_timing_when_the_dp_ends_first() -> None:
    path, obstacles = _instance(7, n_obstacles=3, parks=False)
    space = PathTimeSpace(path, obstacles)
    lat = TimingLattice.build(
        space.xobs, step=0.2, v_min=0.0, v_max=10.0, a_max=3.0, start_speed=10.0
    )
    dp = earliest_arrival(lat)
    assert dp.feasible
    cfg = VTConfig(feasibility_check_after=1, dp_states_per_iteration=10**9)
    res = VTPlanner(space, cfg, seed=0).solve(TimingProblem(10.0), Budget(max_iterations=50))
    assert res.success and "dynamic-programming" in res.message
    assert res.arrival_time == dp.arrival_time
    off = VTPlanner(space, cfg, seed=0, dp_when_stuck=False).solve(
        TimingProblem(10.0), Budget(max_iterations=50, max_seconds=None)
    )
    assert "dynamic-programming" not in off.message


def _with_reverse_run(path: Trajectory, seed: int) -> Trajectory:
    """``path`` with a middle run driven in reverse at 2 m/s (speed caps and two cusps)."""
    rng = np.random.default_rng(seed)
    states = path.states.copy()
    n = len(path)
    a = int(rng.integers(1, n // 2))
    b = int(rng.integers(a + 1, n))
    states[a:b, 3] = -2.0
    return Trajectory(path.t, states, path.steer)


@pytest.mark.parametrize("seed", range(8))
def test_compiled_vt_and_dp_respect_speed_caps_as_numpy_does(seed: int) -> None:
    path, obstacles = _instance(400 + seed)
    path = _with_reverse_run(path, seed)
    cfg = _config(seed)
    space = PathTimeSpace(path, obstacles)
    budget = Budget(max_iterations=1500, max_seconds=None)
    fast = VTPlanner(space, cfg, seed=seed).solve(TimingProblem(10.0), budget)
    ref = ReferenceVTPlanner(space, cfg, seed=seed).solve(TimingProblem(10.0), budget)
    _same(fast, ref)
    assert fast.lattice is not None and fast.lattice.caps is not None
    a, b = earliest_arrival(fast.lattice), reference_earliest_arrival(fast.lattice)
    assert (a.feasible, a.arrival_time, a.states_expanded) == (
        b.feasible,
        b.arrival_time,
        b.states_expanded,
    )
