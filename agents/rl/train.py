"""Train PPO or SAC (one policy shared by all cars) on procedurally generated scenarios.

``train(config, out)`` writes, beside each other:

* ``NAME.zip``: the SB3 model (loadable with ``PPO.load`` / ``SAC.load`` or
  ``agents.policies.SB3Policy``);
* ``NAME.json``: the ``TrainConfig``, the env config, spaces, versions and the measured
  figures (wall time, samples/s, final mean return and success rate);
* ``NAME.monitor.csv``: one row per car episode (SB3 monitor format);
* ``NAME_checkpoints/NAME_<steps>.zip`` every ``checkpoint_every`` samples (with its JSON:
  the config, the samples and the training seconds so far; ``resume=True`` continues from the
  newest one, ``agents.rl.resume``);
* ``NAME.curve.csv``: the monitor in bins of one PPO rollout (10,000 samples for SAC): goal
  rate, collision rate and return of the car episodes that ended in each (``dsbp marl curves``
  reads it; a fraction of the monitor's size);
* ``NAME.png``: the learning curve (``agents.figures.learning_curves``).
"""

from __future__ import annotations

import importlib.util
import os
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gymnasium.error import DependencyNotInstalled
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from agents.figures.learning_curves import plot_learning_curves
from agents.rl.artifacts import config_path, model_stem, save_model_atomic, write_json_atomic
from agents.rl.bc import train_bc
from agents.rl.builders import (
    SB3_CLASSES,
    TrainResult,
    build_model,
    full_env_config,
    make_training_env,
    run_summary,
)
from agents.rl.config import TrainConfig
from agents.rl.monitor import (  # noqa: F401 (monitor_stats, read_monitor: public here too)
    monitor_stats,
    read_monitor,
    write_monitor_curve,
)
from agents.rl.resume import Checkpoint, MonitorMerge, checkpoint_folder, checkpoints, resume_seed
from agents.rl.vec_env import MultiCarVecEnv
from dsbp_env.errors import ConfigError


class AtomicCheckpoint(BaseCallback):
    """Every ``every`` samples, save ``folder/NAME_<steps>.zip`` and its config JSON (atomic).

    ``meta`` goes into each checkpoint's JSON (algorithm, configs, spaces), so that a
    checkpoint loads like a final model (``make_policy("sb3=...")``), with the samples and the
    training seconds so far (``seconds_before``: those of the parts before a resume).
    ``on_save`` runs after each checkpoint (a resumed run merges its monitor there).
    """

    def __init__(
        self,
        every: int,
        folder: Path,
        name: str,
        meta: dict[str, Any],
        *,
        start: int = 0,
        seconds_before: float = 0.0,
        on_save: Callable[[], Any] | None = None,
    ) -> None:
        super().__init__()
        self.every = every
        self.folder = folder
        self.name = name
        self.meta = meta
        self._next = (start // every + 1) * every if every > 0 else 0
        self.seconds_before = seconds_before
        self.on_save = on_save
        self._t0 = time.perf_counter()

    def _on_step(self) -> bool:
        if self.every > 0 and self.num_timesteps >= self._next:
            stem = self.folder / f"{self.name}_{self.num_timesteps}"
            save_model_atomic(self.model, stem)
            seconds = self.seconds_before + time.perf_counter() - self._t0
            write_json_atomic(
                {
                    **self.meta,
                    "timesteps": int(self.num_timesteps),
                    "wall_seconds": round(seconds, 2),
                    "checkpoint": True,
                },
                config_path(stem),
            )
            if self.on_save is not None:
                self.on_save()
            self._next = (self.num_timesteps // self.every + 1) * self.every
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
    config: TrainConfig,
    model: BaseAlgorithm,
    env: Any,
    stem: Path,
    resumed: tuple[Checkpoint, MonitorMerge] | None = None,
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
    folder = checkpoint_folder(stem)
    if resumed is None:
        return [AtomicCheckpoint(config.checkpoint_every, folder, stem.name, meta)]
    ckpt, merge = resumed
    return [
        AtomicCheckpoint(
            config.checkpoint_every,
            folder,
            stem.name,
            meta,
            start=ckpt.timesteps,
            seconds_before=merge.seconds,
            on_save=merge.write,
        )
    ]


def _load_checkpoint(
    config: TrainConfig, stem: Path, monitor: Path
) -> tuple[BaseAlgorithm, MultiCarVecEnv, Checkpoint, MonitorMerge]:
    """The model, env and monitor merge of a resumed run (``agents.rl.resume``)."""
    found = checkpoints(stem, config.to_dict())
    cls = SB3_CLASSES["PPO" if config.algo == "ppo" else "SAC"]
    for ckpt in found:
        merge = MonitorMerge(monitor, ckpt)
        env = make_training_env(config, monitor_path=merge.part)
        try:
            model = cls.load(ckpt.path, env=env, device="cpu")
        except Exception as exc:  # a damaged zip: try the next older one
            env.close()
            warnings.warn(f"--resume: skipping {ckpt.path} ({exc})", stacklevel=2)
            continue
        model.num_timesteps = ckpt.timesteps
        model.set_random_seed(resume_seed(config.seed, ckpt.timesteps))
        return model, env, ckpt, merge
    raise ConfigError(f"--resume: no checkpoint of {stem.name} loads; start without --resume")


def _learn(
    config: TrainConfig,
    model: BaseAlgorithm,
    env: MultiCarVecEnv,
    stem: Path,
    resumed: tuple[Checkpoint, MonitorMerge] | None,
    progress_bar: bool,
) -> tuple[Path, dict[str, Any]]:
    """Learn up to ``config.timesteps`` samples, save the model; (its path, the run summary)."""
    callbacks = _checkpoint_callbacks(config, model, env, stem, resumed)
    done = resumed[0].timesteps if resumed else 0
    start = time.perf_counter()
    if done < config.timesteps:
        model.learn(
            total_timesteps=config.timesteps - done,
            callback=callbacks,
            progress_bar=progress_bar,
            tb_log_name=stem.name,
            reset_num_timesteps=resumed is None,
        )
    wall = time.perf_counter() - start + (resumed[1].seconds if resumed else 0.0)
    model_path = save_model_atomic(model, stem)
    if resumed is not None:
        resumed[1].finish()  # the part's rows are flushed as they are written
    monitor = stem.with_name(stem.name + ".monitor.csv")
    return model_path, run_summary(config, model, env, monitor, wall)


def train(
    config: TrainConfig,
    out: str | os.PathLike[str],
    *,
    progress_bar: bool = True,
    tensorboard: str | None = None,
    write_figure: bool = True,
    resume: bool = False,
) -> TrainResult:
    """Run the PPO or SAC training of ``config`` and write the model files next to ``out`` (see
    module); behaviour cloning is :func:`agents.rl.bc.train_bc`.

    ``tensorboard``: a folder for TensorBoard logs (needs the tensorboard package).
    ``resume``: continue from the newest checkpoint of this config (``agents.rl.resume``).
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
    resumed: tuple[Checkpoint, MonitorMerge] | None = None
    model: BaseAlgorithm | None = None
    if resume:
        model, env, ckpt, merge = _load_checkpoint(config, stem, monitor)
        model.tensorboard_log = tensorboard
        resumed = (ckpt, merge)
    else:
        env = make_training_env(config, monitor_path=monitor)
    try:
        if model is None:
            model = build_model(config, env, tensorboard)
            if config.init_bc is not None:
                init_from_bc(model, config.init_bc)
        model_path, summary = _learn(config, model, env, stem, resumed, progress_bar)
    finally:
        env.close()
    cfg_path = write_json_atomic(summary, config_path(stem))
    every = config.ppo.n_steps * config.n_envs * config.n_cars if config.algo == "ppo" else 10_000
    write_monitor_curve(monitor, stem.with_name(stem.name + ".curve.csv"), every)
    figure = None
    if write_figure:
        figure = plot_learning_curves({stem.name: monitor}, stem.with_suffix(".png"))
    return TrainResult(model_path, cfg_path, monitor, figure, summary)
