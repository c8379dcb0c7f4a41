"""Path alternatives through via points and the priority reordering of DSBP's ``"alternatives"``.

A lower-priority car that VT cannot time on its path (another car runs head-on through its lane,
or it must step aside) gets other paths, each from another homotopy class in general: IRRT from
its start to a via point ``w`` (a disc of ``VIA_RADIUS``), then from the state reached there to
its goal, joined into one dynamically consistent path. Via points are drawn from the car's
``np.random.Generator``: half uniformly in the free space of the bounds, half near the original
path (a random point of it moved by 3-15 m in a random direction), which finds bays and alcoves
beside a corridor. VT, which may stop the car anywhere (``v_min = 0``), then chooses the timing:
it can wait in the bay while the other car passes.

When no alternative can be timed, :func:`promote` moves the car in the priority order to just
before the highest-priority car that blocks it in X_obs (the priority search). Before any
timing, :func:`leaders_first` puts a car that starts ahead of another on that car's path, going
the same way, before it (a follower timed first ignores its leader, who then has to get out of
the way of a car behind it).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from dsbp_env.scenarios.scenario import Scenario
from planners.problem import PlanningProblem
from planners.result import Budget, PlannerStatus, PlanResult, PlanStats
from planners.space import PlanningSpace
from planners.trajectory import Trajectory

VIA_RADIUS = 1.0  # goal disc of the first leg [m]
_DRAWS = 512  # via-point candidates drawn per alternative


def sample_via_point(
    rng: np.random.Generator,
    space: PlanningSpace,
    path: Trajectory,
    avoid: NDArray[np.float64] | None = None,
    gap: float = 0.0,
) -> NDArray[np.float64] | None:
    """A via point (2,) [m] where the car fits in any heading, at least ``gap`` + the via
    radius [m] from every point of ``avoid`` (M, 2) (the higher-priority paths: a place to wait
    beside them), or None if none of ``_DRAWS`` candidates qualifies."""
    x0, y0, x1, y1 = space.bounds
    half = _DRAWS // 2
    uniform = rng.uniform([x0, y0], [x1, y1], (half, 2))
    base = path.positions[rng.integers(path.positions.shape[0], size=_DRAWS - half)]
    ang = rng.uniform(-np.pi, np.pi, _DRAWS - half)
    near = base + rng.uniform(3.0, 15.0, _DRAWS - half)[:, None] * np.column_stack(
        [np.cos(ang), np.sin(ang)]
    )
    cand = np.empty((_DRAWS, 2))
    cand[0::2], cand[1::2] = uniform, near  # alternate the two kinds
    ok = space.checker.clearance(cand) >= 0.5 * space.params.length + space.margin
    if avoid is not None and len(avoid):
        pts = np.asarray(avoid, dtype=np.float64)[::2]
        for k in np.flatnonzero(ok):  # nearest-point test only for the candidates that fit
            ok[k] = float(np.min(np.hypot(*(pts - cand[k]).T))) >= gap + VIA_RADIUS
            if ok[k]:
                break
    hits = np.flatnonzero(ok)
    return cand[hits[0]] if hits.size else None


def join(first: Trajectory, second: Trajectory) -> Trajectory:
    """``first`` then ``second`` (which starts at ``first``'s last state), one time line."""
    t = np.concatenate([first.t, first.t[-1] + (second.t[1:] - second.t[0])])
    states = np.concatenate([first.states, second.states[1:]])
    steer = np.concatenate([first.steer[:-1], second.steer])
    return Trajectory(t, states, steer)


def via_point_path(
    space: PlanningSpace,
    problem: PlanningProblem,
    via: NDArray[np.float64],
    solve: Callable[[PlanningProblem, Budget], PlanResult],
    budget: Budget,
) -> PlanResult | None:
    """A path start -> ``via`` -> goal (both legs with ``solve``), or None if a leg fails."""
    leg1 = PlanningProblem(problem.start, via, VIA_RADIUS)
    if space.check_problem(leg1, budget) is not None:
        return None
    half = _half(budget)
    first = solve(leg1, half)
    if not first.success:
        return None
    mid = first.path.states[-1]
    leg2 = PlanningProblem(mid, problem.goal, problem.goal_radius, problem.goal_exclusions)
    second = solve(leg2, half)
    if not second.success:
        return None
    stats = PlanStats(
        first.stats.iterations + second.stats.iterations,
        first.stats.nodes + second.stats.nodes,
        first.stats.seconds + second.stats.seconds,
    )
    return PlanResult(
        PlannerStatus.EXACT,
        join(first.path, second.path),
        second.tree,
        stats,
        f"path through the via point ({via[0]:.1f}, {via[1]:.1f})",
    )


def _half(budget: Budget) -> Budget:
    its = None if budget.max_iterations is None else max(1, budget.max_iterations // 2)
    secs = None if budget.max_seconds is None else budget.max_seconds / 2
    if its is None and secs is None:
        secs = 1.0
    return Budget(its, secs)


def promote(order: tuple[int, ...], vehicle: int, blockers: set[int]) -> tuple[int, ...]:
    """``order`` with ``vehicle`` moved just before the highest-ranked of ``blockers``."""
    ranks = [order.index(b) for b in blockers if b in order and b != vehicle]
    if not ranks or min(ranks) > order.index(vehicle):
        return order
    rest = [v for v in order if v != vehicle]
    first = min(ranks)
    return (*rest[:first], vehicle, *rest[first:])


LEADER_COS = 0.5  # a leader's start heading within 60 degrees of the follower's path


def leads(scenario: Scenario, a: int, path: Trajectory) -> bool:
    """True if car ``a`` starts on ``path`` (within its car's width), ahead and the same way."""
    x, y, th = scenario.vehicles[a].start
    pos = path.positions
    if pos.shape[0] < 2:
        return False
    d = np.hypot(pos[:, 0] - x, pos[:, 1] - y)
    k = int(np.argmin(d))
    heading = float(path.states[k, 2])
    return bool(
        d[k] <= scenario.vehicles[a].params.width and k > 0 and np.cos(heading - th) > LEADER_COS
    )


def leaders_first(
    order: tuple[int, ...], scenario: Scenario, paths: dict[int, PlanResult]
) -> tuple[int, ...]:
    """``order`` with every leader (:func:`leads`) moved just before its followers.

    Stable: cars without a leader relation keep their order; at most ``n^2`` moves (a cycle of
    leaders, which cannot be all satisfied, stops there).
    """
    out = list(order)
    n = len(out)
    for _ in range(n * n):
        move = next(
            (
                (i, j)
                for i in range(n)
                for j in range(i + 1, n)
                if out[i] in paths
                and paths[out[i]].success
                and leads(scenario, out[j], paths[out[i]].path)
            ),
            None,
        )
        if move is None:
            break
        i, j = move
        out.insert(i, out.pop(j))
    return tuple(out)
