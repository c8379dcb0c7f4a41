"""Reward shaping for separation: a TorchRL transform over ``DSBPTorchRLVectorEnv`` (extra marl).

Per step, every car ``i`` that acted (``("agents", "mask")`` True) gets the extra term

    separation_i = -penalty * sum_j max(0, 1 - d_ij / distance)

over the other cars ``j`` that were alive before the step or still are after it, ``d_ij``
the distance [m] between the car centres after the step (read from the raw ``state``), so a
pair closer than ``distance`` metres costs up to ``penalty`` per step each. The term is added
to the learner's reward only (the env's own rewards and the evaluation are unchanged); it is
a task option (``separation_penalty``, ``separation_distance``), off by default.
"""

from __future__ import annotations

from typing import Any

from agents.marl.extras import require

_transforms = require("torchrl.envs.transforms", "marl")
torch = require("torch", "marl")

GROUP = "agents"
STATE_FIELDS = 13  # per car in vector_env.state(): x, y, cos, sin, vx, vy, r, steer, gx, gy,
ALIVE = 10  # alive, crashed, finished


def separation_term(state: Any, acted: Any, penalty: float, distance: float) -> Any:
    """``(B, N)`` shaping term from the raw ``(B, 13 N + 1)`` state after the step and the
    ``(B, N)`` mask of the cars that acted."""
    b, n = acted.shape
    cars = state[:, : STATE_FIELDS * n].reshape(b, n, STATE_FIELDS)
    xy = cars[..., :2]
    present = acted | (cars[..., ALIVE] > 0.5)
    d = torch.linalg.vector_norm(xy[:, :, None] - xy[:, None], dim=-1)
    close = (1.0 - d / distance).clamp(min=0.0)
    other = present[:, None, :] & ~torch.eye(n, dtype=torch.bool)[None]
    return -penalty * (close * other).sum(-1) * acted


class SeparationShaping(_transforms.Transform):
    """Adds ``separation_term`` to ``("agents", "reward")`` at every step (module docstring)."""

    def __init__(self, penalty: float, distance: float = 8.0) -> None:
        if not penalty >= 0 or not distance > 0:
            raise ValueError(
                f"separation shaping needs penalty >= 0 and distance > 0 m, got "
                f"{penalty!r}, {distance!r}"
            )
        super().__init__(in_keys=["state"], out_keys=[(GROUP, "reward")])
        self.penalty, self.distance = float(penalty), float(distance)

    def _step(self, tensordict: Any, next_tensordict: Any) -> Any:
        acted = tensordict.get((GROUP, "mask"))
        term = separation_term(next_tensordict.get("state"), acted, self.penalty, self.distance)
        reward = next_tensordict.get((GROUP, "reward"))
        next_tensordict.set((GROUP, "reward"), reward + term.unsqueeze(-1).to(reward.dtype))
        return next_tensordict

    def _reset(self, tensordict: Any, tensordict_reset: Any) -> Any:
        return tensordict_reset
