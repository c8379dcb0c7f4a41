"""Shared helpers of the agents tests: a tiny training config and a two-car test scenario."""

from __future__ import annotations

import math
from typing import Any

from agents.rl.config import TrainConfig
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec


def tiny_config(**changes: Any) -> TrainConfig:
    """A PPO config that trains in about a second (2 cars, 1 env copy, short rollouts)."""
    base: dict[str, Any] = {
        "algo": "ppo",
        "timesteps": 128,
        "seed": 3,
        "n_cars": 2,
        "n_obstacles": 3,
        "n_envs": 1,
        "n_steps": 32,
        "batch_size": 32,
        "n_epochs": 2,
        "net_arch": [16, 16],
        "checkpoint_every": 0,
        "learning_starts": 32,
        "buffer_size": 1000,
        "sac_batch_size": 16,
        "demo_episodes": 4,
        "bc_epochs": 5,
        "env": {"normalize_observations": True, "max_steps": 30},
    }
    base.update(changes)
    return TrainConfig.from_dict(base)


def crash_scenario() -> Scenario:
    """car_0 faces the left boundary 8 m away (crashes at once); car_1 drives 40 m freely."""
    return Scenario(
        name="crash_and_drive",
        bounds=(0.0, 0.0, 100.0, 100.0),
        obstacles=(),
        vehicles=(
            VehicleSpec(start=(8.0, 80.0, math.pi), goal=(60.0, 80.0)),
            VehicleSpec(start=(20.0, 20.0, 0.0), goal=(60.0, 20.0)),
        ),
    )
