"""Planning requests of the expert: the world as it is now, solved by DSBP with retries.

``plan_request`` turns the env's world into a ``PlanRequest`` (a ``Scenario`` and the cars'
speeds) for the cars still driving:
their TRUE current poses become the starts (privileged information), finished cars are left
out (they have left the world; under ``goal_policy="park"`` they stay, as static polygon
obstacles, and DSBP plans with the same goal policy), and wrecks that remain
(``wreck_policy="remain"``) become static polygon obstacles. ``plan_with_retries`` runs
DSBP on it, trying new seeds and then smaller margins when a car cannot be planned or
timed, and returns the best attempt.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.expert.config import ExpertConfig
from dsbp_env._util.types import FloatArray, IntArray
from dsbp_env.core.world import World
from dsbp_env.geometry import footprint_corners
from dsbp_env.scenarios.scenario import Scenario
from planners.dsbp import DSBPConfig, DSBPPlanner, DSBPResult
from planners.result import Budget
from planners.rrt import IRRTConfig

MIN_MARGIN_FACTOR = 0.125  # smallest margin, relative to the configured one
MAX_MARGIN_FACTOR = 3.0  # largest margin, relative to the configured one
SLOW_FACTOR = 0.75  # speed factor per retry of a car predicted to hit an obstacle
MIN_SPEED_FACTOR = 0.4  # slowest planned speed, relative to the nominal one


@dataclass(frozen=True)
class PlanRequest:
    """A scenario of the cars to plan, and which world car each of its vehicles is."""

    scenario: Scenario  # starts = the cars' current poses
    cars: IntArray  # (m,) world index of planned vehicle j
    start_speeds: FloatArray  # (m,) current v_x of the cars [m/s]
    goal_policy: str = "leave"  # the env's goal policy, planned with


@dataclass(frozen=True)
class PlanOutcome:
    """The chosen DSBP result of a request, its evaluation, the attempts and their time."""

    request: PlanRequest
    result: DSBPResult
    attempts: int
    seconds: float  # wall-clock time of all attempts [s]
    accepted: bool = True  # the evaluation accepted it (False: the best of failed attempts)
    evaluation: Any = None  # what the evaluation returned for it (e.g. a Prediction)


def plan_request(world: World, cars: IntArray) -> PlanRequest:
    """The request for world cars ``cars`` from their current states (see module docstring)."""
    base = world.scenario
    cars = np.asarray(cars, dtype=np.int64)
    obstacles = list(base.obstacles)
    wrecks = list(np.flatnonzero(world.crashed)) if world.wreck_policy == "remain" else []
    if world.goal_policy == "park":
        wrecks += list(np.flatnonzero(world.finished))
    for i in wrecks:
        corners = footprint_corners(world.states[i : i + 1, :3], world.length[i], world.width[i])
        obstacles.append(tuple((float(x), float(y)) for x, y in corners[0]))
    vehicles = tuple(
        dataclasses.replace(base.vehicles[i], start=tuple(float(v) for v in world.states[i, :3]))
        for i in cars
    )
    scenario = Scenario(base.name, base.bounds, tuple(obstacles), vehicles, base.description)
    return PlanRequest(scenario, cars, np.maximum(world.states[cars, 3], 0.0), world.goal_policy)


def current_scenario(world: World, cars: IntArray) -> PlanRequest:
    """Deprecated name of :func:`plan_request` (it returns a ``PlanRequest``, not a Scenario)."""
    warnings.warn(
        "current_scenario is deprecated; use plan_request (it returns a PlanRequest)",
        DeprecationWarning,
        stacklevel=2,
    )
    return plan_request(world, cars)


@dataclass(frozen=True)
class RetryHint:
    """How to change the next attempt after a rejected plan."""

    obstacle_factor: float = 1.0  # scales the obstacle margin
    vehicle_factor: float = 1.0  # scales the vehicle margin
    slow_down: tuple[int, ...] = ()  # vehicles (request order) to plan at SLOW_FACTOR x speed


Evaluation = Callable[[DSBPResult], tuple[bool, tuple[float, ...], Any, RetryHint]]
"""``result -> (accepted, score, payload, hint)``: the higher score wins among rejected
attempts; the hint adapts the next attempt."""


def with_speeds(request: PlanRequest, factors: FloatArray) -> PlanRequest:
    """``request`` with every vehicle's nominal speed scaled by ``factors`` (m,)."""
    vehicles = tuple(
        dataclasses.replace(v, speed=v.speed * float(f))
        for v, f in zip(request.scenario.vehicles, factors, strict=True)
    )
    return dataclasses.replace(
        request, scenario=dataclasses.replace(request.scenario, vehicles=vehicles)
    )


def plan_with_retries(
    request: PlanRequest,
    config: ExpertConfig,
    rng: np.random.Generator,
    evaluate: Evaluation | None = None,
) -> PlanOutcome:
    """Solve ``request`` with DSBP, up to ``config.plan_attempts`` times (see module doc).

    Every attempt draws its planner seed from ``rng``; the budget is
    ``config.plan_iterations`` iterations per sub-planner (capped at ``config.plan_seconds``);
    the planner gets the cars' current speeds. An attempt is accepted when DSBP times every
    car and ``evaluate`` (if given) accepts it; otherwise the best-scoring attempt is returned
    with ``accepted=False``.

    Margins: the first attempt uses the configured ones. When DSBP cannot time every car a
    second time, both margins are halved (a car may have drifted near an obstacle or another
    car); when ``evaluate`` rejects a plan, the margins are scaled by the factors it returns
    (e.g. a larger obstacle margin after a predicted obstacle collision), within
    ``[MIN_MARGIN_FACTOR, MAX_MARGIN_FACTOR]`` of the configured ones, and the cars it names
    are planned at ``SLOW_FACTOR`` times their speed (down to ``MIN_SPEED_FACTOR`` times the
    nominal one): a slower car turns in less distance under the steer-rate limit.
    """
    t0 = time.perf_counter()
    best: tuple[tuple[float, ...], DSBPResult, Any, PlanRequest] | None = None
    attempts = 0
    f_obs = f_veh = 1.0
    f_speed = np.ones(request.cars.size)
    plan_failures = 0
    base_request = request
    for _ in range(config.plan_attempts):
        attempts += 1
        request = with_speeds(base_request, f_speed) if np.any(f_speed < 1.0) else base_request
        result = _solve_once(request, config, rng, f_obs, f_veh)
        plan_failures += not result.success
        ok, score, payload, hint = _judge(result, evaluate, plan_failures)
        timed = float(sum(p.timing is not None for p in result.plans))
        key = (float(ok), *score, timed)
        if best is None or key > best[0]:
            best = (key, result, payload, request)
        if ok:
            break
        f_obs = min(max(f_obs * hint.obstacle_factor, MIN_MARGIN_FACTOR), MAX_MARGIN_FACTOR)
        f_veh = min(max(f_veh * hint.vehicle_factor, MIN_MARGIN_FACTOR), MAX_MARGIN_FACTOR)
        for j in hint.slow_down:
            f_speed[j] = max(f_speed[j] * SLOW_FACTOR, MIN_SPEED_FACTOR)
    assert best is not None
    return PlanOutcome(
        best[3],
        best[1],
        attempts,
        time.perf_counter() - t0,
        accepted=bool(best[0][0]),
        evaluation=best[2],
    )


def _solve_once(
    request: PlanRequest,
    config: ExpertConfig,
    rng: np.random.Generator,
    f_obs: float,
    f_veh: float,
) -> DSBPResult:
    """One DSBP attempt with the margins scaled by ``f_obs`` / ``f_veh`` (seed from ``rng``)."""
    dsbp_cfg = _scaled_planner(config, f_obs, f_veh, request.goal_policy)
    planner = DSBPPlanner.for_scenario(
        request.scenario, dsbp_cfg, seed=int(rng.integers(2**31 - 1))
    )
    budget = Budget(max_iterations=config.plan_iterations, max_seconds=config.plan_seconds)
    return planner.solve(request.scenario, budget, start_speeds=request.start_speeds)


def _judge(
    result: DSBPResult, evaluate: Evaluation | None, plan_failures: int
) -> tuple[bool, tuple[float, ...], Any, RetryHint]:
    """``(accepted, score, payload, hint)`` of one attempt: a plan that does not time every
    car is rejected (and from the second such failure the margins are halved)."""
    if not result.success:
        hint = RetryHint(0.5, 0.5) if plan_failures >= 2 else RetryHint()
        return False, (-1.0,), None, hint
    if evaluate is None:
        return True, (), None, RetryHint()
    return evaluate(result)


def _scaled_planner(
    config: ExpertConfig, f_obs: float, f_veh: float, goal_policy: str
) -> DSBPConfig:
    """``config.planner`` with its margins scaled by ``f_obs`` / ``f_veh``, for ``goal_policy``."""
    p = config.planner
    options = p.path_options or IRRTConfig(k=1 if p.path_planner == "rrt" else IRRTConfig.k)
    return dataclasses.replace(
        p,
        goal_policy=goal_policy,
        path_options=dataclasses.replace(options, margin=options.margin * f_obs),
        vt=dataclasses.replace(p.vt, margin=p.vt.margin * f_veh, goal_policy=goal_policy),
    )
