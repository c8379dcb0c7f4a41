"""A parallel-env wrapper that keeps every car in the step dicts until the episode ends.

PettingZoo removes a finished agent from the dicts. Vectorising libraries that stack agents
into fixed-size arrays fill the hole themselves; AgileRL's ``AsyncPettingZooVecEnv`` fills it
with NaN, and the NaN observations and rewards then turn its PPO loss into NaN. With
``FixedAgents(env)`` a finished car stays in the dicts until the LAST car finishes: its
observation is frozen at its final one, its reward is 0, its ``terminated`` / ``truncated``
flags repeat its final ones and its info is its final info; its actions are ignored (the env
ignores actions for finished cars). The episode ends, and ``agents`` becomes empty, when every
car has finished, exactly as in the wrapped env.

The extra steps of a finished car are zero-reward steps with ``done`` set: a learner that
bootstraps on ``done`` (PPO/GAE) gets no return from them, and its critic learns a value of 0
there. Use it only for clients that need fixed agent sets (AgileRL); TorchRL's
``PettingZooWrapper(use_mask=True)`` and RLlib handle the PettingZoo semantics themselves.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.wrappers import BaseParallelWrapper


class FixedAgents(BaseParallelWrapper):
    """``env`` with every possible agent in each step's dicts until all have finished."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self._final: dict[str, tuple[Any, bool, bool, dict[str, Any]]] = {}
        self._running = False

    @property
    def agents(self) -> list[str]:
        """Every possible agent while the episode runs; empty once every car has finished."""
        return list(self.env.possible_agents) if self._running else []

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Reset the env; every car is live."""
        self._final = {}
        obs, infos = self.env.reset(seed=seed, options=options)
        self._running = bool(self.env.agents)
        return obs, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Step the live cars; the finished ones repeat their final entries with reward 0."""
        live = {a: act for a, act in actions.items() if a not in self._final}
        obs, rewards, terms, truncs, infos = self.env.step(live)
        for agent in list(obs):
            if terms.get(agent) or truncs.get(agent):
                self._final[agent] = (
                    obs[agent],
                    bool(terms[agent]),
                    bool(truncs[agent]),
                    infos.get(agent, {}),
                )
        for agent, (last_obs, term, trunc, info) in self._final.items():
            if agent not in obs:
                obs[agent], rewards[agent] = last_obs, 0.0
                terms[agent], truncs[agent], infos[agent] = term, trunc, info
        self._running = bool(self.env.agents)
        order = self.env.possible_agents
        return tuple(
            {a: d[a] for a in order if a in d}  # type: ignore[return-value]
            for d in (obs, rewards, terms, truncs, infos)
        )
