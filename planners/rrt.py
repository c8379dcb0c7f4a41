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
8. Reverse (only for a car with ``VehicleParams.max_reverse_speed > 0``). Each sample is
   extended in reverse with probability ``reverse_probability`` (0.3), at the constant speed
   ``v_x = -max_reverse_speed`` (the kinematic regime, steered backwards by pure pursuit); a
   member whose node is in the other gear changes gear there: it stops and sets off at rest
   (``v_y = r = 0``), which costs ``cusp_cost`` (2 m) in ``g``; ``g`` counts each metre
   driven in reverse ``reverse_cost`` (2) times. A path with reverse steps therefore has
   cusps (:mod:`planners.gears`), where re-integration starts anew from the reset state and
   every timing stops. The substeps also cover the kinematic regime.
   Without reverse the search draws the same numbers as before.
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
from planners.steer import Extensions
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
    reverse_probability: float = real(0.3, 0.0, 1.0)  # share of samples extended in reverse
    # (if the car can)
    cusp_cost: float = real(2.0, lo=0.0)  # added to g per gear change [m]
    reverse_cost: float = real(2.0, lo=1.0)  # g counts each metre driven in reverse this many
    # times

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.horizon < self.dt - 1e-12:
            raise ConfigError(f"IRRTConfig.horizon ({self.horizon} s) must be >= dt ({self.dt} s)")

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
            warnings.warn(
                f"{type(self).__name__}() without a PlanningSpace is deprecated; use "
                f"{type(self).__name__}(space, config, seed=...)",
                DeprecationWarning,
                stacklevel=2,
            )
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
            raise TypeError(
                f"{type(self).__name__} has no PlanningSpace and the problem holds "
                "no world; build the planner as "
                f"{type(self).__name__}(space, config, seed=...)"
            )
        c = self.config
        return PlanningSpace(
            hint[0], hint[1], hint[2], margin=c.margin, resolution=c.resolution, n_discs=c.n_discs
        )

    def solve(self, problem: PlanningProblem, budget: Budget | None = None) -> PlanResult:
        """Plan from ``problem.start`` to its goal disc within ``budget`` (default 5 s)."""
        if not isinstance(problem, PlanningProblem):
            raise TypeError(f"solve needs a PlanningProblem, got {type(problem).__name__}")
        budget = Budget() if budget is None else budget
        if not isinstance(budget, Budget):
            raise TypeError(f"budget must be a Budget, got {type(budget).__name__}")
        t0 = time.perf_counter()
        space = self._space_for(problem)
        search = _Search(
            self.config, space, problem, self.rng, self._substeps(space, problem), budget, t0
        )
        early = search.early_result()
        if early is not None:
            return early
        while search.has_budget():
            samples, gears = search.sample()
            members = search.members(samples, gears)
            ext = search.extend(members)
            if not ext.ok.any():
                continue
            result = search.insert(members, ext)
            if result is not None:
                return result
        return search.final_result()

    def _substeps(self, space: PlanningSpace, problem: PlanningProblem) -> int:
        cfg = self.config
        if cfg.substeps is not None:
            return int(cfg.substeps)
        n_sub = space.substeps(cfg.integrator, problem.speed, cfg.dt)
        if space.params.max_reverse_speed > 0.0:  # reverse is kinematic, as at rest
            n_sub = max(n_sub, space.substeps(cfg.integrator, 0.0, cfg.dt))
        return n_sub

    def substeps_for(self, problem: PlanningProblem) -> int:
        """Integrator substeps per planner step for ``problem`` (config or stability rule)."""
        return self._substeps(self._space_for(problem), problem)

    def check_problem(
        self, problem: PlanningProblem, budget: Budget | None = None
    ) -> tuple[PlannerStatus, str] | None:
        """INVALID_START / INVALID_GOAL / INFEASIBLE without searching (``PlanningSpace``)."""
        return self._space_for(problem).check_problem(problem, budget)


def _end_check(
    problem: PlanningProblem, space: PlanningSpace
) -> Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None:
    """Where the goal disc counts (the problem's exclusions), or None when it all does."""
    if not problem.goal_exclusions.size:
        return None
    p = space.params

    def end_ok(x: NDArray[np.float64]) -> NDArray[np.bool_]:
        return problem.end_allowed(x, p.length, p.width)

    return end_ok


def _merged_config(
    config: IRRTConfig | dict[str, Any] | None, options: dict[str, Any]
) -> IRRTConfig:
    """``config`` (an IRRTConfig, a dict or None) with single fields overridden by ``options``."""
    if isinstance(config, dict):
        config = IRRTConfig.from_dict(config)
    if config is not None and not isinstance(config, IRRTConfig):
        raise TypeError(f"config must be an IRRTConfig or a dict, got {type(config).__name__}")
    base = asdict(config) if config is not None else {}
    return IRRTConfig.from_dict({**base, **options})


@dataclass
class _Members:
    """The K-nearest-vector members of one round: ``r = b * k`` rows, sample-major."""

    near: NDArray[np.intp]  # (b,) nearest node of each sample
    rows: NDArray[np.int64]  # (r,) tree node each member grows from (0 past the root)
    exists: NDArray[np.bool_]  # (r,) the member is a real node
    target: NDArray[np.float64]  # (r, 2) its sample
    x0: NDArray[np.float64]  # (r, 6) its start state (in the member's gear)
    cusp: NDArray[np.bool_]  # (r,) the member changes gear at its node
    lookahead: NDArray[np.float64] | float  # pure-pursuit look-ahead [m], per member or one


class _Search:
    """One ``IRRTPlanner.solve`` run: the tree and the sample / extend / insert steps."""

    def __init__(
        self,
        cfg: IRRTConfig,
        space: PlanningSpace,
        problem: PlanningProblem,
        rng: np.random.Generator,
        n_sub: int,
        budget: Budget,
        t0: float,
    ) -> None:
        self.cfg, self.space, self.problem, self.rng = cfg, space, problem, rng
        self.budget, self.t0 = budget, t0
        self.start = np.array(problem.start, dtype=np.float64)
        self.goal = np.asarray(problem.goal, dtype=np.float64)
        self.tree = TreeBuffer(self.start)
        self.end_ok = _end_check(problem, space)
        x_min, y_min, x_max, y_max = space.bounds
        self.lo, self.hi = np.array([x_min, y_min]), np.array([x_max, y_max])
        self.g_lo = np.maximum(self.goal - cfg.goal_box, self.lo)
        self.g_hi = np.minimum(self.goal + cfg.goal_box, self.hi)
        self.v_rev = space.params.max_reverse_speed
        self.n_sub = n_sub
        self.max_lag = (cfg.k - 1) * cfg.n_steps
        self.h_start = float(np.hypot(*(self.start[:2] - self.goal)))
        self.h_best, self.best, self.it = self.h_start, 0, 0
        max_s = budget.max_seconds
        self.deadline = math.inf if max_s is None else t0 + max_s

    # ------------------------------------------------------------------ results
    def result(self, status: PlannerStatus, path: Trajectory, message: str) -> PlanResult:
        stats = PlanStats(self.it, self.tree.n, time.perf_counter() - self.t0)
        return PlanResult(status, path, self.tree.to_tree(), stats, message)

    def early_result(self) -> PlanResult | None:
        """INVALID_START / INVALID_GOAL / INFEASIBLE, or EXACT at the start; else None."""
        early = self.space.check_problem(self.problem, self.budget, self.t0)
        if early is not None:
            return self.result(early[0], Trajectory.empty(), early[1])
        start, end_ok = self.start, self.end_ok
        if math.hypot(*(start[:2] - self.goal)) <= self.problem.goal_radius and (
            end_ok is None or end_ok(start[None])[0]
        ):
            return self.result(
                PlannerStatus.EXACT,
                self.tree.trajectory_to(0, self.cfg.dt),
                "start already in the goal region",
            )
        return None

    def final_result(self) -> PlanResult:
        """APPROXIMATE (the node nearest the goal) or TIMEOUT once the budget is spent."""
        if self.best != 0 and self.h_best < self.h_start:
            return self.result(
                PlannerStatus.APPROXIMATE,
                self.tree.trajectory_to(self.best, self.cfg.dt),
                f"budget exhausted; path to the node {self.h_best:.2f} m from the goal",
            )
        return self.result(
            PlannerStatus.TIMEOUT,
            Trajectory.empty(),
            "budget exhausted with no progress toward the goal",
        )

    def has_budget(self) -> bool:
        max_s, max_it = self.budget.max_seconds, self.budget.max_iterations
        if max_it is not None and self.it >= max_it:
            return False
        return max_s is None or time.perf_counter() - self.t0 < max_s

    # ------------------------------------------------------------------ steps
    def sample(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """``b`` goal-biased samples (b, 2) and their gears (b,) (+1, or -1 for reverse)."""
        cfg, rng = self.cfg, self.rng
        max_it = self.budget.max_iterations
        b = cfg.batch if max_it is None else min(cfg.batch, max_it - self.it)
        self.it += b
        use_goal = rng.random(b) < cfg.goal_bias
        samples = np.where(
            use_goal[:, None],
            rng.uniform(self.g_lo, self.g_hi, (b, 2)),
            rng.uniform(self.lo, self.hi, (b, 2)),
        )
        gears = np.ones(b, dtype=np.int64)
        if self.v_rev > 0.0:
            gears[rng.random(b) < cfg.reverse_probability] = -1
        return samples, gears

    def members(self, samples: NDArray[np.float64], gears: NDArray[np.int64]) -> _Members:
        """Nearest nodes, K-nearest vectors and each member's start state in its gear."""
        cfg, tree = self.cfg, self.tree
        k = cfg.k
        near = tree.nearest(samples)
        kv = tree.k_nearest_vectors(near, k)
        r = samples.shape[0] * k
        rows = np.maximum(kv, 0).reshape(r)
        x0 = tree.states[rows]
        cusp = np.zeros(r, dtype=bool)
        look: NDArray[np.float64] | float = (
            cfg.lookahead if cfg.lookahead is not None else self.problem.speed * cfg.horizon
        )
        if self.v_rev > 0.0:
            gear = np.repeat(gears, k)
            cusp = (x0[:, 3] < 0.0) != (gear < 0)
            x0 = x0.copy()
            # a gear change: the car stops at the node and sets off the other way, at rest
            x0[cusp, 3] = np.where(gear[cusp] < 0, -self.v_rev, self.problem.speed)
            x0[cusp, 4:] = 0.0
            if cfg.lookahead is None:
                look = np.where(gear < 0, self.v_rev, self.problem.speed) * cfg.horizon
        return _Members(
            near, rows, (kv >= 0).reshape(r), np.repeat(samples, k, axis=0), x0, cusp, look
        )

    def extend(self, m: _Members) -> Extensions:
        """Steer and integrate every member in one batch (frontier-matched durations)."""
        cfg, tree = self.cfg, self.tree
        n_steps = cfg.n_steps
        if cfg.match_frontier:
            lag = np.repeat(tree.step[m.near], cfg.k) - tree.step[m.rows]
            n_lim = np.where(lag <= self.max_lag, n_steps + lag, 0)
        else:
            n_lim = np.full(m.rows.size, n_steps)
        n_lim = np.where(m.exists, n_lim, 0)
        return self.space.propagate_while_valid(
            m.x0,
            m.target,
            n_lim,
            dt=cfg.dt,
            method=cfg.integrator,
            lookahead=m.lookahead,
            n_interp=cfg.n_interp,
            goal=self.goal,
            goal_radius=self.problem.goal_radius,
            n_sub=self.n_sub,
            end_allowed=self.end_ok,
            deadline=self.deadline,
        )

    def insert(self, m: _Members, ext: Extensions) -> PlanResult | None:
        """Add per sample the member with the least ``F = g + H``; EXACT when one reaches the
        goal disc (the least ``g`` at entry among those), else None."""
        tree, k, dt = self.tree, self.cfg.k, self.cfg.dt
        traj, steer, n_i, ok = ext.traj, ext.steer, ext.n_used, ext.ok
        r = m.rows.size
        cols = np.arange(r)
        xy = traj[:, :, :2]
        step_len = np.hypot(xy[1:, :, 0] - xy[:-1, :, 0], xy[1:, :, 1] - xy[:-1, :, 1])
        arc = np.concatenate([np.zeros((1, r)), np.cumsum(step_len, axis=0)])  # (n+1, r)
        weight = np.where(m.x0[:, 3] < 0.0, self.cfg.reverse_cost, 1.0)
        g_end = tree.g[m.rows] + weight * arc[n_i, cols] + self.cfg.cusp_cost * m.cusp
        at_goal = ok & (ext.goal_step > 0)
        if at_goal.any():
            j = int(np.argmin(np.where(at_goal, g_end, np.inf)))
            node = self._add(traj, steer, n_i, m.rows, g_end, np.array([j]))[0]
            return self.result(
                PlannerStatus.EXACT, tree.trajectory_to(int(node), dt), "reached the goal region"
            )
        end_xy = traj[n_i, cols, :2]
        h_end = np.hypot(end_xy[:, 0] - self.goal[0], end_xy[:, 1] - self.goal[1])
        b = r // k
        f = np.where(ok, g_end + h_end, np.inf).reshape(b, k)
        choice = np.argmin(f, axis=1)
        keep = np.isfinite(f[np.arange(b), choice])
        if not keep.any():
            return None
        sel = (np.arange(b) * k + choice)[keep]
        ids = self._add(traj, steer, n_i, m.rows, g_end, sel)
        h_new = h_end[sel]
        jb = int(np.argmin(h_new))
        if h_new[jb] < self.h_best:
            self.h_best, self.best = float(h_new[jb]), int(ids[jb])
        return None

    def _add(
        self,
        traj: NDArray[np.float64],
        steer: NDArray[np.float64],
        n_i: NDArray[np.int64],
        rows: NDArray[np.int64],
        g_end: NDArray[np.float64],
        sel: NDArray[np.int64],
    ) -> NDArray[np.int64]:
        """Append the members ``sel`` as nodes (their end states, edges and inputs)."""
        tree = self.tree
        ends = n_i[sel]
        return tree.add(
            traj[ends, sel],
            rows[sel],
            g_end[sel],
            tree.step[rows[sel]] + ends,
            [traj[1 : e + 1, j].copy() for e, j in zip(ends, sel, strict=True)],
            [steer[:e, j].copy() for e, j in zip(ends, sel, strict=True)],
        )


class RRTPlanner(IRRTPlanner):
    """Kinodynamic RRT baseline: IRRT with ``k = 1`` (same steer, integrator, checks, bias)."""

    name = "RRT"

    @staticmethod
    def _fixed_options(options: dict[str, Any]) -> dict[str, Any]:
        if options.get("k", 1) != 1:
            raise ValueError("RRTPlanner has k = 1; use IRRTPlanner for k > 1")
        return {**options, "k": 1}


__all__ = ["IRRTConfig", "IRRTPlanner", "RRTPlanner", "Tree"]
