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
before the highest-priority car that blocks it in X_obs (the priority search).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planners.problem import PlanningProblem
from planners.result import Budget, PlannerStatus, PlanResult, PlanStats
from planners.space import PlanningSpace
from planners.trajectory import Trajectory

VIA_RADIUS = 1.0  # goal disc of the first leg [m]
_DRAWS = 512  # via-point candidates drawn per alternative


def sample_via_point(rng: np.random.Generator, space: PlanningSpace, path: Trajectory,
                     avoid: NDArray[np.float64] | None = None, gap: float = 0.0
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
        [np.cos(ang), np.sin(ang)])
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


def via_point_path(space: PlanningSpace, problem: PlanningProblem, via: NDArray[np.float64],
                   solve: Callable[[PlanningProblem, Budget], PlanResult], budget: Budget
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
    stats = PlanStats(first.stats.iterations + second.stats.iterations,
                      first.stats.nodes + second.stats.nodes,
                      first.stats.seconds + second.stats.seconds)
    return PlanResult(PlannerStatus.EXACT, join(first.path, second.path), second.tree, stats,
                      f"path through the via point ({via[0]:.1f}, {via[1]:.1f})")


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
