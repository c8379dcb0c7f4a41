"""Quick success statistics of a policy on a scenario (training distribution or a built-in).

This is the trainer's own check (``dsbp train`` figures, the shipped models' JSON); the full
planner-vs-RL comparison is ``dsbp evaluate``.

    dsbp rollout agents/models/ppo_2car.zip --episodes 100 [--scenario NAME]
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from agents.policies.protocol import Policy, policy_env_overrides
from dsbp_env.envs.infos import NO_COLLISION, collision_name
from dsbp_env.envs.parallel import parallel_env
from dsbp_env.envs.scenario_source import ScenarioLike
from dsbp_env.episode import run_episode

HELD_OUT_SEED = 1_000_000  # evaluation seeds start here (training resets never use them)


def rollout_stats(
    policy: Policy,
    scenario: ScenarioLike,
    episodes: int,
    *,
    seed: int = 0,
    env_config: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Per-car and per-episode success, collision kinds and mean car return over ``episodes``."""
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
    cfg = {**policy_env_overrides(policy), **(env_config or {})}
    env = parallel_env(scenario, **cfg)
    car_success: list[bool] = []
    all_success: list[bool] = []
    returns: list[float] = []
    kinds: dict[str, int] = {"obstacle": 0, "vehicle": 0, "boundary": 0}
    for e in range(episodes):
        stats = run_episode(env, policy, seed + e)
        reached = {a: bool(stats.final_infos[a]["goal_reached"]) for a in env.possible_agents}
        for a in env.possible_agents:
            kind = stats.final_infos[a]["collision"]
            if kind != NO_COLLISION:
                kinds[collision_name(kind)] += 1
        car_success += list(reached.values())
        all_success.append(all(reached.values()))
        returns += [stats.returns[a] for a in env.possible_agents]
    n_cars = len(car_success)
    return {
        "scenario": getattr(env.scenario, "name", str(scenario))
        if not isinstance(scenario, str) or scenario != "procedural"
        else "procedural",
        "episodes": episodes,
        "seed": seed,
        "car_success_rate": round(float(np.mean(car_success)), 4),
        "all_cars_success_rate": round(float(np.mean(all_success)), 4),
        "collision_rate": {k: round(v / n_cars, 4) for k, v in kinds.items()},
        "mean_car_return": round(float(np.mean(returns)), 3),
    }


if __name__ == "__main__":  # the command line moved to the dsbp CLI
    raise SystemExit("python -m agents.rl.rollout moved: use `dsbp rollout`")
