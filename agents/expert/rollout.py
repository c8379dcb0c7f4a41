"""Run a policy for whole episodes and record whether every car reached its goal.

``run_episode(env, policy, seed)`` drives one episode and returns an ``EpisodeOutcome``;
``run_episodes(scenario, policy, seeds)`` does it for several seeds on one env. Success means
every car reached its goal and none collided (a truncated car is not a success).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.policies.protocol import Policy
from dsbp_env.envs.parallel import DSBPParallelEnv, parallel_env
from dsbp_env.envs.scenario_source import ScenarioLike
from dsbp_env.episode import EpisodeHook
from dsbp_env.episode import run_episode as run_env_episode

COLLISION_KINDS: tuple[str, ...] = ("obstacle", "vehicle", "boundary")


@dataclass(frozen=True)
class EpisodeOutcome:
    """What happened in one episode."""

    seed: int | None
    scenario: str
    n_cars: int
    cars_at_goal: int
    collisions: dict[str, int]  # cars crashed, by kind ("obstacle", "vehicle", "boundary")
    truncated: int  # cars still driving at max_steps
    makespan: float  # time the last car reached its goal [s] (NaN unless success)
    steps: int  # control steps
    decisions: int  # act() calls
    act_seconds: float  # wall-clock time inside reset + act, planning included [s]
    info: dict[str, Any] = field(default_factory=dict)  # policy extras (expert: replans, ...)

    @property
    def success(self) -> bool:
        """Every car at its goal, no collision."""
        return self.cars_at_goal == self.n_cars and not any(self.collisions.values())

    @property
    def ms_per_decision(self) -> float:
        """Mean compute per decision (reset planning included) [ms]."""
        return 1e3 * self.act_seconds / max(self.decisions, 1)


def run_episode(
    env: DSBPParallelEnv,
    policy: Policy,
    seed: int | None = None,
    max_steps: int | None = None,
    disturb: Callable[[DSBPParallelEnv, int], None] | None = None,
) -> EpisodeOutcome:
    """Reset ``env`` with ``seed``, let ``policy`` drive until no agent is left.

    ``disturb(env, step)``, if given, runs before every decision (e.g. to push a car).
    """
    hooks = [_Disturb(disturb)] if disturb is not None else []
    stats = run_env_episode(
        env,
        policy,
        seed,
        hooks=hooks,
        max_steps=env.config.max_steps if max_steps is None else max_steps,
    )
    world = env.world
    assert world is not None
    kinds = [COLLISION_KINDS[k - 1] for k in world.collision.tolist() if k > 0]
    collisions = {k: kinds.count(k) for k in COLLISION_KINDS}
    at_goal = int(world.finished.sum())
    truncated = world.n - at_goal - len(kinds)  # truncated by the env or by max_steps here
    makespan = float(np.nanmax(world.event_time)) if at_goal == world.n else float("nan")
    info: dict[str, Any] = {}
    policy_stats = getattr(policy, "stats", None)
    if isinstance(policy_stats, Mapping):
        info = {
            k: policy_stats[k]
            for k in ("replans", "plan_seconds", "plan_attempts")
            if k in policy_stats
        }
    return EpisodeOutcome(
        seed,
        world.scenario.name,
        world.n,
        at_goal,
        collisions,
        truncated,
        makespan,
        stats.steps,
        stats.decisions,
        stats.reset_seconds + stats.act_seconds,
        info,
    )


class _Disturb(EpisodeHook):
    """Calls ``disturb(env, step)`` before every decision."""

    def __init__(self, disturb: Callable[[DSBPParallelEnv, int], None]) -> None:
        self._disturb = disturb

    def before_act(self, env: Any, step: int) -> None:
        """Disturb the env."""
        self._disturb(env, step)


def run_episodes(
    scenario: ScenarioLike,
    policy: Policy,
    seeds: Iterable[int],
    env_config: Mapping[str, Any] | None = None,
) -> list[EpisodeOutcome]:
    """One ``EpisodeOutcome`` per seed on one env of ``scenario`` (``env_config``: EnvConfig
    keys)."""
    env = parallel_env(scenario, **dict(env_config or {}))
    try:
        return [run_episode(env, policy, int(s)) for s in seeds]
    finally:
        env.close()


def success_rate(outcomes: Iterable[EpisodeOutcome]) -> float:
    """Fraction of successful episodes (NaN for none)."""
    flags = [o.success for o in outcomes]
    return float(np.mean(flags)) if flags else float("nan")
