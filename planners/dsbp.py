"""DSBP (the paper's Algorithm 3): decoupled planning for several cars, IRRT paths + VT timings.

1. Order the cars by priority (``Scenario.priority_order``: lower ``priority`` first, ties by
   index).
2. Plan a path for every car with IRRT (or the RRT baseline), ignoring the other cars.
3. The highest-priority car drives its path at its constant nominal speed. Every other car
   gets a VT timing (:mod:`planners.vt`) against the timed trajectories of all the cars
   before it, through its X_obs grid (:mod:`planners.xobs`). A path with reverse runs (cars
   with ``max_reverse_speed > 0``) stops at each cusp: the top car gets the fastest
   stop-and-go profile (:func:`planners.gears.stop_and_go_knots`), VT keeps the reverse
   speed and crosses cusps at its slowest level; since VT's extensions seldom slow down to
   that level, such a path takes the exact DP's timing (``dp_fallback``) when VT has not
   reached s = 1 after ``REVERSE_DP_AFTER`` (100) iterations.

Documented choices: the budget is shared by the whole call (each sub-planner gets what is left,
except that a car's path planner gets an equal share of the seconds left among the cars still
to plan, so that a car whose path cannot be found, e.g. one facing a wall without the reverse
gear, does not leave the cars after it without paths); a car whose path or timing fails is
reported (which car, which stage, why) and the cars after it are not timed, since they would
have to avoid a car without a plan. Goal policy (``DSBPConfig.goal_policy``): ``"leave"``
(default, the paper's and the env's default) - a car leaves the world at the end of its path,
so it stops being an obstacle then; ``"park"`` - it stays there at rest: VT treats parked
higher-priority cars as static obstacles from their arrival on, a car may arrive only when its
parking place stays clear of the higher-priority cars for ever, and no path ends in a higher-
priority car's parking place.
Restarts (beyond the paper, whose Algorithm 3 is one pass: ``restarts=0``): prioritized
decoupled planning can be infeasible for a given set of paths (e.g. a higher-priority path runs
head-on through a lower-priority car's lane; VT's exact DP check proves it). Then, while the
budget lasts, DSBP makes up to ``restarts`` (8) new passes; ``DSBPResult.attempts`` counts the
passes, and a path failure (the path planner already used the budget, or proved the goal
unreachable) is not retried. What a new pass re-plans (``DSBPConfig.replan``):

- ``"failed"`` (default): only the car whose timing failed gets a fresh path (a fresh child
  seed), ``REPLAN_ALONE`` (2) times; when it fails a third time, the cars that block it in
  its X_obs grid get fresh paths too. Every other car keeps its path, and a car's plan
  behind unchanged cars (same prefix of the order, same paths) is reused, so a pass costs
  one or a few IRRT runs and the timings from the first re-planned car on. Goal policy
  ``"park"``: a kept path that would end in a re-planned higher-priority car's new parking
  place is re-planned as well.
- ``"all"``: fresh paths for every car (the behaviour before ``replan`` existed, then with
  at most 3 restarts).

A first pass is the same under both, so a run that needs no restart is unchanged.
Mode (``DSBPConfig.mode``): ``"paper"`` (default) is Algorithm 3 as above. ``"alternatives"``
(the step-aside mode) lets lower-priority cars get out of the way:

- a car VT cannot time gets step-aside detours (:mod:`planners.step_aside`: its path shifted
  into a bay, an alcove or any room beside it that clears the opposing paths, tracked with the
  propagator), the first that VT can time (waiting in the pocket) is kept;
- when none can, the priority search promotes the car before the car that blocks it and redoes
  the timings (each order at most once); when no new order helps, the last order is timed once
  more with up to ``n_alternatives`` random via-point paths (:mod:`planners.alternatives`,
  at most ``VIA_SECONDS`` each);
- VT starts its exact DP proof alongside its own search after at most ``FAST_PROOF``
  iterations instead of 500 (``DSBPConfig.timing_config``), so that an impossible timing
  costs little; a car VT times as fast as in ``"paper"`` gets the same timing (the DP draws
  no random numbers), or the DP's earliest arrival if the DP ends first.

Same statuses, failures, restarts and shared budget as ``"paper"``.
Randomness: one ``np.random.Generator`` seeded from ``seed``; every ``solve`` draws entropy
from it and spawns independent child seeds (``np.random.SeedSequence``) for the sub-planners.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.config_dict import checked_config_dict
from dsbp_env._util.fields import CHECK, choice, instance, integer, validate_fields
from dsbp_env.errors import ConfigError, ConfigTypeError
from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.params import VehicleParams
from planners.alternatives import leaders_first, promote, sample_via_point, via_point_path
from planners.deprecation import legacy_space_and_config
from planners.gears import cap_violation, has_reverse, speed_caps, stop_and_go_knots
from planners.path_time_space import PathTimeSpace, TimingProblem
from planners.problem import PlanningProblem
from planners.result import (
    Budget,
    DeadlinePassed,
    PlannerResult,
    PlannerStatus,
    PlanResult,
    PlanStats,
)
from planners.rrt import IRRTConfig, IRRTPlanner, RRTPlanner
from planners.space import PlanningSpace
from planners.step_aside import detour_paths
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory
from planners.vt import GOAL_POLICIES, VTConfig, VTPlanner, VTResult
from planners.xobs import XObsGrid, rect_overlap

PATH_PLANNERS: tuple[str, ...] = ("irrt", "rrt")
MODES: tuple[str, ...] = ("paper", "alternatives")
REPLAN_POLICIES: tuple[str, ...] = ("failed", "all")
STAGES: tuple[str, ...] = ("paths", "xobs", "vt")


class StageSeconds(dict):
    """``DSBPResult.stage_seconds``: a dict of stage -> seconds whose deprecated key ``"irrt"``
    (the path stage, also when RRT runs) still reads ``"paths"`` with a DeprecationWarning."""

    def __missing__(self, key: str) -> float:
        if key == "irrt":
            warnings.warn(
                'stage_seconds["irrt"] is deprecated; use stage_seconds["paths"] (the '
                "path planner's time, IRRT or RRT)",
                DeprecationWarning,
                stacklevel=2,
            )
            return self["paths"]
        raise KeyError(key)


REVERSE_DP_AFTER = 100  # VT iterations before a path with cusps takes the DP's timing
REPLAN_ALONE = 2  # timing failures of a car that re-plan only its path (then its blockers too)
FAST_PROOF = 50  # VT iterations before the DP check in mode "alternatives"
MIN_EXTENSION = 5.0  # shortest IRRT extension in mode "alternatives" [m]
VIA_SECONDS = 2.0  # longest budget of one via-point path [s]
DETOUR_SLACK = 0.05  # detours clear opposing paths by twice the VT margin plus this [m]
DETOUR_SHARE = 0.25  # a car's detours (made and timed) get at most this share of the seconds
# left, so that the priority search still has time when each detour's DP is slow


def _path_options(where: str, value: Any) -> IRRTConfig | None:
    if value is not None and not isinstance(value, IRRTConfig):
        raise ConfigTypeError(f"{where} must be an IRRTConfig or None, got {type(value).__name__}")
    return value


@dataclass(frozen=True)
class DSBPConfig:
    """DSBP settings: path planner, its options and the VT settings; ``from_dict`` is strict."""

    path_planner: str = choice("irrt", PATH_PLANNERS)  # "irrt" (K-nearest) or "rrt" (K = 1
    # baseline)
    path_options: IRRTConfig | None = field(default=None, metadata={CHECK: _path_options})
    # the path planner's settings; None: IRRTConfig's defaults (with k = 1 for RRT)
    vt: VTConfig = instance(VTConfig, VTConfig)  # velocity tuning settings
    restarts: int = integer(8, lo=0)  # new passes (fresh paths) after a timing failure,
    # budget permitting
    replan: str = choice("failed", REPLAN_POLICIES)  # what a restart re-plans: "failed" (the
    # car whose timing failed, then its blockers) or "all" (every car)
    goal_policy: str = choice("leave", GOAL_POLICIES)  # "leave" (the paper, the env's
    # default) or "park"
    mode: str = choice("paper", MODES)  # "paper" (Algorithm 3) or "alternatives" (step-aside
    # paths, reordering)
    n_alternatives: int = integer(6, lo=0)  # via-point paths tried per car VT cannot time
    # ("alternatives")

    def __post_init__(self) -> None:
        if isinstance(self.path_options, Mapping):
            warnings.warn(
                "DSBPConfig(path_options=dict) is deprecated; pass an IRRTConfig",
                DeprecationWarning,
                stacklevel=3,
            )
            object.__setattr__(self, "path_options", self._options_from_dict(self.path_options))
        validate_fields(self)
        if self.vt.goal_policy != self.goal_policy:
            if self.vt.goal_policy != "leave":
                raise ConfigError(
                    f"DSBPConfig.goal_policy {self.goal_policy!r} differs from "
                    f"vt.goal_policy {self.vt.goal_policy!r}"
                )
            object.__setattr__(self, "vt", replace(self.vt, goal_policy=self.goal_policy))
        if (
            self.path_planner == "rrt"
            and self.path_options is not None
            and (self.path_options.k != 1)
        ):
            raise ConfigError(
                f"DSBPConfig.path_options.k: RRT has k = 1, got {self.path_options.k}"
            )

    def _options_from_dict(self, data: Mapping[str, Any]) -> IRRTConfig:
        """IRRTConfig from a dict of its fields (k defaults to 1 for RRT)."""
        default_k = {"k": 1} if self.path_planner == "rrt" else {}
        try:
            return IRRTConfig.from_dict({**default_k, **data})
        except ConfigError as exc:
            raise ConfigError(f"DSBPConfig.path_options: {exc}") from None

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DSBPConfig:
        """Build from a dict (``vt`` and ``path_options`` may be dicts); unknown keys raise a
        ConfigError."""
        data = checked_config_dict(cls, data)
        if isinstance(data.get("path_options"), Mapping):
            rrt = data.get("path_planner") == "rrt"
            options = {"k": 1, **data["path_options"]} if rrt else data["path_options"]
            try:
                data["path_options"] = IRRTConfig.from_dict(options)
            except ConfigError as exc:
                raise ConfigError(f"DSBPConfig.path_options: {exc}") from None
        return cls(**data)

    def timing_config(self) -> VTConfig:
        """The VT settings DSBP times with: ``vt``; in mode ``"alternatives"`` VT's DP proof
        runs alongside its search from at most ``FAST_PROOF`` iterations on, so that a car
        that cannot be timed is known soon and the step-aside search can go on. (Not the
        whole DP at once: that costs 0.1-0.3 s per car on an open map of 20 cars, where VT
        alone times most cars in a few ms.)
        """
        if self.mode == "paper":
            return self.vt
        return replace(
            self.vt,
            feasibility_check_after=min(self.vt.feasibility_check_after, FAST_PROOF),
        )

    def path_config(self) -> IRRTConfig:
        """The path planner's settings (``path_options``, or the defaults; K = 1 for RRT)."""
        if self.path_options is not None:
            return self.path_options
        return IRRTConfig(k=1) if self.path_planner == "rrt" else IRRTConfig()

    def path_space(self, world: PlanningSpace, params: VehicleParams) -> PlanningSpace:
        """One car's planning space: ``world`` with its parameters and the path checker's."""
        c = self.path_config()
        return world.with_vehicle(
            params, margin=c.margin, resolution=c.resolution, n_discs=c.n_discs
        )

    def make_path_planner(
        self, space: PlanningSpace, seed: int | None, speed: float | None = None
    ) -> IRRTPlanner:
        """A fresh path planner of the configured kind in ``space``.

        Mode ``"alternatives"``: for a car of nominal ``speed`` [m/s] and the default
        ``horizon`` in ``path_options``, one extension lasts at least ``MIN_EXTENSION / speed``
        seconds, so that a slow car's tree covers the map in as few nodes as a fast car's.
        """
        cls = RRTPlanner if self.path_planner == "rrt" else IRRTPlanner
        cfg = self.path_config()
        default_horizon = cfg.horizon == IRRTConfig.horizon
        if self.mode == "alternatives" and speed and default_horizon:
            cfg = replace(cfg, horizon=max(cfg.horizon, MIN_EXTENSION / speed))
        return cls(space, cfg, seed=seed)


@dataclass(frozen=True)
class VehicleFailure:
    """Why a car has no timed trajectory."""

    vehicle: int  # index in the scenario
    stage: str  # "setup" (checked before planning), "path", "timing" or "skipped"
    status: PlannerStatus
    reason: str

    def __str__(self) -> str:
        return f"vehicle {self.vehicle} ({self.stage}, {self.status.value}): {self.reason}"


@dataclass(frozen=True)
class VehiclePlan:
    """One car's plan: path result, timing, VT result and X_obs grid (for figures)."""

    vehicle: int  # index in the scenario
    rank: int  # 0 = highest priority
    path_result: PlanResult | None  # None when the car was skipped
    timing: TimedTrajectory | None  # φ_i(t) when planned
    vt_result: VTResult | None = None  # None for the highest-priority car
    xobs: XObsGrid | None = None  # None for the highest-priority car

    @property
    def success(self) -> bool:
        """True when the car has a timed trajectory."""
        return self.timing is not None


@dataclass(frozen=True)
class DSBPResult(PlannerResult):
    """Outcome of ``DSBPPlanner.solve``: status, per-car plans, stage times and failures."""

    status: PlannerStatus  # EXACT iff every car has a timed trajectory
    plans: tuple[VehiclePlan, ...]  # indexed by vehicle index
    order: tuple[int, ...]  # vehicle indices, highest priority first
    # wall-clock time per stage [s]: "paths" (the path planner, IRRT or RRT), "xobs", "vt"
    stage_seconds: dict[str, float]
    seconds: float  # total wall-clock time [s]
    failures: tuple[VehicleFailure, ...] = ()
    scenario: str = ""
    attempts: int = 1  # passes made (restarts after a timing failure add passes)
    stats: PlanStats = field(default_factory=lambda: PlanStats(0, 0, 0.0))  # summed over cars

    @property
    def success(self) -> bool:
        """True iff the status is ``EXACT``."""
        return self.status is PlannerStatus.EXACT

    @property
    def trajectories(self) -> tuple[TimedTrajectory | None, ...]:
        """The timed trajectory of every car (None where it failed)."""
        return tuple(p.timing for p in self.plans)

    @property
    def message(self) -> str:
        """A one-line summary (the failures, if any)."""
        if self.success:
            return f"all {len(self.plans)} vehicles planned and timed"
        return "; ".join(str(f) for f in self.failures)


class DSBPPlanner:
    """Decoupled sampling-based planner for every car of a ``Scenario``.

    ``DSBPPlanner(space, config, *, seed)``: ``space`` is the :class:`PlanningSpace` of the
    world (each car plans in it with its own ``VehicleParams`` and the path checker's margin);
    ``solve(scenario, budget)`` plans the scenario's cars (its world must be the space's).
    Keyword ``overrides`` set single :class:`DSBPConfig` fields. The deprecated form
    ``DSBPPlanner(config, seed=...)`` takes the world from the scenario at ``solve``.
    """

    def __init__(
        self,
        space: PlanningSpace | DSBPConfig | None = None,
        config: DSBPConfig | None = None,
        *,
        seed: int | None = None,
        **overrides: Any,
    ) -> None:
        space, config = legacy_space_and_config(
            "DSBPPlanner",
            space,
            config,
            PlanningSpace,
            DSBPConfig,
            "DSBPPlanner(PlanningSpace.from_scenario(scenario), config, seed=...)",
        )
        self.space = space
        base = config if config is not None else DSBPConfig()
        if not isinstance(base, DSBPConfig):
            raise TypeError(f"config must be a DSBPConfig, got {type(base).__name__}")
        if overrides:
            checked_config_dict(DSBPConfig, overrides, "DSBPPlanner", noun="option")
            data = {f.name: getattr(base, f.name) for f in fields(base)}
            base = DSBPConfig.from_dict({**data, **overrides})
        self.config = base
        self.rng = np.random.default_rng(seed)

    @classmethod
    def for_scenario(
        cls,
        scenario: Scenario,
        config: DSBPConfig | None = None,
        *,
        seed: int | None = None,
        **overrides: Any,
    ) -> DSBPPlanner:
        """``DSBPPlanner(PlanningSpace.from_scenario(scenario), config, seed=seed)``."""
        return cls(PlanningSpace.from_scenario(scenario), config, seed=seed, **overrides)

    def solve(
        self,
        scenario: Scenario,
        budget: Budget | None = None,
        start_speeds: Sequence[float] | NDArray[np.float64] | None = None,
    ) -> DSBPResult:
        """Plan and time every car of ``scenario`` within ``budget`` (default 5 s in total).

        ``start_speeds`` (optional, one per vehicle, [m/s] >= 0) are the cars' current speeds
        v_x (e.g. when replanning from the env's states). With it, every VT timing starts at
        the car's speed (top speed: its nominal speed), and the highest-priority car, if its
        speed differs from the nominal one, gets the fastest profile that changes speed at
        ``vt.a_max`` to the nominal speed. ``None`` (default): every car starts at its nominal
        speed, as in the paper.
        """
        if not isinstance(scenario, Scenario):
            raise TypeError(f"DSBP needs a Scenario, got {type(scenario).__name__}")
        starts = _check_start_speeds(start_speeds, scenario)
        budget = budget if budget is not None else Budget()
        if not isinstance(budget, Budget):
            raise TypeError(f"budget must be a Budget, got {type(budget).__name__}")
        if scenario.n_vehicles == 0:
            raise ValueError(f"scenario {scenario.name!r} has no vehicles to plan")
        t0 = time.perf_counter()
        order = tuple(scenario.priority_order())
        n = len(order)
        stage = StageSeconds.fromkeys(STAGES, 0.0)

        def remaining() -> Budget | None:
            if budget.max_seconds is None:
                return budget
            left = budget.max_seconds - (time.perf_counter() - t0)
            return Budget(budget.max_iterations, left) if left > 1e-3 else None

        spaces = self._spaces(scenario)
        failures = self._setup_failures(scenario, spaces, order, budget, t0)
        if failures:
            return DSBPResult(
                status=failures[0].status,
                plans=tuple(VehiclePlan(v, order.index(v), None, None) for v in range(n)),
                order=order,
                stage_seconds=stage,
                seconds=time.perf_counter() - t0,
                failures=tuple(failures),
                scenario=scenario.name,
                attempts=0,
            )
        attempts = 0
        carry = _Carry()
        while True:
            attempts += 1
            plans, failures, used = self._attempt(
                scenario, spaces, order, starts, stage, remaining, carry
            )
            if not (
                failures
                and attempts <= self.config.restarts
                and remaining() is not None
                and all(f.stage != "path" for f in failures)
            ):
                break
            carry = self._next_carry(carry, plans, failures[0])
        status = PlannerStatus.EXACT
        if failures:
            status = failures[0].status
        return DSBPResult(
            status=status,
            plans=tuple(plans[v] for v in range(n)),
            order=used,
            stage_seconds=stage,
            seconds=time.perf_counter() - t0,
            failures=tuple(failures),
            scenario=scenario.name,
            attempts=attempts,
            stats=_stats(plans, attempts, time.perf_counter() - t0),
        )

    def _spaces(self, scenario: Scenario) -> dict[int, PlanningSpace]:
        """Each car's planning space (the planner's world, checked against the scenario's)."""
        world = self.space
        if world is None:
            world = PlanningSpace.from_scenario(scenario)
        elif not world.same_world(scenario):
            raise ValueError(
                f"scenario {scenario.name!r} has other bounds or obstacles than "
                "the planner's PlanningSpace"
            )
        return {
            v: self.config.path_space(world, spec.params)
            for v, spec in enumerate(scenario.vehicles)
        }

    def _setup_failures(
        self,
        scenario: Scenario,
        spaces: dict[int, PlanningSpace],
        order: tuple[int, ...],
        budget: Budget,
        t0: float,
    ) -> list[VehicleFailure]:
        """Every car's start and goal checked before any car is planned (stage ``"setup"``),
        within ``budget`` from ``t0`` (``time.perf_counter()`` seconds).

        Per car: the path planner's checks (start valid with its margin, goal inside the bounds,
        outside obstacles and with room, goal connected to the start when affordable); per pair
        of cars: start footprints closer than twice the VT margin (they could never be timed).
        """
        failures = []
        for v in order:
            problem = PlanningProblem.from_scenario(scenario, v)
            early = spaces[v].check_problem(problem, budget, t0)
            if early is not None:
                failures.append(VehicleFailure(v, "setup", early[0], early[1]))
        margin = self.config.vt.margin
        for a, b in _overlapping_starts(scenario, margin):
            lower = max(a, b, key=order.index)
            failures.append(
                VehicleFailure(
                    lower,
                    "setup",
                    PlannerStatus.INVALID_START,
                    f"start footprint within {2 * margin} m (twice the VT margin) of vehicle "
                    f"{min(a, b, key=order.index)}'s start",
                )
            )
        return failures

    def _next_carry(
        self, carry: _Carry, plans: dict[int, VehiclePlan], first: VehicleFailure
    ) -> _Carry:
        """What the next pass keeps (``DSBPConfig.replan``): nothing (``"all"``), or every
        path but the failed car's, and but its blockers' too once it has failed more than
        ``REPLAN_ALONE`` times (``"failed"``)."""
        if self.config.replan == "all":
            return _Carry()
        v = first.vehicle
        failed = {**carry.failed, v: carry.failed.get(v, 0) + 1}
        replan = {v}
        grid = plans[v].xobs if v in plans else None
        if failed[v] > REPLAN_ALONE and grid is not None:
            replan |= _blockers(grid)
        return _Carry(carry.paths, carry.cache, replan, failed)

    def _attempt(
        self,
        scenario: Scenario,
        spaces: dict[int, PlanningSpace],
        order: tuple[int, ...],
        starts: NDArray[np.float64] | None,
        stage: dict[str, float],
        remaining: Callable[[], Budget | None],
        carry: _Carry,
    ) -> tuple[dict[int, VehiclePlan], list[VehicleFailure], tuple[int, ...]]:
        """One pass of the paper's two loops (paths, then timings) with fresh child seeds.

        ``carry`` holds what an earlier pass left (kept paths, plans by prefix, the cars to
        re-plan; see ``DSBPConfig.replan``); it is updated with this pass's paths.
        Mode ``"alternatives"``: cars are first reordered so that a car starting ahead of
        another on that car's path comes first (:func:`planners.alternatives.leaders_first`);
        a car VT cannot time gets step-aside detours, and when none can be timed, the
        priority search (:meth:`_priority_search`) reorders the cars.
        Returns the plans, the failures and the order used.
        """
        n = len(order)
        children = np.random.SeedSequence(int(self.rng.integers(2**63))).spawn(2 * n)
        seeds = [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in children]
        failures: list[VehicleFailure] = []
        paths: dict[int, PlanResult] = dict(carry.paths)
        fresh = self._plan_paths(
            scenario, spaces, order, seeds, stage, remaining, paths, failures, carry.replan
        )
        carry.paths = dict(paths)
        carry.forget(fresh)
        ctx = _Pass(
            scenario,
            spaces,
            starts,
            {v: seeds[n + r] for r, v in enumerate(order)},
            stage,
            remaining,
            paths,
            cache=carry.cache,
        )
        if self.config.mode == "alternatives" and not failures:
            order = leaders_first(order, scenario, paths)
        plans, timing_failures = self._time_paths(ctx, order)
        if self.config.mode == "alternatives" and not failures:
            order, plans, timing_failures = self._priority_search(
                ctx, order, plans, timing_failures
            )
        return plans, failures + timing_failures, order

    def _priority_search(
        self,
        ctx: _Pass,
        order: tuple[int, ...],
        plans: dict[int, VehiclePlan],
        failures: list[VehicleFailure],
    ) -> tuple[tuple[int, ...], dict[int, VehiclePlan], list[VehicleFailure]]:
        """Mode ``"alternatives"``: while a car cannot be timed, promote it before its blocker.

        Each order is tried at most once, and a car's successful plan behind the same cars is
        reused; when no new order helps, one last pass of the last order also tries via-point
        paths (:mod:`planners.alternatives`).
        """
        tried = {order}
        while failures and failures[0].stage == "timing" and ctx.remaining() is not None:
            first = failures[0]
            grid = plans[first.vehicle].xobs
            new = promote(order, first.vehicle, set() if grid is None else _blockers(grid))
            if new in tried:
                if ctx.via:
                    break
                ctx.via = True  # the last resort: the random via-point paths
            else:
                tried.add(new)
                order = new
            plans, failures = self._time_paths(ctx, order)
        return order, plans, failures

    def _plan_paths(
        self,
        scenario: Scenario,
        spaces: dict[int, PlanningSpace],
        order: tuple[int, ...],
        seeds: list[int],
        stage: dict[str, float],
        remaining: Callable[[], Budget | None],
        paths: dict[int, PlanResult],
        failures: list[VehicleFailure],
        replan: set[int] | None = None,
    ) -> set[int]:
        """Stage 1, the paper's first loop: a path per car, in priority order.

        ``replan``: the cars to plan anew (None: all of them); the others keep their path in
        ``paths``. Goal policy ``"park"``: a car's path may not end where a higher-priority car
        parks (its last pose, grown by twice the VT margin plus one X_obs column); a kept path
        that does is planned anew. Returns the cars planned anew.
        """
        parked: list[list[float]] = []
        vt = self.config.vt
        grow = 2.0 * vt.margin + vt.xobs_ds
        fresh: set[int] = set()
        for rank, v in enumerate(order):
            problem = PlanningProblem.from_scenario(scenario, v)
            if parked:
                problem = problem.excluding(np.array(parked))
            if _keeps_path(v, replan, paths, problem, scenario):
                self._park(parked, scenario, v, paths[v], grow)
                continue
            fresh.add(v)
            left = len(order) - rank if replan is None else _to_plan(order[rank:], replan, paths)
            sub = _path_share(remaining(), left)
            if sub is None:
                failures.append(
                    VehicleFailure(
                        v, "path", PlannerStatus.TIMEOUT, "the DSBP budget ran out before its path"
                    )
                )
                continue
            ts = time.perf_counter()
            planner = self.config.make_path_planner(spaces[v], seeds[rank], problem.speed)
            res = planner.solve(problem, sub)
            stage["paths"] += time.perf_counter() - ts
            paths[v] = res
            self._park(parked, scenario, v, res, grow)
            if not res.success:
                failures.append(
                    VehicleFailure(
                        v,
                        "path",
                        res.status,
                        f"{self.config.path_planner.upper()} found no path to the goal: "
                        f"{res.message or res.status.value}",
                    )
                )
        return fresh

    def _park(
        self, parked: list[list[float]], scenario: Scenario, v: int, res: PlanResult, grow: float
    ) -> None:
        """Goal policy ``"park"``: add car ``v``'s parking place (last pose, grown) to
        ``parked``."""
        if res.success and self.config.goal_policy == "park":
            p = scenario.vehicles[v].params
            parked.append([*res.path.poses[-1], p.length / 2 + grow, p.width / 2 + grow])

    def _time_paths(
        self, ctx: _Pass, order: tuple[int, ...]
    ) -> tuple[dict[int, VehiclePlan], list[VehicleFailure]]:
        """Stage 2, the paper's second loop: the top car at its speed, VT for the others."""
        failures: list[VehicleFailure] = []
        plans: dict[int, VehiclePlan] = {}
        timed: list[TimedTrajectory] = []
        blocked_by: int | None = None
        for rank, v in enumerate(order):
            res = ctx.paths.get(v)
            if res is None or not res.success:  # its path failure is already recorded
                plans[v] = VehiclePlan(v, rank, res, None)
                blocked_by = v if blocked_by is None else blocked_by
                continue
            if blocked_by is not None:
                failures.append(
                    VehicleFailure(
                        v,
                        "skipped",
                        PlannerStatus.INFEASIBLE,
                        f"not timed: higher-priority vehicle {blocked_by} has no plan",
                    )
                )
                plans[v] = VehiclePlan(v, rank, res, None)
                continue
            plans[v] = plan = self._plan_car(ctx, order[: rank + 1], res, timed)
            if plan.success and plan.timing is not None:
                timed.append(plan.timing)
                continue
            if plan.vt_result is None:
                failures.append(
                    VehicleFailure(
                        v,
                        "timing",
                        PlannerStatus.TIMEOUT,
                        "the DSBP budget ran out before its timing",
                    )
                )
            else:
                failures.append(
                    VehicleFailure(
                        v,
                        "timing",
                        plan.vt_result.status,
                        _timing_reason(plan.vt_result, order[:rank]),
                    )
                )
            blocked_by = v
        return plans, failures

    def _plan_car(
        self, ctx: _Pass, prefix: tuple[int, ...], res: PlanResult, timed: list[TimedTrajectory]
    ) -> VehiclePlan:
        """The plan of car ``prefix[-1]`` behind the cars ``prefix[:-1]`` (timed in ``timed``).

        A success is remembered for its prefix, so that the priority search does not time the
        same car behind the same cars twice.
        """
        v, rank = prefix[-1], len(prefix) - 1
        cached = ctx.cache.get(prefix)
        if cached is not None and cached.path_result is not None:
            ctx.paths[v] = cached.path_result
            return cached
        if rank == 0:
            plan = self._top_plan(ctx, v, res)
        else:
            plan = self._time_car(ctx, v, rank, res, timed)
            if not plan.success and self.config.mode == "alternatives":
                plan = self._alternatives(ctx, v, rank, timed, plan)
        if plan.success:
            ctx.cache[prefix] = plan
        return plan

    def _top_plan(self, ctx: _Pass, v: int, res: PlanResult) -> VehiclePlan:
        """The highest-priority car: its nominal speed (or a ramp from its start speed)."""
        spec = ctx.scenario.vehicles[v]
        length, width = spec.params.length, spec.params.width
        starts = ctx.starts
        if has_reverse(res.path):  # stop at every cusp (planners.gears)
            v0 = spec.speed if starts is None else float(starts[v])
            knots = stop_and_go_knots(
                res.path, v0, spec.speed, spec.params.max_reverse_speed, self.config.vt.a_max
            )
            tt = TimedTrajectory(res.path, *knots, length=length, width=width, vehicle=v)
        elif starts is None or abs(starts[v] - spec.speed) <= 1e-6:
            tt = TimedTrajectory.constant_speed(
                res.path, spec.speed, length=length, width=width, vehicle=v
            )
        else:
            tt = _ramp_timing(
                res.path, float(starts[v]), spec.speed, self.config.vt.a_max, length, width, v
            )
        tt = replace(tt, parks=self.config.goal_policy == "park")
        return VehiclePlan(v, 0, res, tt)

    def _time_car(
        self,
        ctx: _Pass,
        v: int,
        rank: int,
        res: PlanResult,
        timed: list[TimedTrajectory],
        whole_dp: bool = False,
    ) -> VehiclePlan:
        """VT for car ``v`` on ``res.path`` against the cars in ``timed``; ``whole_dp``: the
        whole DP at VT's check (for the step-aside paths, most of which cannot be timed)."""
        spec = ctx.scenario.vehicles[v]
        length, width = spec.params.length, spec.params.width
        vt_cfg = self.config.timing_config()
        if whole_dp:
            vt_cfg = replace(vt_cfg, dp_fallback=True)
        sub = ctx.remaining()
        if sub is None:
            return VehiclePlan(v, rank, res, None)
        ts = time.perf_counter()
        try:
            grid = vt_cfg.xobs_grid(res.path, timed, length, width, _deadline(sub))
        except DeadlinePassed:  # reported as TIMEOUT: the budget ran out before its timing
            return VehiclePlan(v, rank, res, None)
        finally:
            ctx.stage["xobs"] += time.perf_counter() - ts
        sub = ctx.remaining()
        if sub is None:
            return VehiclePlan(v, rank, res, None, None, grid)
        if has_reverse(res.path):  # cusps: VT's extensions rarely stop there; the DP does
            vt_cfg = replace(
                vt_cfg,
                dp_fallback=True,
                feasibility_check_after=min(vt_cfg.feasibility_check_after, REVERSE_DP_AFTER),
            )
        start_speed = spec.speed if vt_cfg.v_max is None else min(spec.speed, vt_cfg.v_max)
        if ctx.starts is not None:  # top speed stays the nominal one, start at its speed
            vt_cfg = replace(vt_cfg, v_max=start_speed)
            start_speed = min(float(ctx.starts[v]), start_speed)
        ts = time.perf_counter()
        vt_space = PathTimeSpace(
            res.path,
            tuple(timed),
            length,
            width,
            vt_cfg.margin,
            vt_cfg.xobs_dt,
            vt_cfg.xobs_ds,
            v,
            grid,
        )
        vt_res = VTPlanner(vt_space, vt_cfg, seed=ctx.vt_seeds[v]).solve(
            TimingProblem(start_speed), sub
        )
        ctx.stage["vt"] += time.perf_counter() - ts
        _check_gear_timing(vt_res)
        return VehiclePlan(v, rank, res, vt_res.timing, vt_res, grid)

    def _alternatives(
        self, ctx: _Pass, v: int, rank: int, timed: list[TimedTrajectory], failed: VehiclePlan
    ) -> VehiclePlan:
        """Step-aside detours, then via-point paths for car ``v``; the first VT can time."""
        if failed.vt_result is None or failed.path_result is None:
            return failed
        problem = PlanningProblem.from_scenario(ctx.scenario, v)
        if self.config.goal_policy == "park":
            problem = problem.excluding(_parking_places(ctx.scenario, ctx.paths, v, self.config.vt))
        plan = self._detours(ctx, v, rank, timed, problem, failed.path_result.path)
        if plan is None and ctx.via:
            plan = self._via_points(ctx, v, rank, timed, problem, failed.path_result.path)
        if plan is None:
            return failed
        return plan

    def _detours(
        self,
        ctx: _Pass,
        v: int,
        rank: int,
        timed: list[TimedTrajectory],
        problem: PlanningProblem,
        path: Trajectory,
    ) -> VehiclePlan | None:
        """Up to ``2 n_alternatives`` step-aside detours (:mod:`planners.step_aside`) timed,
        within ``DETOUR_SHARE`` of the seconds left; pockets the car reaches too late only in
        the last-resort pass (``ctx.via``)."""
        sub = ctx.remaining()
        if sub is None or self.config.n_alternatives == 0:
            return None
        deadline = (
            math.inf
            if sub.max_seconds is None
            else time.perf_counter() + DETOUR_SHARE * sub.max_seconds
        )
        ts = time.perf_counter()
        clearance = 2.0 * self.config.vt.margin + DETOUR_SLACK
        alts = detour_paths(
            ctx.spaces[v],
            problem,
            path,
            timed,
            clearance,
            2 * self.config.n_alternatives,
            deadline,
            in_time_only=not ctx.via,
        )
        ctx.stage["paths"] += time.perf_counter() - ts
        for alt in alts[: 2 * self.config.n_alternatives]:
            if ctx.remaining() is None or time.perf_counter() >= deadline:
                break
            plan = self._time_car(ctx, v, rank, alt, timed, whole_dp=True)
            if plan.success:
                ctx.paths[v] = alt
                return plan
        return None

    def _via_points(
        self,
        ctx: _Pass,
        v: int,
        rank: int,
        timed: list[TimedTrajectory],
        problem: PlanningProblem,
        path: Trajectory,
    ) -> VehiclePlan | None:
        """Up to ``n_alternatives`` via-point paths (:mod:`planners.alternatives`) timed."""
        rng = np.random.default_rng(ctx.vt_seeds[v])
        space = ctx.spaces[v]
        n_alt = self.config.n_alternatives
        avoid = np.concatenate([tt.path.positions for tt in timed]) if timed else None
        p = ctx.scenario.vehicles[v].params
        gap = p.circumradius + 0.5 * p.width + 2.0 * self.config.vt.margin
        for k in range(n_alt):
            sub = ctx.remaining()
            via = sample_via_point(rng, space, path, avoid, gap)
            if sub is None or via is None:
                break
            if sub.max_seconds is not None:  # a share of what is left, at most VIA_SECONDS
                sub = Budget(
                    sub.max_iterations, min(VIA_SECONDS, sub.max_seconds / (n_alt - k + 1))
                )
            planner = self.config.make_path_planner(space, int(rng.integers(2**62)), problem.speed)
            ts = time.perf_counter()
            alt = via_point_path(space, problem, via, planner.solve, sub)
            ctx.stage["paths"] += time.perf_counter() - ts
            if alt is None:
                continue
            plan = self._time_car(ctx, v, rank, alt, timed, whole_dp=True)
            if plan.success:
                ctx.paths[v] = alt
                return plan
        return None


@dataclass
class _Pass:
    """What one DSBP pass shares between its stages."""

    scenario: Scenario
    spaces: dict[int, PlanningSpace]
    starts: NDArray[np.float64] | None
    vt_seeds: dict[int, int]
    stage: dict[str, float]
    remaining: Callable[[], Budget | None]
    paths: dict[int, PlanResult]
    via: bool = False  # mode "alternatives": also try via-point paths
    cache: dict[tuple[int, ...], VehiclePlan] = field(default_factory=dict)  # by prefix


@dataclass
class _Carry:
    """What a DSBP pass leaves to the next one (``DSBPConfig.replan``)."""

    paths: dict[int, PlanResult] = field(default_factory=dict)  # the last pass's paths
    cache: dict[tuple[int, ...], VehiclePlan] = field(default_factory=dict)  # plans by prefix
    replan: set[int] | None = None  # cars to plan anew (None: every car)
    failed: dict[int, int] = field(default_factory=dict)  # timing failures per car so far

    def forget(self, cars: set[int]) -> None:
        """Drop the plans of every prefix that holds one of ``cars`` (their paths changed)."""
        for prefix in [p for p in self.cache if cars.intersection(p)]:
            del self.cache[prefix]


def _keeps_path(
    v: int,
    replan: set[int] | None,
    paths: dict[int, PlanResult],
    problem: PlanningProblem,
    scenario: Scenario,
) -> bool:
    """Whether car ``v`` keeps its earlier path: it is not to be re-planned, it has one, and
    the path ends where ``problem`` allows (goal policy ``"park"``)."""
    if replan is None or v in replan or v not in paths or not paths[v].success:
        return False
    if not problem.goal_exclusions.size:
        return True
    p = scenario.vehicles[v].params
    return bool(problem.end_allowed(paths[v].path.poses[-1:], p.length, p.width)[0])


def _to_plan(rest: tuple[int, ...], replan: set[int], paths: dict[int, PlanResult]) -> int:
    """How many cars of ``rest`` (the current one first) will be planned anew (at least 1)."""
    return max(1, sum(v in replan or v not in paths for v in rest))


def _check_gear_timing(vt_res: VTResult) -> None:
    """Refuse a VT timing of a path with cusps that does not keep the gears' speed caps (the
    lattice check must have enforced them; a timing that ignores them would look right)."""
    tt, lat = vt_res.timing, vt_res.lattice
    if tt is None or lat is None or not has_reverse(tt.path):
        return
    why = cap_violation(tt.s_knots, tt.v_knots, speed_caps(tt.path), lat.dv)
    if why is not None:
        raise RuntimeError(
            f"VT returned a timing of vehicle {tt.vehicle} that does not keep "
            f"its gears' speed caps: {why}"
        )


def _path_share(left: Budget | None, cars_left: int) -> Budget | None:
    """One car's path budget: an equal share of the seconds left among the ``cars_left``
    cars still to plan (what an easy car leaves goes to the later ones)."""
    if left is None or left.max_seconds is None or cars_left <= 1:
        return left
    return Budget(left.max_iterations, left.max_seconds / cars_left)


def _blockers(grid: XObsGrid) -> set[int]:
    """Vehicle indices that block some cell of ``grid`` (the tail included)."""
    return grid.blockers()


def _deadline(sub: Budget) -> float:
    """The ``time.perf_counter()`` second at which ``sub``'s seconds run out (inf: none)."""
    return math.inf if sub.max_seconds is None else time.perf_counter() + sub.max_seconds


def _parking_places(
    scenario: Scenario, paths: dict[int, PlanResult], v: int, vt: VTConfig
) -> NDArray[np.float64]:
    """(K, 5) last poses of every other planned car, grown as in stage 1 (``"park"``)."""
    grow = 2.0 * vt.margin + vt.xobs_ds
    rows = []
    for u, res in paths.items():
        if u != v and res.success:
            p = scenario.vehicles[u].params
            rows.append([*res.path.poses[-1], p.length / 2 + grow, p.width / 2 + grow])
    return np.array(rows).reshape(-1, 5)


def _stats(plans: dict[int, VehiclePlan], attempts: int, seconds: float) -> PlanStats:
    """Iterations and nodes of the last pass's sub-planners, summed; ``seconds`` in total."""
    its = nodes = 0
    for plan in plans.values():
        for sub in (plan.path_result, plan.vt_result):
            if sub is not None:
                its += sub.stats.iterations
                nodes += sub.stats.nodes
    return PlanStats(its, nodes, seconds)


def _overlapping_starts(scenario: Scenario, margin: float) -> list[tuple[int, int]]:
    """Pairs of cars whose start rectangles, each grown by ``margin`` [m], overlap."""
    specs = scenario.vehicles
    n = len(specs)
    if n < 2:
        return []
    pose = np.array([s.start for s in specs], dtype=np.float64)
    half = np.array([(s.params.length / 2 + margin, s.params.width / 2 + margin) for s in specs])
    ia, ib = np.triu_indices(n, 1)
    hit = rect_overlap(pose[ia, :2], pose[ia, 2], half[ia], pose[ib, :2], pose[ib, 2], half[ib])
    return [(int(a), int(b)) for a, b in zip(ia[hit], ib[hit], strict=True)]


def _check_start_speeds(
    start_speeds: Sequence[float] | NDArray[np.float64] | None, scenario: Scenario
) -> NDArray[np.float64] | None:
    """The validated ``(n,)`` start speeds, or None."""
    if start_speeds is None:
        return None
    arr = np.asarray(start_speeds, dtype=np.float64).reshape(-1)
    if arr.shape != (scenario.n_vehicles,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(
            f"start_speeds must be {scenario.n_vehicles} finite speeds >= 0 m/s (one per "
            f"vehicle of {scenario.name!r}), got {start_speeds!r}"
        )
    return arr


def _ramp_timing(
    path: Trajectory,
    v0: float,
    v_top: float,
    a_max: float,
    length: float,
    width: float,
    vehicle: int,
) -> TimedTrajectory:
    """From ``v0`` to ``v_top`` at ``a_max`` [m/s^2], then constant (or the path ends first)."""
    big_l = path.length
    d_ramp = abs(v_top * v_top - v0 * v0) / (2.0 * a_max)
    if big_l <= 1e-9:
        return TimedTrajectory(
            path,
            np.array([0.0, 1e-6]),
            np.zeros(2),
            np.full(2, v0),
            length=length,
            width=width,
            vehicle=vehicle,
        )
    if d_ramp >= big_l:  # the path ends during the speed change
        sign = 1.0 if v_top > v0 else -1.0
        v_end = math.sqrt(max(v0 * v0 + sign * 2.0 * a_max * big_l, 0.0))
        t_end = 2.0 * big_l / max(v0 + v_end, 1e-9)
        return TimedTrajectory(
            path,
            np.array([0.0, t_end]),
            np.array([0.0, big_l]),
            np.array([v0, v_end]),
            length=length,
            width=width,
            vehicle=vehicle,
        )
    t1 = abs(v_top - v0) / a_max
    t_end = t1 + (big_l - d_ramp) / v_top
    return TimedTrajectory(
        path,
        np.array([0.0, t1, t_end]),
        np.array([0.0, d_ramp, big_l]),
        np.array([v0, v_top, v_top]),
        length=length,
        width=width,
        vehicle=vehicle,
    )


def _timing_reason(res: VTResult, higher: tuple[int, ...]) -> str:
    """Explain a VT failure, naming the cars that block it."""
    grid = res.xobs
    who = sorted(grid.blockers(tail=False))
    base = res.message or res.status.value
    if who:
        return f"VT found no timing avoiding vehicle(s) {who}: {base}"
    return f"VT found no timing (higher-priority vehicles {list(higher)}): {base}"


__all__ = [
    "PATH_PLANNERS",
    "DSBPConfig",
    "DSBPPlanner",
    "DSBPResult",
    "VehicleFailure",
    "VehiclePlan",
]
