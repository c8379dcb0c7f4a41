"""The ``Policy`` protocol shared by the expert, SB3 models and the baselines.

A policy drives every live car of a ``DSBPParallelEnv``:

* ``name``: a short label used in tables;
* ``reset(env, seed)``: called after ``env.reset(...)``, before the first ``act`` of an
  episode (the expert plans here; seeded policies re-seed their one ``np.random.Generator``);
* ``act(observations, env)``: one action per LIVE agent (``env.agents``; after a step,
  ``observations`` also holds the agents that have just finished, which get no action), in
  the env's action space: physical (steer [rad], speed [m/s]) or normalized ``[-1, 1]^2``,
  whichever ``env.config.action_type`` says;
* optional ``overlays()``: drawings (``PathOverlay`` / ``TreeOverlay``) for the renderer;
* optional ``env_overrides()``: ``EnvConfig`` keys the policy needs (for example the
  observation settings an SB3 model was trained with).

``BasePolicy`` implements the optional parts and ``__call__(observations, env)``, so that a
policy can be passed where a callable ``policy(observations, env) -> actions`` is expected
(``dsbp_env.record_episode``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from dsbp_env.envs.parallel import DSBPParallelEnv

Observations = Mapping[str, np.ndarray]
Actions = dict[str, np.ndarray]


@runtime_checkable
class Policy(Protocol):
    """What the evaluation needs from a policy (see the module docstring)."""

    name: str

    def reset(self, env: DSBPParallelEnv, seed: int | None = None) -> None:
        """Prepare for the episode that ``env`` has just started."""
        ...

    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """Actions for the live agents (``env.agents``), in ``env``'s action space."""
        ...


class BasePolicy(ABC):
    """Convenience base: no-op ``reset``, no overlays, no env overrides, callable."""

    name: str = "policy"

    def reset(self, env: DSBPParallelEnv, seed: int | None = None) -> None:
        """Nothing to prepare by default."""
        del env, seed

    @abstractmethod
    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """Actions for the live agents (``env.agents``), in ``env``'s action space."""

    def overlays(self) -> Sequence[Any]:
        """No drawings by default."""
        return ()

    def env_overrides(self) -> dict[str, Any]:
        """No required env settings by default."""
        return {}

    def __call__(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """``act`` (so that a policy is a ``policy(observations, env)`` callable)."""
        return self.act(observations, env)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


def live_agents(observations: Observations, env: DSBPParallelEnv) -> list[str]:
    """The agents that need an action: those of ``env.agents`` present in ``observations``."""
    return [a for a in env.agents if a in observations]


def policy_overlays(policy: Policy) -> tuple[Any, ...]:
    """The policy's overlays, or ``()`` if it has no ``overlays`` method."""
    method = getattr(policy, "overlays", None)
    return tuple(method()) if callable(method) else ()


def policy_env_overrides(policy: Policy) -> dict[str, Any]:
    """The policy's required ``EnvConfig`` keys, or ``{}`` if it has no ``env_overrides``."""
    method = getattr(policy, "env_overrides", None)
    return dict(method()) if callable(method) else {}
