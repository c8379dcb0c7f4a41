"""Planning requests of the expert: the world as it is now, solved by DSBP with retries.

``current_scenario`` turns the env's world into a ``Scenario`` for the cars still driving:
their TRUE current poses become the starts (privileged information), finished cars are left
out (they have left the world), and wrecks that remain (``wreck_policy="remain"``) become
static polygon obstacles. ``plan_with_retries`` runs DSBP on it, trying new seeds and then
smaller margins when a car cannot be planned or timed, and returns the best attempt.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agents.expert.config import ExpertConfig
from dsbp_env.core.world import World
from dsbp_env.geometry import footprint_corners
from dsbp_env.scenarios.scenario import Scenario
from planners.dsbp import DSBPConfig, DSBPPlanner, DSBPResult
from planners.result import Budget
from planners.vt import VTConfig

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlanRequest:
    """A scenario of the cars to plan, and which world car each of its vehicles is."""

    scenario: Scenario  # starts = the cars' current poses
    cars: IntArray  # (m,) world index of planned vehicle j
    start_speeds: FloatArray  # (m,) current v_x of the cars [m/s]


@dataclass(frozen=True)
class PlanOutcome:
    """The chosen DSBP result of a request, its evaluation, the attempts and their time."""

    request: PlanRequest
    result: DSBPResult
    attempts: int
    seconds: float  # wall-clock time of all attempts [s]
    accepted: bool = True  # the evaluation accepted it (False: the best of failed attempts)
    evaluation: Any = None  # what the evaluation returned for it (e.g. a Prediction)

    @property
    def n_timed(self) -> int:
        """Cars with a timed trajectory."""
        return sum(p.timing is not None for p in self.result.plans)


def current_scenario(world: World, cars: IntArray) -> PlanRequest:
    """The request for world cars ``cars`` from their current states (see module docstring)."""
    base = world.scenario
    cars = np.asarray(cars, dtype=np.int64)
    obstacles = list(base.obstacles)
    wrecks = np.flatnonzero(world.crashed) if world.wreck_policy == "remain" else []
    for i in wrecks:
        corners = footprint_corners(world.states[i:i + 1, :3], world.length[i], world.width[i])
        obstacles.append(tuple((float(x), float(y)) for x, y in corners[0]))
    vehicles = tuple(
        dataclasses.replace(base.vehicles[i], start=tuple(float(v) for v in world.states[i, :3]))
        for i in cars
    )
    scenario = Scenario(base.name, base.bounds, tuple(obstacles), vehicles, base.description)
    return PlanRequest(scenario, cars, world.states[cars, 3].copy())


def margin_schedule(config: ExpertConfig, attempt: int) -> float:
    """Margin factor of attempt ``attempt`` (0-based): full margins for the first half of the
    attempts, then halved at every further attempt (so a car that has drifted near an obstacle
    or another car can still be planned)."""
    full = math.ceil(config.plan_attempts / 2)
    return 1.0 if attempt < full else 0.5 ** (attempt - full + 1)


Evaluation = Callable[[DSBPResult], tuple[bool, tuple[float, ...], Any]]
"""``result -> (accepted, score, payload)``: the higher score wins among rejected attempts."""


def plan_with_retries(request: PlanRequest, config: ExpertConfig, rng: np.random.Generator,
                      evaluate: Evaluation | None = None) -> PlanOutcome:
    """Solve ``request`` with DSBP, up to ``config.plan_attempts`` times (see module doc).

    Every attempt draws its planner seed from ``rng``; the budget is
    ``config.plan_iterations`` iterations per sub-planner (capped at ``config.plan_seconds``);
    the planner gets the cars' current speeds. An attempt is accepted when DSBP times every
    car and ``evaluate`` (if given) accepts it; otherwise the best-scoring attempt is returned
    with ``accepted=False``.
    """
    t0 = time.perf_counter()
    best: tuple[tuple[float, ...], DSBPResult, Any] | None = None
    attempts = 0
    for attempt in range(config.plan_attempts):
        attempts += 1
        f = margin_schedule(config, attempt)
        dsbp_cfg = DSBPConfig(
            path_planner=config.path_planner,
            path_options={"margin": config.obstacle_margin * f},
            vt=VTConfig(margin=config.vehicle_margin * f),
        )
        planner = DSBPPlanner(dsbp_cfg, seed=int(rng.integers(2**31 - 1)))
        budget = Budget(max_iterations=config.plan_iterations, max_seconds=config.plan_seconds)
        result = planner.solve(request.scenario, budget, start_speeds=request.start_speeds)
        timed = float(sum(p.timing is not None for p in result.plans))
        ok, score, payload = (True, (), None) if evaluate is None else evaluate(result)
        ok = ok and result.success
        key = (float(ok), *score, timed)
        if best is None or key > best[0]:
            best = (key, result, payload)
        if ok:
            break
    assert best is not None
    return PlanOutcome(request, best[1], attempts, time.perf_counter() - t0,
                       accepted=bool(best[0][0]), evaluation=best[2])
