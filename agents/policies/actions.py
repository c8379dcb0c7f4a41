"""Policy-side helpers over the env's ``ActionType`` (``env.unwrapped.action_type``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.types import FloatArray
from dsbp_env.envs.parallel import DSBPParallelEnv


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
    return env.unwrapped.action_type.bounds()


def physical_to_env(
    env: DSBPParallelEnv, indices: NDArray[np.int64], physical: FloatArray
) -> NDArray[np.float32]:
    """``(m, 2)`` physical commands of cars ``indices`` in the env's action space (clipped)."""
    return env.unwrapped.action_type.from_physical(physical, indices).astype(np.float32)


def normalized_to_env(
    env: DSBPParallelEnv, indices: NDArray[np.int64], normalized: FloatArray
) -> NDArray[np.float32]:
    """``(m, 2)`` normalized ``[-1, 1]`` actions of cars ``indices`` in the env's action space."""
    return env.unwrapped.action_type.from_normalized(normalized, indices).astype(np.float32)
