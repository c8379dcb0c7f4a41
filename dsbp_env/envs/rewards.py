"""Reward terms of the driving task, computed for all cars at once.

With ``d`` the distance [m] from the car's centre to its goal centre, per control step of
``dt`` seconds::

    progress  =  reward_progress  * (d_before - d_after)    (metres gained toward the goal)
    goal      =  reward_goal       if the car reached its goal disc in this step, else 0
    collision = -reward_collision  if the car crashed in this step, else 0
    time      = -reward_time * dt

and the reward is their sum. Every term is reported as ``info[agent]["reward_<term>"]``.
"""

from __future__ import annotations

import numpy as np

from dsbp_env._util.types import BoolArray, FloatArray
from dsbp_env.envs.config import EnvConfig

REWARD_TERMS: tuple[str, ...] = ("progress", "goal", "collision", "time")


def reward_terms(
    config: EnvConfig,
    distance_before: FloatArray,
    distance_after: FloatArray,
    reached: BoolArray,
    crashed: BoolArray,
) -> FloatArray:
    """``(..., 4)`` reward terms of cars ``(...)``, last axis in ``REWARD_TERMS`` order (the
    reward is their sum)."""
    terms = np.empty((*distance_after.shape, 4))
    terms[..., 0] = config.reward_progress * (distance_before - distance_after)
    terms[..., 1] = np.where(reached, config.reward_goal, 0.0)
    terms[..., 2] = np.where(crashed, -config.reward_collision, 0.0)
    terms[..., 3] = -config.reward_time * config.control_period
    return terms
