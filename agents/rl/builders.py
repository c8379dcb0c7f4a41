"""The model and env builders shared by PPO / SAC training (``train``) and behaviour cloning
(``bc``), and the run summary both write beside the model."""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm

from agents.rl.config import TrainConfig
from agents.rl.lean_ppo import lean_ppo
from agents.rl.monitor import monitor_stats
from agents.rl.vec_env import MultiCarVecEnv
from dsbp_env._util.machine_info import cpu_model

SB3_CLASSES: dict[str, type[BaseAlgorithm]] = {"PPO": PPO, "SAC": SAC}


@dataclass(frozen=True)
class TrainResult:
    """Where the outputs went and the measured figures of the run."""

    model_path: Path
    config_path: Path
    monitor_path: Path | None  # None for behaviour cloning
    figure_path: Path | None
    summary: dict[str, Any]


def make_training_env(
    config: TrainConfig, monitor_path: str | os.PathLike[str] | None = None
) -> MultiCarVecEnv:
    """The VecEnv of ``config``: ``n_envs`` procedural env copies with ``n_cars`` cars each."""
    return MultiCarVecEnv(
        "procedural",
        n_envs=config.n_envs,
        env_config=config.env_config,
        reward_scale=config.reward_scale,
        monitor_path=monitor_path,
    )


def build_model(
    config: TrainConfig,
    env: MultiCarVecEnv,
    tensorboard: str | None = None,
    algo: str | None = None,
) -> BaseAlgorithm:
    """A fresh PPO or SAC (``algo`` overrides ``config.algo``) seeded with ``config.seed``."""
    kind = algo or (config.bc.into if config.algo == "bc" else config.algo)
    arch = list(config.net_arch)
    if kind == "ppo":
        model = PPO(
            "MlpPolicy",
            env,
            learning_rate=config.learning_rate,
            n_steps=config.ppo.n_steps,
            batch_size=config.ppo.batch_size,
            n_epochs=config.ppo.n_epochs,
            gamma=config.gamma,
            gae_lambda=config.ppo.gae_lambda,
            clip_range=config.ppo.clip_range,
            ent_coef=config.ppo.ent_coef,
            seed=config.seed,
            device="cpu",
            verbose=0,
            tensorboard_log=tensorboard,
            policy_kwargs={
                "net_arch": {"pi": arch, "vf": arch},
                "log_std_init": config.ppo.log_std_init,
            },
        )
        lean_ppo(model)  # the same values with less work (agents.rl.lean_ppo)
        return model
    if kind == "sac":
        return SAC(
            "MlpPolicy",
            env,
            learning_rate=config.learning_rate,
            buffer_size=config.sac.buffer_size,
            learning_starts=config.sac.learning_starts,
            batch_size=config.sac.batch_size,
            gamma=config.gamma,
            train_freq=config.sac.train_freq,
            gradient_steps=config.sac.gradient_steps,
            seed=config.seed,
            device="cpu",
            verbose=0,
            tensorboard_log=tensorboard,
            policy_kwargs={"net_arch": {"pi": arch, "qf": arch}},
        )
    raise ValueError(f"unknown algorithm {kind!r}; valid: 'ppo', 'sac'")


def full_env_config(env: MultiCarVecEnv) -> dict[str, Any]:
    """Every ``EnvConfig`` key of the training env (what ``SB3Policy`` checks an env against)."""
    return env.config.to_dict()


def run_summary(
    config: TrainConfig,
    model: BaseAlgorithm,
    env: MultiCarVecEnv,
    monitor: Path | None,
    wall: float,
) -> dict[str, Any]:
    """The config JSON content: config, spaces, versions and the measured figures."""
    stats = monitor_stats(monitor) if monitor is not None else {}
    return {
        "sb3_algo": type(model).__name__,
        "train_config": config.to_dict(),
        "env_config": full_env_config(env),
        "scenario": "procedural",
        "observation_shape": list(env.observation_space.shape or ()),
        "action_shape": list(env.action_space.shape or ()),
        "action_type": "normalized",
        "timesteps": int(model.num_timesteps),
        "wall_seconds": round(wall, 2),
        "samples_per_second": round(model.num_timesteps / wall, 1) if wall > 0 else None,
        "final": stats,
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "torch_threads": torch.get_num_threads(),
            "python": platform.python_version(),
        },
        "versions": {
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "numpy": np.__version__,
        },
    }
