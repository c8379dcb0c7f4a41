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

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.types import BoolArray, FloatArray
from dsbp_env.core.physics import CAR_GOAL_X, CAR_GOAL_Y
from dsbp_env.envs.config import EnvConfig
from dsbp_env.jit import jit

REWARD_TERMS: tuple[str, ...] = ("progress", "goal", "collision", "time")


def reward_weights(config: EnvConfig) -> FloatArray:
    """``(4,)`` the per-step constants of the terms: progress per metre, goal bonus,
    collision penalty (negative), time penalty per step (negative)."""
    return np.array(
        [
            config.reward_progress,
            config.reward_goal,
            -config.reward_collision,
            -config.reward_time * config.control_period,
        ]
    )


@jit
def score_worlds(
    weights: FloatArray,
    car: FloatArray,
    states: FloatArray,
    live: BoolArray,
    active: BoolArray,
    nonphysical: BoolArray,
    finished: BoolArray,
    crashed: BoolArray,
    distance: FloatArray,
    steps: NDArray[np.int64],
    max_steps: int,
    after: FloatArray,
    terms: FloatArray,
    rewards: FloatArray,
    scored: BoolArray,
    terminated: BoolArray,
    truncated: BoolArray,
    done: BoolArray,
    live_after: BoolArray,
    ended: BoolArray,
) -> int:
    """One control step's scores of ``B`` worlds of ``N`` cars after the physics step.

    ``car (B, N, N_CAR)`` the core's per-car constants (goal centres), ``states (B, N, 6)``;
    ``live`` the cars live before the step, ``active (B,)`` the stepped worlds,
    ``nonphysical (B,)`` the diverged ones, ``distance`` the goal distances before the step,
    ``steps (B,)`` the control steps done.
    Writes ``after`` (goal distance, 0 where diverged), ``terms (B, N, 4)`` and ``rewards``
    (their sum, in order; 0 for cars not scored), ``scored`` (live, stepped, not diverged),
    ``terminated`` (reached or crashed), ``truncated`` (``max_steps`` reached, or
    diverged), ``done`` (either), ``live_after`` (scored and not done) and ``ended (B,)``
    (a stepped world without a live car left). Returns the number of done cars.
    """
    n_worlds, n = live.shape
    n_done = 0
    for b in range(n_worlds):
        left = False
        for i in range(n):
            diverged = nonphysical[b] and live[b, i]
            if diverged:
                after[b, i] = 0.0
            else:
                dx = states[b, i, 0] - car[b, i, CAR_GOAL_X]
                dy = states[b, i, 1] - car[b, i, CAR_GOAL_Y]
                after[b, i] = math.sqrt(dx * dx + dy * dy)
            ok = live[b, i] and active[b] and not diverged
            reached, crash = finished[b, i] and ok, crashed[b, i] and ok
            scored[b, i] = ok
            t0 = weights[0] * (distance[b, i] - after[b, i]) if ok else 0.0
            t1 = weights[1] if reached else 0.0
            t2 = weights[2] if crash else 0.0
            t3 = weights[3] if ok else 0.0
            terms[b, i, 0], terms[b, i, 1], terms[b, i, 2], terms[b, i, 3] = t0, t1, t2, t3
            rewards[b, i] = ((t0 + t1) + t2) + t3
            terminated[b, i] = reached or crash
            truncated[b, i] = (ok and not (reached or crash) and steps[b] >= max_steps) or diverged
            done[b, i] = terminated[b, i] or truncated[b, i]
            live_after[b, i] = ok and not done[b, i]
            left = left or live_after[b, i]
            n_done += done[b, i]
        ended[b] = active[b] and not left
    return n_done
