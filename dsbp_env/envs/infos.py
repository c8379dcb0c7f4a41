"""The per-agent info dict of the environments: numeric, one type per key, same keys always.

| key                | type  | meaning                                                     |
|--------------------|-------|-------------------------------------------------------------|
| collision          | int   | collision kind code (table below); 0 while not crashed      |
| collided_with      | int   | index in ``possible_agents`` of the other car; -1 for none  |
| goal_reached       | bool  | the car reached its goal disc                               |
| distance_to_goal   | float | distance of the car's centre to its goal centre [m]         |
| reward_progress    | float | progress term of this step's reward (0.0 at reset)          |
| reward_goal        | float | goal term                                                   |
| reward_collision   | float | collision term                                              |
| reward_time        | float | time term                                                   |

Collision kind codes (``collision_name(code)`` / ``collision_code(name)``):

| code | name       |
|------|------------|
| 0    | "none"     |
| 1    | "obstacle" |
| 2    | "vehicle"  |
| 3    | "boundary" |
"""

from __future__ import annotations

from typing import Any

from dsbp_env.envs.rewards import REWARD_TERMS

COLLISION_KIND_NAMES: tuple[str, ...] = ("none", "obstacle", "vehicle", "boundary")
"""``COLLISION_KIND_NAMES[code]`` is the name of collision code ``code`` (the World's codes)."""
NO_COLLISION = 0
NO_AGENT = -1
REWARD_KEYS: tuple[str, ...] = tuple(f"reward_{t}" for t in REWARD_TERMS)
INFO_KEYS: tuple[str, ...] = (
    "collision",
    "collided_with",
    "goal_reached",
    "distance_to_goal",
    *REWARD_KEYS,
)
INFO_TYPES: dict[str, type] = {
    "collision": int,
    "collided_with": int,
    "goal_reached": bool,
    "distance_to_goal": float,
    **dict.fromkeys(REWARD_KEYS, float),
}


def collision_name(code: int) -> str:
    """The name of collision kind ``code`` (``"none"``, ``"obstacle"``, ``"vehicle"``,
    ``"boundary"``); an unknown code raises a ValueError."""
    if (
        isinstance(code, bool)
        or not 0 <= int(code) < len(COLLISION_KIND_NAMES)
        or code != int(code)
    ):
        raise ValueError(
            f"unknown collision code {code!r}; codes: {dict(enumerate(COLLISION_KIND_NAMES))}"
        )
    return COLLISION_KIND_NAMES[int(code)]


def collision_code(name: str) -> int:
    """The code of collision kind ``name``; an unknown name raises a ValueError."""
    try:
        return COLLISION_KIND_NAMES.index(name)
    except ValueError:
        raise ValueError(
            f"unknown collision kind {name!r}; kinds: {COLLISION_KIND_NAMES}"
        ) from None


def agent_info(
    collision: int, collided_with: int, goal_reached: bool, distance: float, rewards: list[float]
) -> dict[str, Any]:
    """One agent's info dict with the documented keys and types (``rewards`` in
    ``REWARD_TERMS`` order; the arguments are Python numbers, e.g. from ``tolist()``)."""
    progress, goal, crash, time = rewards
    return {
        "collision": int(collision),
        "collided_with": int(collided_with),
        "goal_reached": bool(goal_reached),
        "distance_to_goal": float(distance),
        "reward_progress": float(progress),
        "reward_goal": float(goal),
        "reward_collision": float(crash),
        "reward_time": float(time),
    }
