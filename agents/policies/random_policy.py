"""``RandomPolicy``: uniform random actions from one seeded ``np.random.Generator``."""

from __future__ import annotations

import numpy as np

from agents.policies.protocol import Actions, BasePolicy, Observations, live_agents
from dsbp_env.envs.parallel import DSBPParallelEnv


class RandomPolicy(BasePolicy):
    """Each live car gets an action drawn uniformly from its action space.

    Args:
        seed: seed of the policy's one Generator; ``reset(env, seed)`` re-seeds it when given.
    """

    name = "random"

    def __init__(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self, env: DSBPParallelEnv, seed: int | None = None) -> None:
        """Re-seed the Generator if ``seed`` is given (so an episode seed fixes the actions)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)

    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """Uniform samples in each agent's ``Box`` (physical or normalized)."""
        agents = live_agents(observations, env)
        if not agents:
            return {}
        low = np.stack([env.action_space(a).low for a in agents])
        high = np.stack([env.action_space(a).high for a in agents])
        u = self._rng.uniform(low, high).astype(np.float32)
        return dict(zip(agents, u, strict=True))
