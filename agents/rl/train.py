"""Train PPO or SAC (one policy shared by all cars) on procedurally generated scenarios.

``train(config, out)`` writes, beside each other:

* ``NAME.zip``: the SB3 model (loadable with ``PPO.load`` / ``SAC.load`` or
  ``agents.policies.SB3Policy``);
* ``NAME.json``: the ``TrainConfig``, the env config, spaces, versions and the measured
  figures (wall time, samples/s, final mean return and success rate);
* ``NAME.monitor.csv``: one row per car episode (SB3 monitor format);
* ``NAME_checkpoints/NAME_<steps>.zip`` every ``checkpoint_every`` samples;
* ``NAME.png``: the learning curve (``agents.figures.learning_curves``).
"""

from __future__ import annotations

import importlib.util
import os
import time
import warnings
from pathlib import Path
from typing import Any

from gymnasium.error import DependencyNotInstalled
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from agents.figures.learning_curves import plot_learning_curves
from agents.rl.artifacts import config_path, model_stem, save_model_atomic, write_json_atomic
from agents.rl.bc import train_bc
from agents.rl.builders import (  # noqa: F401 (SB3_CLASSES, make_training_env: public here too)
    SB3_CLASSES,
    TrainResult,
    build_model,
    full_env_config,
    make_training_env,
    run_summary,
)
from agents.rl.config import TrainConfig
from agents.rl.monitor import monitor_stats, read_monitor  # noqa: F401 (public here too)
from dsbp_env.errors import ConfigError


class AtomicCheckpoint(BaseCallback):
    """Every ``every`` samples, save ``folder/NAME_<steps>.zip`` and its config JSON (atomic).

    ``meta`` goes into each checkpoint's JSON (algorithm, configs, spaces), so that a
    checkpoint loads like a final model (``make_policy("sb3=...")``).
    """

    def __init__(self, every: int, folder: Path, name: str, meta: dict[str, Any]) -> None:
        super().__init__()
        self.every = every
        self.folder = folder
        self.name = name
        self.meta = meta
        self._next = every

    def _on_step(self) -> bool:
        if self.every > 0 and self.num_timesteps >= self._next:
            stem = self.folder / f"{self.name}_{self.num_timesteps}"
            save_model_atomic(self.model, stem)
            write_json_atomic(
                {**self.meta, "timesteps": int(self.num_timesteps), "checkpoint": True},
                config_path(stem),
            )
            self._next += self.every
        return True


def init_from_bc(model: BaseAlgorithm, bc_path: str | os.PathLike[str]) -> None:
    """Copy the policy weights of a BC model zip into ``model`` (same algorithm and net_arch)."""
    path = Path(bc_path)
    if not path.is_file():
        raise FileNotFoundError(f"TrainConfig.init_bc: no BC model file at {path}")
    cls = type(model)
    try:
        bc = cls.load(path, device="cpu")
    except Exception as exc:  # SB3 raises various errors for a zip of another algorithm
        raise ConfigError(
            f"TrainConfig.init_bc: {path} is not a {cls.__name__} model ({exc})"
        ) from exc
    try:
        model.policy.load_state_dict(bc.policy.state_dict())
    except RuntimeError as exc:
        raise ConfigError(
            f"TrainConfig.init_bc: the network of {path} does not match this run's net_arch "
            f"({exc.args[0].splitlines()[0]}); train with the BC model's net_arch"
        ) from exc


def _checkpoint_callbacks(
    config: TrainConfig, model: BaseAlgorithm, env: Any, stem: Path
) -> list[BaseCallback]:
    """The ``AtomicCheckpoint`` of a run (none with ``checkpoint_every`` 0)."""
    if config.checkpoint_every <= 0:
        return []
    meta = {
        "sb3_algo": type(model).__name__,
        "train_config": config.to_dict(),
        "env_config": full_env_config(env),
        "scenario": "procedural",
        "observation_shape": list(env.observation_space.shape or ()),
        "action_shape": list(env.action_space.shape or ()),
    }
    folder = stem.with_name(stem.name + "_checkpoints")
    return [AtomicCheckpoint(config.checkpoint_every, folder, stem.name, meta)]


def train(
    config: TrainConfig,
    out: str | os.PathLike[str],
    *,
    progress_bar: bool = True,
    tensorboard: str | None = None,
    write_figure: bool = True,
) -> TrainResult:
    """Run the PPO or SAC training of ``config`` and write the model files next to ``out`` (see
    module); behaviour cloning is :func:`agents.rl.bc.train_bc`.

    ``tensorboard``: a folder for TensorBoard logs (needs the tensorboard package).
    """
    if config.algo == "bc":
        warnings.warn(
            "train() with algo 'bc' is deprecated; call agents.rl.bc.train_bc",
            DeprecationWarning,
            stacklevel=2,
        )
        return train_bc(config, out, progress_bar=progress_bar, write_figure=write_figure)
    if tensorboard is not None and importlib.util.find_spec("tensorboard") is None:
        raise DependencyNotInstalled(
            "TensorBoard logs need the tensorboard package: install "
            "the rl extra (pip install 'dsbp[rl]')"
        )
    stem = model_stem(out)
    stem.parent.mkdir(parents=True, exist_ok=True)
    monitor = stem.with_name(stem.name + ".monitor.csv")
    env = make_training_env(config, monitor_path=monitor)
    try:
        model = build_model(config, env, tensorboard)
        if config.init_bc is not None:
            init_from_bc(model, config.init_bc)
        callbacks = _checkpoint_callbacks(config, model, env, stem)
        start = time.perf_counter()
        model.learn(
            total_timesteps=config.timesteps,
            callback=callbacks,
            progress_bar=progress_bar,
            tb_log_name=stem.name,
        )
        wall = time.perf_counter() - start
        model_path = save_model_atomic(model, stem)
        summary = run_summary(config, model, env, monitor, wall)
    finally:
        env.close()
    cfg_path = write_json_atomic(summary, config_path(stem))
    figure = None
    if write_figure:
        figure = plot_learning_curves({stem.name: monitor}, stem.with_suffix(".png"))
    return TrainResult(model_path, cfg_path, monitor, figure, summary)
