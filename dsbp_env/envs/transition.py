"""One control step of a batch of worlds: the episode logic shared by every dsbp env.

Actions are mapped to physical commands by the env's ``ActionType`` beforehand.

``DSBPParallelEnv`` (B = 1, dicts) and ``DSBPVectorEnv`` (B worlds, arrays) both call these
functions on a ``dsbp_env.core.BatchWorld``, so their observations, rewards, terminations and
infos are the same computation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.types import BoolArray, FloatArray
from dsbp_env.core.batch import BatchWorld
from dsbp_env.core.physics import CAR_GOAL_X, CAR_GOAL_Y
from dsbp_env.envs.config import EnvConfig
from dsbp_env.envs.observations import ObservationBuilder
from dsbp_env.envs.rewards import REWARD_TERMS, reward_weights, score_worlds


@dataclass
class Transition:
    """Arrays ``(B, N)`` of one step (rows of cars not ``live`` before the step are zero)."""

    obs: NDArray[np.float32]  # (B, N, D)
    rewards: FloatArray
    terminated: BoolArray
    truncated: BoolArray
    terms: FloatArray  # (B, N, len(REWARD_TERMS))
    distance: FloatArray  # goal distance after the step [m]
    live: BoolArray  # cars still live after the step
    done: BoolArray  # terminated | truncated
    n_done: int  # done cars
    ended: BoolArray  # (B,) stepped worlds without a live car left


def goal_distance(core: BatchWorld, world: int | None = None) -> FloatArray:
    """``(B, N)`` distance [m] of every car's centre to its goal centre, or ``(N,)`` of
    world ``world`` only (the same values)."""
    states, car = (
        (core.states, core.car) if world is None else (core.states[world], core.car[world])
    )
    dx = states[..., 0] - car[..., CAR_GOAL_X]
    dy = states[..., 1] - car[..., CAR_GOAL_Y]
    return np.sqrt(dx * dx + dy * dy)


def start_poses(
    core: BatchWorld,
    b: int,
    base: FloatArray,
    nominal: FloatArray,
    config: EnvConfig,
    rng: np.random.Generator,
) -> FloatArray:
    """World ``b``'s start poses: ``base`` plus the configured jitter from ``rng``, redrawn
    (up to 20 times, then ``base``) while the jittered cars collide."""
    cfg = config
    if cfg.start_jitter_xy == 0.0 and cfg.start_jitter_heading == 0.0:
        return base
    jitter = np.array([cfg.start_jitter_xy, cfg.start_jitter_xy, cfg.start_jitter_heading])
    for _ in range(20):
        poses = base + rng.uniform(-1.0, 1.0, size=base.shape) * jitter
        core.reset_world(b, poses, nominal)
        if not np.any(np.column_stack(core.collision_report(b))):
            return poses
    return base


def step_batch(
    core: BatchWorld,
    config: EnvConfig,
    observer: ObservationBuilder,
    live: BoolArray,
    distance: FloatArray,
    steps: NDArray[np.int64],
    active: BoolArray,
    *,
    weights: FloatArray | None = None,
) -> Transition:
    """Step the ``active`` worlds one control period and score the ``live (B, N)`` cars.

    ``distance`` is the goal distance before the step, ``steps`` the control steps done
    after this one (truncation at ``config.max_steps``). Inactive worlds' rows are zero.
    A world that turned non-physical (``core.nonphysical``, with a flagging core) is
    truncated: its live cars get truncated=True, reward 0 and observation 0. ``weights``
    are ``reward_weights(config)`` (computed here if not given).
    """
    cfg = config
    core.step(cfg.n_substeps, active)
    b, n = live.shape
    after, rewards = np.empty((b, n)), np.empty((b, n))
    terms = np.empty((b, n, len(REWARD_TERMS)))
    scored, terminated, truncated, done, left = np.empty((5, b, n), dtype=bool)
    ended = np.empty(b, dtype=bool)
    n_done = score_worlds(
        reward_weights(cfg) if weights is None else weights,
        core.car,
        core.states,
        np.ascontiguousarray(live),
        np.ascontiguousarray(active),
        core.nonphysical,
        core.finished,
        core.crashed,
        np.ascontiguousarray(distance, dtype=np.float64),
        np.ascontiguousarray(steps, dtype=np.int64),
        cfg.max_steps,
        after,
        terms,
        rewards,
        scored,
        terminated,
        truncated,
        done,
        left,
        ended,
    )
    obs = observer.compute_batch(core, scored)
    return Transition(
        obs, rewards, terminated, truncated, terms, after, left, done, int(n_done), ended
    )
