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
- VT is incomplete, so that it never spends its whole budget on an impossible timing, after
  ``feasibility_check_after`` iterations (500) without reaching s = 1 it runs the exact DP of
  :mod:`planners.dp_timing` once: if no lattice timing exists it stops with INFEASIBLE and
  the DP's reason; otherwise the budget stops the search (TIMEOUT), unless ``dp_fallback``
  (off by default, so VT stays the paper's) returns the DP's timing then. The tree is returned
  for figures either way.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import choice, flag, integer, real, validate_fields
from dsbp_env.errors import ConfigError
from dsbp_env.vehicle.params import DEFAULT_PARAMS
from planners.deprecation import legacy_space_and_config
from planners.dp_timing import DPResult, earliest_arrival
from planners.gears import speed_caps, starts_in_reverse
from planners.path_time_space import PathTimeSpace, TimingProblem
from planners.result import Budget, PlannerResult, PlannerStatus, PlanStats, Tree
from planners.timed_trajectory import TimedTrajectory
from planners.timing_lattice import TimingLattice, timing_from_levels
from planners.trajectory import Trajectory
from planners.xobs import XObsGrid, compute_xobs

_SQRT2 = math.sqrt(2.0)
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
    # DP proof check
    dp_fallback: bool = flag(False)  # at that check, return the DP's timing if one exists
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

    def __init__(self, space: PathTimeSpace | VTConfig | None = None,
                 config: VTConfig | None = None, *, seed: int | None = None,
                 **overrides: Any) -> None:
        space, config = legacy_space_and_config(
            "VTPlanner", space, config, PathTimeSpace, VTConfig,
            "VTPlanner(space, config, seed=...).solve(TimingProblem(v0), budget)")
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
    def solve(self, problem: TimingProblem | Trajectory | None = None,
              budget: Budget | Sequence[TimedTrajectory] | None = None, *args: Any,
              **kwargs: Any) -> VTResult:
        """Time the space's path from ``problem.start_speed`` within ``budget`` (default 5 s)."""
        if self.space is None:
            return self._solve_legacy(problem, budget, *args, **kwargs)  # type: ignore[arg-type]
        if args or kwargs:
            raise TypeError("VTPlanner.solve(problem, budget) takes no other arguments when the "
                            "planner has a PathTimeSpace")
        problem = TimingProblem() if problem is None else problem
        if not isinstance(problem, TimingProblem):
            raise TypeError(f"solve needs a TimingProblem, got {type(problem).__name__}")
        if budget is not None and not isinstance(budget, Budget):
            raise TypeError(f"budget must be a Budget, got {type(budget).__name__}")
        sp = self.space
        return self._solve(sp.path, budget, sp.length, sp.width, problem.start_speed, sp.xobs,
                           sp.vehicle)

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
        grid = xobs if xobs is not None else compute_xobs(
            path, moving_obstacles, length=length, width=width, margin=cfg.margin,
            dt=cfg.xobs_dt, ds=cfg.xobs_ds)
        return self._solve(path, budget, length, width, start_speed, grid, vehicle)

    def _solve(self, path: Trajectory, budget: Budget | None, length: float, width: float,
               start_speed: float | None, grid: XObsGrid, vehicle: int) -> VTResult:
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
            grid, step=cfg.time_step, v_min=cfg.v_min, v_max=v_max, a_max=cfg.a_max,
            start_speed=start_speed, q=cfg.speed_levels_per_step,
            parks=cfg.goal_policy == "park", speed_caps=speed_caps(path))
        if not lattice.start_free():
            who = grid.cell_blocker(0.0, 0.0)
            return self._failure(
                PlannerStatus.INVALID_START, grid, lattice, t0,
                f"the start pose overlaps higher-priority vehicle {who} at t = 0")
        if path.length <= 1e-9 and lattice.park_clear > 0.0:
            return self._failure(
                PlannerStatus.INFEASIBLE, grid, lattice, t0,
                "a zero-length path parks at once, but a higher-priority car crosses its pose")
        if path.length <= 1e-9:
            timing = TimedTrajectory(path, np.array([0.0, 1e-6]), np.zeros(2),
                                     np.zeros(2), length=length, width=width, vehicle=vehicle,
                                     parks=self.config.goal_policy == "park")
            tree = Tree(np.zeros((1, 2)), np.array([-1]))
            return VTResult(PlannerStatus.EXACT, timing, tree,
                            PlanStats(0, 1, time.perf_counter() - t0), grid, lattice, 1e-6,
                            "zero-length path")
        return self._search(path, lattice, budget, t0, v_max, length, width, vehicle)

    # ------------------------------------------------------------------ internals
    def _failure(self, status: PlannerStatus, grid: XObsGrid, lattice: TimingLattice | None,
                 t0: float, message: str, tree: Tree | None = None,
                 iterations: int = 0) -> VTResult:
        tree = tree if tree is not None else Tree(np.zeros((1, 2)), np.array([-1]))
        stats = PlanStats(iterations, tree.n_nodes, time.perf_counter() - t0)
        return VTResult(status, None, tree, stats, grid, lattice, math.nan, message)

    def _search(self, path: Trajectory, lat: TimingLattice, budget: Budget, t0: float,  # noqa: C901
                v_max: float, length: float, width: float, vehicle: int) -> VTResult:
        cfg, rng = self.config, self.rng
        big_l, tau, unit, q = path.length, lat.step, lat.unit, lat.q
        horizon = lat.grid.t_clear + big_l / v_max + v_max / cfg.a_max + 2.0
        n_max = max(1, round(cfg.max_edge_time / tau))
        k_line = (cfg.k + 1) // 2
        t_scale = v_max / big_l  # t' = t * t_scale
        # node storage
        cap = 256
        ni = np.zeros(cap, np.int64)
        nb = np.zeros(cap, np.int64)
        nc = np.zeros(cap, np.int64)
        npar = np.full(cap, -1, np.int64)
        ng = np.zeros(cap)
        nc[0] = lat.c0
        n_nodes = 1
        edge_levels: list[NDArray[np.int64]] = [np.array([lat.c0])]
        seen = {(0, 0, lat.c0)}
        # Level-change tables: a profile toward end level c0 + offsets[j] moves at most q levels
        # per step; its levels are c0 + off_lev[j] and its position c0 * 2k + off_pos[j] units.
        offsets = np.arange(-q * n_max, q * n_max + 1)  # (J,)
        abs_off = np.abs(offsets)
        ks = np.arange(n_max + 1)  # (n_max+1,)
        kk = ks[None, :-1]
        rows = np.arange(cfg.k)
        off_lev = np.clip(offsets[:, None], -q * ks[None, :], q * ks[None, :])  # (J, n_max+1)
        off_pos = np.concatenate(
            [np.zeros((offsets.size, 1), np.int64),
             np.cumsum(off_lev[:, :-1] + off_lev[:, 1:], axis=1)], axis=1)
        goal_units = lat.goal_units
        line_max = cfg.line_sample_speed == "max"
        iterations = 0
        goal_node, goal_frac, goal_time = -1, math.nan, math.nan
        proof = ""
        while not budget.exhausted(iterations, time.perf_counter() - t0):
            iterations += 1
            if iterations == cfg.feasibility_check_after:
                dp = earliest_arrival(lat)
                if not dp.feasible:
                    proof = dp.message
                    break
                if cfg.dp_fallback:
                    return self._from_dp(path, lat, dp, t0, iterations, n_nodes, length, width,
                                         vehicle)
            t_r = rng.uniform(tau, horizon, cfg.k)
            s_r = np.empty(cfg.k)
            s_r[:k_line] = big_l
            s_r[k_line:] = rng.uniform(0.0, big_l, cfg.k - k_line)
            i_r = np.maximum(1, np.rint(t_r / tau).astype(np.int64))
            # nearest earlier-in-time node
            dt_s = (i_r[:, None] - ni[None, :n_nodes]) * (tau * t_scale)
            ds_s = (s_r[:, None] - nb[None, :n_nodes] * unit) / big_l
            d2 = dt_s * dt_s + ds_s * ds_s
            d2[ni[None, :n_nodes] >= i_r[:, None]] = np.inf
            near = np.argmin(d2, axis=1)
            i0, b0, c0 = ni[near], nb[near], nc[near]
            gap = i_r - i0
            n = np.minimum(gap, n_max)
            target = (s_r - b0 * unit) * n / gap / unit  # units to advance in n steps
            if line_max:
                target[:k_line] = 1e12  # head for the line s = 1 as fast as allowed
            # candidate end levels c0 + offset; their profiles come from the tables
            ok = (c0[:, None] + offsets[None, :] >= lat.c_min) & (
                c0[:, None] + offsets[None, :] <= lat.c_max)
            ok &= abs_off[None, :] <= q * n[:, None]
            reach = 2 * c0[:, None] * n[:, None] + off_pos[:, n].T  # (K, J)
            err = np.where(ok, np.abs(reach - target[:, None]), np.inf)
            j_best = np.argmin(err, axis=1)
            levels = c0[:, None] + off_lev[j_best]  # (K, n_max+1)
            steps_pos = 2 * c0[:, None] * ks[None, :] + off_pos[j_best]  # (K, n_max+1)
            # check every step of every candidate up to the path end
            sb = b0[:, None] + steps_pos[:, :-1]
            lv0, lv1 = levels[:, :-1], levels[:, 1:]
            active = kk < n[:, None]
            arrive = active & (sb + lv0 + lv1 >= goal_units - 1e-9)
            arrived = arrive.any(axis=1)
            first_arr = np.where(arrived, np.argmax(arrive, axis=1), n_max)
            used = active & (kk <= first_arr[:, None])
            free = lat.step_free(i0[:, None] + kk, sb, lv0, lv1)
            valid = np.all(free | ~used, axis=1)
            if not np.any(valid):
                continue
            fa = np.minimum(first_arr, n_max - 1)
            fr = lat.arrival_fraction(sb[rows, fa], lv0[rows, fa], lv1[rows, fa])
            fr = np.where(arrived, fr, 0.0)
            valid &= ~arrived | ((i0 + fa + fr) * tau >= lat.park_clear - 1e-9)
            n_used = np.where(arrived, first_arr + 1, n)
            end_b = b0 + steps_pos[rows, n_used]
            end_c = levels[rows, n_used]
            t_end = np.where(arrived, (i0 + fa + fr) * tau, (i0 + n_used) * tau)
            s_end = np.where(arrived, big_l, end_b * unit)
            seg = np.hypot((t_end - i0 * tau) * t_scale, (s_end - b0 * unit) / big_l)
            f2 = ng[near] + seg + _SQRT2 * (1.0 - s_end / big_l)
            f2 = np.where(valid, f2, np.inf)
            for idx in np.argsort(f2):
                if not np.isfinite(f2[idx]):
                    break
                key = (int(i0[idx] + n_used[idx]), int(end_b[idx]), int(end_c[idx]))
                if not arrived[idx] and key in seen:
                    continue
                if n_nodes == cap:
                    cap *= 2
                    ni, nb, nc, npar, ng = (np.resize(a, cap) for a in (ni, nb, nc, npar, ng))
                ni[n_nodes], nb[n_nodes], nc[n_nodes] = key
                npar[n_nodes] = near[idx]
                ng[n_nodes] = ng[near[idx]] + seg[idx]
                edge_levels.append(levels[idx, : n_used[idx] + 1].copy())
                seen.add(key)
                n_nodes += 1
                if arrived[idx]:
                    goal_node, goal_frac, goal_time = n_nodes - 1, float(fr[idx]), float(
                        t_end[idx])
                break
            if goal_node >= 0:
                break
        tree = self._tree(lat, ni[:n_nodes], nb[:n_nodes], npar[:n_nodes], edge_levels,
                          n_max, goal_node, goal_frac)
        stats = PlanStats(iterations, n_nodes, time.perf_counter() - t0)
        if goal_node < 0 and proof:
            return VTResult(
                PlannerStatus.INFEASIBLE, None, tree, stats, lat.grid, lat, math.nan,
                f"no timing exists within the limits (dynamic programming over the lattice: "
                f"{proof})")
        if goal_node < 0:
            return VTResult(
                PlannerStatus.TIMEOUT, None, tree, stats, lat.grid, lat, math.nan,
                f"VT budget exhausted after {iterations} iterations without reaching s = 1")
        chain = [goal_node]
        while npar[chain[-1]] >= 0:
            chain.append(int(npar[chain[-1]]))
        chain.reverse()
        all_t, all_s, all_v = [np.zeros(1)], [np.zeros(1)], [np.array([lat.c0 * lat.dv])]
        for node in chain[1:]:
            par = int(npar[node])
            fr_ = goal_frac if node == goal_node else math.nan
            t_k, s_k, v_k = timing_from_levels(lat, int(ni[par]), int(nb[par]),
                                               edge_levels[node], fr_)
            all_t.append(t_k[1:])
            all_s.append(s_k[1:])
            all_v.append(v_k[1:])
        timing = TimedTrajectory(path, np.concatenate(all_t), np.concatenate(all_s),
                                 np.concatenate(all_v), length=length, width=width,
                                 vehicle=vehicle, parks=self.config.goal_policy == "park")
        stats = PlanStats(iterations, n_nodes, time.perf_counter() - t0)
        return VTResult(PlannerStatus.EXACT, timing, tree, stats, lat.grid, lat, goal_time,
                        f"reached s = 1 at t = {goal_time:.2f} s")

    def _from_dp(self, path: Trajectory, lat: TimingLattice, dp: DPResult, t0: float,
                 iterations: int, n_nodes: int, length: float, width: float,
                 vehicle: int) -> VTResult:
        t_k, s_k, v_k = dp.knots
        timing = TimedTrajectory(path, t_k, s_k, v_k, length=length, width=width,
                                 vehicle=vehicle, parks=self.config.goal_policy == "park")
        tree = Tree(np.column_stack([t_k, s_k / path.length]),
                    np.arange(-1, t_k.size - 1))
        stats = PlanStats(iterations, n_nodes, time.perf_counter() - t0)
        return VTResult(PlannerStatus.EXACT, timing, tree, stats, lat.grid, lat,
                        dp.arrival_time, f"VT did not reach s = 1 in {iterations} iterations; "
                        f"timing from the dynamic-programming fallback")

    @staticmethod
    def _tree(lat: TimingLattice, ni: NDArray[np.int64], nb: NDArray[np.int64],
              npar: NDArray[np.int64], edge_levels: list[NDArray[np.int64]], n_max: int,
              goal_node: int, goal_frac: float) -> Tree:
        big_l = lat.grid.path_length
        n = ni.size
        pos = np.column_stack([ni * lat.step, nb * lat.unit / big_l])
        edges = np.repeat(pos[:, None, :], n_max + 2, axis=1)
        for node in range(1, n):
            par = int(npar[node])
            fr = goal_frac if node == goal_node else math.nan
            t_k, s_k, _ = timing_from_levels(lat, int(ni[par]), int(nb[par]), edge_levels[node],
                                             fr)
            m = t_k.size
            edges[node, :m, 0] = t_k
            edges[node, :m, 1] = s_k / big_l
            edges[node, m:] = edges[node, m - 1]
            pos[node] = edges[node, m - 1]
        return Tree(pos, npar, edges=edges)
