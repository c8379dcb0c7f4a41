"""Kinodynamic IRRT (the paper's Algorithm 1) and the RRT baseline (the same code with K = 1).

Each iteration: draw a sample (goal-biased), find the nearest tree node, form the K-nearest
vector (Definition 1: that node, its parent and up to K - 2 further ancestors; fewer near the
root), steer from every member toward the sample and integrate the dynamic bicycle model over
the horizon in one batch, drop the extensions that collide (every step and the interpolated
poses between, one batched validity call), and add the one with the least
``F = g + H`` (Definition 2: ``g`` travelled distance from the start, ``H`` straight-line
distance to the goal centre) with the member it grew from as its parent.

Documented choices where the paper is garbled or silent:

1. Goal bias. The paper draws ``rho`` in [0, 1] and samples the terminal zone when
   ``rho >= rho'``; its formula for that sample is garbled (``goal_x + a + rho 2a``). Here, with
   probability ``goal_bias = 1 - rho'`` (default 0.2, i.e. ``rho' = 0.8``) the sample is
   uniform in the square ``[goal - a, goal + a]^2`` (``a = goal_box``, default 10 m), clipped to
   the bounds; otherwise uniform in the bounds.
2. Nearest uses the position distance only (as the paper: "the nearest point"), no heading.
3. Steering: one constant pure-pursuit angle per extension (see ``planners.steer``), at the
   constant speed ``v_x`` of the problem; ``v_x`` stays in the 6-vector.
4. Termination: the goal region is the scenario's goal disc (the environment's rule: the centre
   within ``goal_radius``), not the paper's ``||p - goal|| <= a``. An extension that enters the
   disc is cut at its first step inside. If several collision-free members reach the disc, the
   one with the least ``g`` at entry is kept.
5. ``g`` is the arc length of the integrated positions; ``H`` uses the goal centre.
6. Budget exhausted: ``APPROXIMATE`` with the path to the node nearest the goal if that node is
   nearer than the start, else ``TIMEOUT`` with an empty path. Before searching, the start and
   the goal disc must lie in one 8-connected free component of the distance field (the cells
   where a margin-respecting centre can be), else ``INFEASIBLE``.
7. The returned path has one sample per planner step ``dt`` (default 0.1 s); each step is
   ``substeps`` integrator steps (default: the fewest that the linear stability rule allows at
   the problem's speed, see ``planners.steer.stable_substeps``; one at the paper's 10 m/s with
   rk4). Re-integrating the inputs step by step, each as ``substeps`` steps of
   ``dt / substeps``, reproduces the states.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import choice, flag, integer, real, validate_fields
from dsbp_env.errors import ConfigError
from dsbp_env.integrators import INTEGRATORS
from planners.problem import PlanningProblem
from planners.result import Budget, PlannerStatus, PlanResult, PlanStats, Tree
from planners.space import PlanningSpace
from planners.trajectory import Trajectory
from planners.tree import TreeBuffer


@dataclass(frozen=True)
class IRRTConfig:
    """Settings of the IRRT/RRT planners (``RRTPlanner`` is this with ``k = 1``)."""

    k: int = integer(4, lo=1)  # length of the K-nearest vector (1 = plain RRT)
    goal_bias: float = real(0.2, 0.0, 1.0)  # probability 1 - rho' of sampling the goal square
    goal_box: float = real(10.0, lo=0.0, lo_open=True)  # half side a of the goal square [m]
    horizon: float = real(1.0, lo=0.0, lo_open=True)  # duration of one extension [s]
    dt: float = real(0.1, lo=0.0, lo_open=True)  # planner step: path sample and steering
    # update interval [s]
    substeps: int | None = integer(None, lo=1, optional=True)  # integrator steps per dt;
    # None: from the stability rule
    integrator: str = choice("rk4", INTEGRATORS)  # one of dsbp_env.integrators.INTEGRATORS
    margin: float = real(0.3, lo=0.0)  # guaranteed clearance of the exact footprint [m]
    resolution: float = real(0.1, lo=0.0, lo_open=True)  # distance-field cell side [m]
    n_discs: int = integer(5, lo=1)  # discs covering the footprint
    n_interp: int = integer(4, lo=1)  # checked poses per integration step (3 interpolated
    # between steps)
    lookahead: float | None = real(None, lo=0.0, lo_open=True, optional=True)  # pure-pursuit
    # look-ahead [m]; None: v_x * horizon
    batch: int = integer(8, lo=1)  # samples extended per round in one integration call (1 =
    # sequential)
    match_frontier: bool = flag(True)  # ancestors integrate until the nearest node's
    # extension ends

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.horizon < self.dt - 1e-12:
            raise ConfigError(
                f"IRRTConfig.horizon ({self.horizon} s) must be >= dt ({self.dt} s)")

    @property
    def n_steps(self) -> int:
        """Integration steps per extension, ``round(horizon / dt)``."""
        return max(round(self.horizon / self.dt), 1)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> IRRTConfig:
        """Build from a dict; unknown keys raise a ValueError naming them."""
        return cls(**checked_config_dict(cls, data))

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form."""
        return asdict(self)


class IRRTPlanner:
    """IRRT (paper's Algorithm 1): extend from the nearest node and its K - 1 ancestors.

    ``IRRTPlanner(space, config, *, seed)``: ``space`` is the car's
    :class:`planners.space.PlanningSpace` (world, car, validity checker); ``config`` an
    :class:`IRRTConfig` or a dict of its fields (keyword ``options`` override single fields);
    ``seed`` seeds the planner's one ``np.random.Generator`` (successive ``solve`` calls
    continue its stream). Without a space (the deprecated form, e.g. ``IRRTPlanner(k=4,
    seed=0)``) the space is built at ``solve`` from the problem's world hint with the config's
    ``margin``, ``resolution`` and ``n_discs``.
    """

    name = "IRRT"

    def __init__(
        self,
        space: PlanningSpace | None = None,
        config: IRRTConfig | dict[str, Any] | None = None,
        *,
        seed: int | None = None,
        **options: Any,
    ) -> None:
        if not isinstance(space, PlanningSpace):
            if space is not None:  # the old first positional argument, k
                options = {"k": space, **options}
            warnings.warn(f"{type(self).__name__}() without a PlanningSpace is deprecated; use "
                          f"{type(self).__name__}(space, config, seed=...)",
                          DeprecationWarning, stacklevel=2)
            space = None
        self.space = space
        self.config = _merged_config(config, self._fixed_options(options))
        self.rng = np.random.default_rng(seed)

    @staticmethod
    def _fixed_options(options: dict[str, Any]) -> dict[str, Any]:
        return options

    def _space_for(self, problem: PlanningProblem) -> PlanningSpace:
        if self.space is not None:
            return self.space
        hint = problem.world_hint
        if hint is None:
            raise TypeError(f"{type(self).__name__} has no PlanningSpace and the problem holds "
                            "no world; build the planner as "
                            f"{type(self).__name__}(space, config, seed=...)")
        c = self.config
        return PlanningSpace(hint[0], hint[1], hint[2], margin=c.margin,
                             resolution=c.resolution, n_discs=c.n_discs)

    def solve(self, problem: PlanningProblem, budget: Budget | None = None) -> PlanResult:
        """Plan from ``problem.start`` to its goal disc within ``budget`` (default 5 s)."""
        if not isinstance(problem, PlanningProblem):
            raise TypeError(f"solve needs a PlanningProblem, got {type(problem).__name__}")
        budget = Budget() if budget is None else budget
        if not isinstance(budget, Budget):
            raise TypeError(f"budget must be a Budget, got {type(budget).__name__}")
        t0 = time.perf_counter()
        cfg = self.config
        space = self._space_for(problem)
        start = np.array(problem.start, dtype=np.float64)
        goal = np.asarray(problem.goal, dtype=np.float64)
        n_steps = cfg.n_steps
        tree = TreeBuffer(start)

        def done(status: PlannerStatus, path: Trajectory, message: str, it: int) -> PlanResult:
            stats = PlanStats(it, tree.n, time.perf_counter() - t0)
            return PlanResult(status, path, tree.to_tree(), stats, message)

        early = space.check_problem(problem, budget, t0)
        if early is not None:
            status, message = early
            return done(status, Trajectory.empty(), message, 0)
        r_goal = problem.goal_radius
        end_ok = _end_check(problem, space)
        if math.hypot(*(start[:2] - goal)) <= r_goal and (end_ok is None or end_ok(start[None])[0]):
            return done(PlannerStatus.EXACT, tree.trajectory_to(0, cfg.dt),
                        "start already in the goal region", 0)

        lookahead = cfg.lookahead if cfg.lookahead is not None else problem.speed * cfg.horizon
        x_min, y_min, x_max, y_max = space.bounds
        lo = np.array([x_min, y_min])
        hi = np.array([x_max, y_max])
        g_lo = np.maximum(goal - cfg.goal_box, lo)
        g_hi = np.minimum(goal + cfg.goal_box, hi)
        rng, k, dt, method, q = self.rng, cfg.k, cfg.dt, cfg.integrator, cfg.n_interp
        n_sub = self._substeps(space, problem)
        batch = cfg.batch
        max_lag = (k - 1) * n_steps
        h_start = float(np.hypot(*(start[:2] - goal)))
        h_best, best = h_start, 0
        it = 0
        max_s, max_it = budget.max_seconds, budget.max_iterations
        clock = time.perf_counter
        cols = np.arange(batch * k)
        deadline = math.inf if max_s is None else t0 + max_s
        while True:
            if max_it is not None and it >= max_it:
                break
            if max_s is not None and clock() - t0 >= max_s:
                break
            b = batch if max_it is None else min(batch, max_it - it)
            it += b
            r = b * k
            # --- samples, nearest nodes and K-nearest vectors (b, k); -1 past the root
            use_goal = rng.random(b) < cfg.goal_bias
            samples = np.where(use_goal[:, None], rng.uniform(g_lo, g_hi, (b, 2)),
                               rng.uniform(lo, hi, (b, 2)))
            near = tree.nearest(samples)
            kv = tree.k_nearest_vectors(near, k)
            exists = (kv >= 0).reshape(r)
            rows = np.maximum(kv, 0).reshape(r)
            target = np.repeat(samples, k, axis=0)
            # --- steer and integrate every member in one batch (frontier-matched durations)
            x0 = tree.states[rows]
            if cfg.match_frontier:
                lag = np.repeat(tree.step[near], k) - tree.step[rows]
                n_lim = np.where(lag <= max_lag, n_steps + lag, 0)
            else:
                n_lim = np.full(r, n_steps)
            n_lim = np.where(exists, n_lim, 0)
            ext = space.propagate_while_valid(
                x0, target, n_lim, dt=dt, method=method, lookahead=lookahead, n_interp=q,
                goal=goal, goal_radius=r_goal, n_sub=n_sub, end_allowed=end_ok,
                deadline=deadline)
            ok = ext.ok
            if not ok.any():
                continue
            traj, steer, n_i = ext.traj, ext.steer, ext.n_used
            # --- costs F = g + H at each member's end; goal entry along the way
            xy = traj[:, :, :2]
            step_len = np.hypot(xy[1:, :, 0] - xy[:-1, :, 0], xy[1:, :, 1] - xy[:-1, :, 1])
            arc = np.concatenate([np.zeros((1, r)), np.cumsum(step_len, axis=0)])  # (n+1, r)
            g_end = tree.g[rows] + arc[n_i, cols[:r]]
            at_goal = ok & (ext.goal_step > 0)
            if at_goal.any():
                j = int(np.argmin(np.where(at_goal, g_end, np.inf)))
                m = int(n_i[j])
                node = tree.add(traj[m, j][None], rows[j : j + 1], g_end[j : j + 1],
                                tree.step[rows[j : j + 1]] + m, [traj[1 : m + 1, j].copy()],
                                [steer[:m, j].copy()])[0]
                return done(PlannerStatus.EXACT, tree.trajectory_to(int(node), dt),
                            "reached the goal region", it)
            end_xy = traj[n_i, cols[:r], :2]
            h_end = np.hypot(end_xy[:, 0] - goal[0], end_xy[:, 1] - goal[1])
            f = np.where(ok, g_end + h_end, np.inf).reshape(b, k)
            choice = np.argmin(f, axis=1)
            keep = np.isfinite(f[np.arange(b), choice])
            if not keep.any():
                continue
            sel = (np.arange(b) * k + choice)[keep]
            ends = n_i[sel]
            ids = tree.add(traj[ends, sel], rows[sel], g_end[sel], tree.step[rows[sel]] + ends,
                           [traj[1 : e + 1, j].copy() for e, j in zip(ends, sel, strict=True)],
                           [steer[:e, j].copy() for e, j in zip(ends, sel, strict=True)])
            h_new = h_end[sel]
            jb = int(np.argmin(h_new))
            if h_new[jb] < h_best:
                h_best, best = float(h_new[jb]), int(ids[jb])
        if best != 0 and h_best < h_start:
            return done(PlannerStatus.APPROXIMATE, tree.trajectory_to(best, dt),
                        f"budget exhausted; path to the node {h_best:.2f} m from the goal", it)
        return done(PlannerStatus.TIMEOUT, Trajectory.empty(),
                    "budget exhausted with no progress toward the goal", it)

    def _substeps(self, space: PlanningSpace, problem: PlanningProblem) -> int:
        cfg = self.config
        if cfg.substeps is not None:
            return int(cfg.substeps)
        return space.substeps(cfg.integrator, problem.speed, cfg.dt)

    def substeps_for(self, problem: PlanningProblem) -> int:
        """Integrator substeps per planner step for ``problem`` (config or stability rule)."""
        return self._substeps(self._space_for(problem), problem)

    def check_problem(self, problem: PlanningProblem, budget: Budget | None = None
                      ) -> tuple[PlannerStatus, str] | None:
        """INVALID_START / INVALID_GOAL / INFEASIBLE without searching (``PlanningSpace``)."""
        return self._space_for(problem).check_problem(problem, budget)


def _end_check(problem: PlanningProblem, space: PlanningSpace
               ) -> Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None:
    """Where the goal disc counts (the problem's exclusions), or None when it all does."""
    if not problem.goal_exclusions.size:
        return None
    p = space.params

    def end_ok(x: NDArray[np.float64]) -> NDArray[np.bool_]:
        return problem.end_allowed(x, p.length, p.width)
    return end_ok


def _merged_config(config: IRRTConfig | dict[str, Any] | None,
                   options: dict[str, Any]) -> IRRTConfig:
    """``config`` (an IRRTConfig, a dict or None) with single fields overridden by ``options``."""
    if isinstance(config, dict):
        config = IRRTConfig.from_dict(config)
    if config is not None and not isinstance(config, IRRTConfig):
        raise TypeError(f"config must be an IRRTConfig or a dict, got {type(config).__name__}")
    base = asdict(config) if config is not None else {}
    return IRRTConfig.from_dict({**base, **options})


class RRTPlanner(IRRTPlanner):
    """Kinodynamic RRT baseline: IRRT with ``k = 1`` (same steer, integrator, checks, bias)."""

    name = "RRT"

    @staticmethod
    def _fixed_options(options: dict[str, Any]) -> dict[str, Any]:
        if options.get("k", 1) != 1:
            raise ValueError("RRTPlanner has k = 1; use IRRTPlanner for k > 1")
        return {**options, "k": 1}


__all__ = ["IRRTConfig", "IRRTPlanner", "RRTPlanner", "Tree"]
