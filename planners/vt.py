"""Velocity tuning (VT, the paper's Algorithm 2): an RRT in path–time space (t, s).

A car follows a fixed path (from IRRT); higher-priority cars are moving obstacles (their
``TimedTrajectory``). VT finds a timing s(t) from (0, 0) to the line s = 1 (the path end) that
stays out of X_obs (:mod:`planners.xobs`) within speed and acceleration limits. Each iteration:

1. draw K samples (default 10): ceil(K/2) on the line s = 1 and the rest in the whole space
   [0, T] x [0, 1];
2. extend each from its nearest *earlier-in-time* tree node (distance in the scaled space
   t' = t v_max / L, s' = s / L, where a drive at v_max is the diagonal);
3. the extension aims at the slope of the chord to the sample, clamped to [v_min, v_max], with
   the change of speed limited by a_max (the speed moves toward the target at most a_max);
4. drop the extensions whose s(t) curve enters X_obs (the whole swept curve is checked, not
   just its end) and keep the one with the least F2 = g2 + H2; stop on reaching s = 1.

Documented choices where the paper is silent or garbled:

- the "other" K/2 samples are drawn uniformly in the whole space; T = (time the last
  higher-priority car leaves) + L / v_max + v_max / a_max + 2 s;
- g2 is the length of the tree path in the scaled space and H2 = sqrt(2) (1 - s'), the scaled
  distance to the goal line along a drive at v_max, so F2 grows only when the car is slower
  than v_max;
- "Acc" (the acceleration limit the paper leaves as ????) is applied exactly: the timing lives
  on the lattice of :mod:`planners.timing_lattice` (steps of 0.2 s, constant acceleration per
  step, ``|dv/dt| <= a_max``), and one extension spans at most ``max_edge_time`` (0.6 s, the
  best of 0.6 / 1 / 2 s in VT-over-DP arrival on the built-in scenarios);
- ``line_sample_speed="max"`` (off by default) makes the s = 1 samples goal samples: their
  extension heads for the line as fast as the limits allow, the sample's time only choosing
  the node to extend; it lowers VT's arrival time by a few per cent (see the benchmark);
- defaults: v_min = 0 (the car may wait), v_max = the car's start (nominal) speed (the path was
  planned at that speed, so VT only slows down or stops), a_max = 3 m/s^2;
- a path with reverse runs (:mod:`planners.gears`) keeps them at most at their reverse speed
  and crosses each cusp at the slowest speed level; one that starts in reverse starts at rest;
- a car that reaches the end of its path leaves the world (env semantics), so only the part of
  the curve before the path end is checked;
- VT is incomplete. So that it never spends its whole budget on an impossible timing, from
  ``feasibility_check_after`` iterations (500) without reaching s = 1 on it runs the exact DP
  of :mod:`planners.dp_timing` alongside, ``dp_states_per_iteration`` (32) DP states per VT
  iteration (about as much time as VT's own work; the whole DP costs 0.05-0.3 s on a 16-car
  map, VT a few ms): if no lattice timing exists it stops with INFEASIBLE and the DP's reason
  (with an iterations-only budget the proof is finished when the budget ends). If the
  DP finds the earliest arrival first, VT is stuck (in the paper's experiments VT always
  arrives long before): ``dp_when_stuck`` (on) returns the DP's timing, otherwise the budget
  stops the search (TIMEOUT). ``dp_fallback`` (off) runs the whole DP at the check instead
  and returns its timing if one exists. The DP takes no random draws, so none of this
  changes VT's tree; the tree is returned for figures either way;
- of equal F2 the earliest sample wins. Ties are common (every extension at v_max along the
  diagonal has F2 = sqrt(2) exactly); NumPy's default ``argsort``, used before the loop was
  compiled, is not stable on AVX-512 CPUs, so it broke them in a machine-dependent order.

The iterations run compiled (:mod:`planners.vt_search`, :mod:`planners.vt_kernels`), 64 per
call with the budget checked between calls; a test checks them against the NumPy
formulation, tree and timing bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import choice, flag, integer, real, validate_fields
from dsbp_env.errors import ConfigError
from dsbp_env.vehicle.params import DEFAULT_PARAMS
from planners.deprecation import legacy_space_and_config
from planners.dp_timing import DPResult, DPSearch
from planners.gears import speed_caps, starts_in_reverse
from planners.path_time_space import PathTimeSpace, TimingProblem
from planners.result import Budget, PlannerResult, PlannerStatus, PlanStats, Tree
from planners.timed_trajectory import TimedTrajectory
from planners.timing_lattice import TimingLattice
from planners.trajectory import Trajectory
from planners.vt_search import VTSearch
from planners.xobs import XObsGrid, compute_xobs

_CHUNK = 64  # iterations per compiled call (the budget is checked between calls)
DP_CHUNK_STATES = 1 << 15  # DP states per call of the whole DP (``dp_fallback``), the budget
# checked between calls
GOAL_POLICIES: tuple[str, ...] = ("leave", "park")
LINE_SAMPLE_SPEEDS: tuple[str, ...] = ("slope", "max")


@dataclass(frozen=True)
class VTConfig:
    """Parameters of velocity tuning (units in comments); ``from_dict`` rejects unknown keys."""

    k: int = integer(10, lo=1)  # samples per iteration (ceil(k/2) on s = 1)
    v_min: float = real(0.0, lo=0.0)  # lowest speed [m/s] (0: the car may wait)
    v_max: float | None = real(None, lo=0.0, lo_open=True, optional=True)  # highest speed
    # [m/s]; None: the car's start (nominal) speed
    a_max: float = real(3.0, lo=0.0, lo_open=True)  # largest |acceleration| [m/s^2]
    time_step: float = real(0.2, lo=0.0, lo_open=True)  # lattice step [s] (a whole multiple
    # of xobs_dt)
    speed_levels_per_step: int = integer(1, lo=1)  # speed levels reachable per step at a_max
    max_edge_time: float = real(0.6, lo=0.0, lo_open=True)  # longest extension [s]
    line_sample_speed: str = choice("slope", LINE_SAMPLE_SPEEDS)  # s = 1 samples: "slope"
    # (the paper's rule) or "max"
    margin: float = real(0.25, lo=0.0)  # footprint inflation of every car in X_obs [m]
    xobs_dt: float = real(0.05, lo=0.0, lo_open=True)  # X_obs row height [s]
    xobs_ds: float = real(0.2, lo=0.0, lo_open=True)  # X_obs column width [m]
    feasibility_check_after: int = integer(500, lo=1)  # iterations without success before the
    # DP starts
    dp_states_per_iteration: int = integer(32, lo=1)  # DP work alongside VT from then on
    # (states expanded per VT iteration)
    dp_fallback: bool = flag(False)  # at that check, run the whole DP (DP_CHUNK_STATES states
    # at a time, within the budget); return its timing if one exists
    dp_when_stuck: bool = flag(True)  # return the DP's timing if the DP ends before VT reaches
    # s = 1
    goal_policy: str = choice("leave", GOAL_POLICIES)  # "leave": gone at its path end;
    # "park": stays there at rest

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.v_max is not None and self.v_max <= self.v_min:
            raise ConfigError(f"VTConfig.v_max ({self.v_max}) must exceed v_min ({self.v_min})")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VTConfig:
        """Build from a dict; unknown keys raise a ValueError naming them."""
        return cls(**checked_config_dict(cls, data))

    def xobs_grid(
        self,
        path: Trajectory,
        moving_obstacles: Sequence[TimedTrajectory],
        length: float,
        width: float,
        deadline: float = math.inf,
    ) -> XObsGrid:
        """X_obs of a ``length`` x ``width`` [m] car on ``path`` with this margin and grid
        (:func:`planners.xobs.compute_xobs`, ``deadline`` included)."""
        return compute_xobs(
            path,
            moving_obstacles,
            length=length,
            width=width,
            margin=self.margin,
            dt=self.xobs_dt,
            ds=self.xobs_ds,
            deadline=deadline,
        )


@dataclass(frozen=True)
class VTResult(PlannerResult):
    """Outcome of one VT ``solve``: status, timing (None on failure), tree, X_obs, stats."""

    status: PlannerStatus
    timing: TimedTrajectory | None  # the car's timed trajectory when EXACT
    tree: Tree  # positions (t [s], s / L); edges sampled at the lattice steps
    stats: PlanStats
    xobs: XObsGrid
    lattice: TimingLattice | None  # None when the inputs were rejected before the search
    arrival_time: float = math.nan  # t at which s = 1 [s] (NaN on failure)
    message: str = ""


class VTPlanner:
    """Velocity tuning along a fixed path among higher-priority moving cars.

    ``VTPlanner(space, config, *, seed)`` with a :class:`PathTimeSpace`, then
    ``solve(TimingProblem(start_speed), budget)``. Keyword ``overrides`` set single
    :class:`VTConfig` fields. The deprecated form ``VTPlanner(config, seed=...)`` takes no space
    and is solved as ``solve(path, moving_obstacles, budget, length=..., width=...,
    start_speed=..., xobs=..., vehicle=...)``.
    """

    def __init__(
        self,
        space: PathTimeSpace | VTConfig | None = None,
        config: VTConfig | None = None,
        *,
        seed: int | None = None,
        **overrides: Any,
    ) -> None:
        space, config = legacy_space_and_config(
            "VTPlanner",
            space,
            config,
            PathTimeSpace,
            VTConfig,
            "VTPlanner(space, config, seed=...).solve(TimingProblem(v0), budget)",
        )
        base = config if config is not None else VTConfig()
        if not isinstance(base, VTConfig):
            raise TypeError(f"config must be a VTConfig, got {type(base).__name__}")
        if overrides:
            checked_config_dict(VTConfig, overrides, "VTPlanner", noun="option")
            merged = {f.name: getattr(base, f.name) for f in fields(base)}
            base = VTConfig(**{**merged, **overrides})
        self.space = space
        self.config = base
        self.rng = np.random.default_rng(seed)

    # ------------------------------------------------------------------ public
    def solve(
        self,
        problem: TimingProblem | Trajectory | None = None,
        budget: Budget | Sequence[TimedTrajectory] | None = None,
        *args: Any,
        **kwargs: Any,
    ) -> VTResult:
        """Time the space's path from ``problem.start_speed`` within ``budget`` (default 5 s)."""
        if self.space is None:
            return self._solve_legacy(problem, budget, *args, **kwargs)  # type: ignore[arg-type]
        if args or kwargs:
            raise TypeError(
                "VTPlanner.solve(problem, budget) takes no other arguments when the "
                "planner has a PathTimeSpace"
            )
        problem = TimingProblem() if problem is None else problem
        if not isinstance(problem, TimingProblem):
            raise TypeError(f"solve needs a TimingProblem, got {type(problem).__name__}")
        if budget is not None and not isinstance(budget, Budget):
            raise TypeError(f"budget must be a Budget, got {type(budget).__name__}")
        sp = self.space
        return self._solve(
            sp.path, budget, sp.length, sp.width, problem.start_speed, sp.xobs, sp.vehicle
        )

    def _solve_legacy(
        self,
        path: Trajectory,
        moving_obstacles: Sequence[TimedTrajectory] = (),
        budget: Budget | None = None,
        *,
        length: float = DEFAULT_PARAMS.length,
        width: float = DEFAULT_PARAMS.width,
        start_speed: float | None = None,
        xobs: XObsGrid | None = None,
        vehicle: int = -1,
    ) -> VTResult:
        if not isinstance(path, Trajectory):
            raise TypeError(f"VT path must be a Trajectory, got {type(path).__name__}")
        if path.is_empty:
            raise ValueError("VT path is empty (the path planner failed); nothing to time")
        cfg = self.config
        grid = xobs if xobs is not None else cfg.xobs_grid(path, moving_obstacles, length, width)
        return self._solve(path, budget, length, width, start_speed, grid, vehicle)

    def _solve(
        self,
        path: Trajectory,
        budget: Budget | None,
        length: float,
        width: float,
        start_speed: float | None,
        grid: XObsGrid,
        vehicle: int,
    ) -> VTResult:
        """Time ``path`` (footprint ``length`` x ``width`` [m]) through the region ``grid``."""
        budget = budget if budget is not None else Budget()
        t0 = time.perf_counter()
        cfg = self.config
        if start_speed is None:
            start_speed = float(path.states[0, 3])
        if not math.isfinite(start_speed) or start_speed < 0.0:
            raise ValueError(f"VT start speed must be finite and >= 0, got {start_speed}")
        v_max = cfg.v_max if cfg.v_max is not None else start_speed
        if v_max <= 0.0:
            raise ValueError("VT v_max must be > 0 (set VTConfig.v_max for a car starting at rest)")
        if v_max <= cfg.v_min:
            raise ValueError(f"VT v_max ({v_max}) must exceed v_min ({cfg.v_min})")
        if starts_in_reverse(path):  # a path that backs out first starts from rest
            start_speed = 0.0
        lattice = TimingLattice.build(
            grid,
            step=cfg.time_step,
            v_min=cfg.v_min,
            v_max=v_max,
            a_max=cfg.a_max,
            start_speed=start_speed,
            q=cfg.speed_levels_per_step,
            parks=cfg.goal_policy == "park",
            speed_caps=speed_caps(path),
        )
        if not lattice.start_free():
            who = grid.cell_blocker(0.0, 0.0)
            return self._failure(
                PlannerStatus.INVALID_START,
                grid,
                lattice,
                t0,
                f"the start pose overlaps higher-priority vehicle {who} at t = 0",
            )
        if path.length <= 1e-9 and lattice.park_clear > 0.0:
            return self._failure(
                PlannerStatus.INFEASIBLE,
                grid,
                lattice,
                t0,
                "a zero-length path parks at once, but a higher-priority car crosses its pose",
            )
        if path.length <= 1e-9:
            timing = TimedTrajectory(
                path,
                np.array([0.0, 1e-6]),
                np.zeros(2),
                np.zeros(2),
                length=length,
                width=width,
                vehicle=vehicle,
                parks=self.config.goal_policy == "park",
            )
            tree = Tree(np.zeros((1, 2)), np.array([-1]))
            return VTResult(
                PlannerStatus.EXACT,
                timing,
                tree,
                PlanStats(0, 1, time.perf_counter() - t0),
                grid,
                lattice,
                1e-6,
                "zero-length path",
            )
        return self._search(path, lattice, budget, t0, v_max, length, width, vehicle)

    # ------------------------------------------------------------------ internals
    def _failure(
        self,
        status: PlannerStatus,
        grid: XObsGrid,
        lattice: TimingLattice | None,
        t0: float,
        message: str,
        tree: Tree | None = None,
        iterations: int = 0,
    ) -> VTResult:
        tree = tree if tree is not None else Tree(np.zeros((1, 2)), np.array([-1]))
        stats = PlanStats(iterations, tree.n_nodes, time.perf_counter() - t0)
        return VTResult(status, None, tree, stats, grid, lattice, math.nan, message)

    def _search(
        self,
        path: Trajectory,
        lat: TimingLattice,
        budget: Budget,
        t0: float,
        v_max: float,
        length: float,
        width: float,
        vehicle: int,
    ) -> VTResult:
        """The VT iterations (compiled, :mod:`planners.vt_kernels`) until s = 1, the budget
        or the DP proof that no timing exists; then the result."""
        cfg = self.config
        horizon = lat.grid.t_clear + path.length / v_max + v_max / cfg.a_max + 2.0
        search = VTSearch.start(
            cfg.k, cfg.max_edge_time, cfg.line_sample_speed == "max", lat, horizon, v_max
        )
        iterations, dp = self._iterate(search, budget, t0)
        if dp is not None and dp.feasible:
            return self._from_dp(
                path, lat, dp, t0, iterations, search.n_nodes, length, width, vehicle
            )
        tree = search.tree()
        stats = PlanStats(iterations, search.n_nodes, time.perf_counter() - t0)
        if dp is not None:
            return VTResult(
                PlannerStatus.INFEASIBLE,
                None,
                tree,
                stats,
                lat.grid,
                lat,
                math.nan,
                f"no timing exists within the limits (dynamic programming over the lattice: "
                f"{dp.message})",
            )
        if not search.reached:
            return VTResult(
                PlannerStatus.TIMEOUT,
                None,
                tree,
                stats,
                lat.grid,
                lat,
                math.nan,
                f"VT budget exhausted after {iterations} iterations without reaching s = 1",
            )
        t_k, s_k, v_k = search.timing_knots()
        timing = TimedTrajectory(
            path,
            t_k,
            s_k,
            v_k,
            length=length,
            width=width,
            vehicle=vehicle,
            parks=cfg.goal_policy == "park",
        )
        goal_time = search.goal[2]
        return VTResult(
            PlannerStatus.EXACT,
            timing,
            tree,
            stats,
            lat.grid,
            lat,
            goal_time,
            f"reached s = 1 at t = {goal_time:.2f} s",
        )

    def _iterate(self, search: VTSearch, budget: Budget, t0: float) -> tuple[int, DPResult | None]:
        """Iterate until s = 1 or the budget; returns the iterations made and the DP result
        when it ended the search (no timing exists, or VT returns the DP's timing)."""
        check_at = self.config.feasibility_check_after - 1  # iterations before the DP starts
        deadline = math.inf if budget.max_seconds is None else t0 + budget.max_seconds
        iterations, dp = 0, None
        while not budget.exhausted(iterations, time.perf_counter() - t0):
            n = _CHUNK
            if budget.max_iterations is not None:
                n = min(n, budget.max_iterations - iterations)
            if iterations < check_at:
                n = min(n, check_at - iterations)
            else:
                dp = dp if dp is not None else DPSearch(search.lattice)
                verdict = self._dp_step(dp, n, deadline)
                if verdict is not None:  # (the check counts as an iteration, as it always did)
                    return iterations + 1, verdict
            iterations += search.advance(self.rng, n)
            if search.reached:
                return iterations, None
        if dp is not None and budget.max_seconds is None:  # an iteration budget: finish the
            dp.advance()  # proof, so that the status does not depend on the DP's pace
            if dp.done and not dp.result().feasible:
                return iterations, dp.result()
        return iterations, None

    def _dp_step(self, dp: DPSearch, n: int, deadline: float) -> DPResult | None:
        """Run the DP alongside the next ``n`` VT iterations (all of it with ``dp_fallback``,
        ``DP_CHUNK_STATES`` states at a time until ``deadline``); its result if it ends the
        search now."""
        cfg = self.config
        if dp.arrived:  # the DP's timing was declined before: VT goes on
            return None
        if cfg.dp_fallback:
            while not dp.done and time.perf_counter() < deadline:
                dp.advance(DP_CHUNK_STATES)
        else:
            dp.advance(cfg.dp_states_per_iteration * n)
        if not dp.done:
            return None
        res = dp.result()
        return res if (not res.feasible or cfg.dp_fallback or cfg.dp_when_stuck) else None

    def _from_dp(
        self,
        path: Trajectory,
        lat: TimingLattice,
        dp: DPResult,
        t0: float,
        iterations: int,
        n_nodes: int,
        length: float,
        width: float,
        vehicle: int,
    ) -> VTResult:
        t_k, s_k, v_k = dp.knots
        timing = TimedTrajectory(
            path,
            t_k,
            s_k,
            v_k,
            length=length,
            width=width,
            vehicle=vehicle,
            parks=self.config.goal_policy == "park",
        )
        tree = Tree(np.column_stack([t_k, s_k / path.length]), np.arange(-1, t_k.size - 1))
        stats = PlanStats(iterations, n_nodes, time.perf_counter() - t0)
        return VTResult(
            PlannerStatus.EXACT,
            timing,
            tree,
            stats,
            lat.grid,
            lat,
            dp.arrival_time,
            f"VT did not reach s = 1 in {iterations} iterations; "
            f"timing from the dynamic-programming fallback",
        )
