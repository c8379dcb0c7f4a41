"""Conversions between physical actions, normalized actions and the env's action space."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from dsbp_env.envs.parallel import DSBPParallelEnv

FloatArray = NDArray[np.float64]


def agent_indices(env: DSBPParallelEnv, agents: Sequence[str]) -> NDArray[np.int64]:
    """Indices of ``agents`` in ``env.possible_agents``."""
    index = {a: i for i, a in enumerate(env.possible_agents)}
    try:
        return np.array([index[a] for a in agents], dtype=np.int64)
    except KeyError as exc:
        raise ValueError(
            f"unknown agent {exc.args[0]!r}; possible agents: {env.possible_agents}"
        ) from None


def physical_limits(env: DSBPParallelEnv) -> tuple[FloatArray, FloatArray]:
    """Per-car ``(n, 2)`` low / high of (steer [rad], speed [m/s]) of the current scenario."""
    vehicles = env.scenario.vehicles
    ms = np.array([v.params.max_steer for v in vehicles], dtype=np.float64)
    mv = np.array([v.params.max_speed for v in vehicles], dtype=np.float64)
    return np.column_stack((-ms, np.zeros_like(mv))), np.column_stack((ms, mv))


def physical_to_env(env: DSBPParallelEnv, indices: NDArray[np.int64], physical: FloatArray
                    ) -> NDArray[np.float32]:
    """``(m, 2)`` physical commands of cars ``indices`` in the env's action space (clipped)."""
    low, high = physical_limits(env)
    lo, hi = low[indices], high[indices]
    p = np.clip(np.asarray(physical, dtype=np.float64), lo, hi)
    if env.config.action_type == "physical":
        return p.astype(np.float32)
    span = np.where(hi > lo, hi - lo, 1.0)
    return np.clip(2.0 * (p - lo) / span - 1.0, -1.0, 1.0).astype(np.float32)


def normalized_to_env(env: DSBPParallelEnv, indices: NDArray[np.int64], normalized: FloatArray
                      ) -> NDArray[np.float32]:
    """``(m, 2)`` normalized ``[-1, 1]`` actions of cars ``indices`` in the env's action space."""
    u = np.clip(np.asarray(normalized, dtype=np.float64), -1.0, 1.0)
    if env.config.action_type == "normalized":
        return u.astype(np.float32)
    low, high = physical_limits(env)
    lo, hi = low[indices], high[indices]
    return (lo + 0.5 * (u + 1.0) * (hi - lo)).astype(np.float32)
