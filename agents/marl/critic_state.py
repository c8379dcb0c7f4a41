"""The MAPPO critic's input with every car's observation appended to the global ``state``.

``vector_env.state()`` holds each car's pose, velocity, steer, goal and status and the
episode's elapsed fraction (``13 N + 1`` numbers): it says nothing of the obstacles. A
centralized critic that reads it alone cannot tell a car about to hit a wall from one on a
free road, while IPPO's critics read each car's lidar. ``CriticStateWithObservations``
appends the cars' observations, flattened in car order, to the (already normalized) ``state``,
so the critic sees the global state and every car's local view, as in MAPPO's
agent-specific global state. A dead car's observation is zero, as the env gives it. The env
and the actors are unchanged: the actors still read only their own car's observation.

Task key ``critic_observations`` (``agents.marl.benchmarl_vector``): off by default.
"""

from __future__ import annotations

from typing import Any

from agents.marl.extras import require

torch = require("torch", "marl")
_transforms = require("torchrl.envs.transforms", "marl")
Unbounded = require("torchrl.data", "marl").Unbounded


class CriticStateWithObservations(_transforms.Transform):
    """``state`` (B, S) becomes (B, S + N D): the state, then car 0's observation, car 1's..."""

    def __init__(self, group: str = "agents") -> None:
        super().__init__(in_keys=["state", (group, "observation")], out_keys=["state"])
        self.group = group

    def _call(self, tensordict: Any) -> Any:
        state = tensordict.get("state")
        observation = tensordict.get((self.group, "observation"))
        tensordict.set("state", torch.cat((state, observation.flatten(-2)), dim=-1))
        return tensordict

    def _reset(self, tensordict: Any, tensordict_reset: Any) -> Any:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Any) -> Any:
        """The ``state`` entry widened by ``N D`` (unbounded: the parts keep their scales)."""
        state = observation_spec["state"]
        observation = observation_spec[self.group]["observation"]
        width = state.shape[-1] + observation.shape[-2] * observation.shape[-1]
        observation_spec["state"] = Unbounded(
            shape=(*state.shape[:-1], width), dtype=state.dtype, device=state.device
        )
        return observation_spec
