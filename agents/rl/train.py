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

import csv
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from agents.rl.artifacts import config_path, model_stem, save_model_atomic, write_json_atomic
from agents.rl.config import TrainConfig
from agents.rl.vec_env import MultiCarVecEnv
from dsbp_env.machine_info import cpu_model

SB3_CLASSES: dict[str, type[BaseAlgorithm]] = {"PPO": PPO, "SAC": SAC}


@dataclass(frozen=True)
class TrainResult:
    """Where the outputs went and the measured figures of the run."""

    model_path: Path
    config_path: Path
    monitor_path: Path | None  # None for behaviour cloning
    figure_path: Path | None
    summary: dict[str, Any]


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
            write_json_atomic({**self.meta, "timesteps": int(self.num_timesteps),
                               "checkpoint": True}, config_path(stem))
            self._next += self.every
        return True


def make_training_env(config: TrainConfig, monitor_path: str | os.PathLike[str] | None = None
                      ) -> MultiCarVecEnv:
    """The VecEnv of ``config``: ``n_envs`` procedural env copies with ``n_cars`` cars each."""
    return MultiCarVecEnv(
        "procedural",
        n_envs=config.n_envs,
        env_config=config.env_config,
        reward_scale=config.reward_scale,
        monitor_path=monitor_path,
    )


def build_model(config: TrainConfig, env: MultiCarVecEnv, tensorboard: str | None = None,
                algo: str | None = None) -> BaseAlgorithm:
    """A fresh PPO or SAC (``algo`` overrides ``config.algo``) seeded with ``config.seed``."""
    kind = algo or (config.bc_into if config.algo == "bc" else config.algo)
    arch = list(config.net_arch)
    if kind == "ppo":
        return PPO(
            "MlpPolicy", env, learning_rate=config.learning_rate, n_steps=config.n_steps,
            batch_size=config.batch_size, n_epochs=config.n_epochs, gamma=config.gamma,
            gae_lambda=config.gae_lambda, clip_range=config.clip_range,
            ent_coef=config.ent_coef, seed=config.seed, device="cpu", verbose=0,
            tensorboard_log=tensorboard,
            policy_kwargs={"net_arch": {"pi": arch, "vf": arch},
                           "log_std_init": config.log_std_init},
        )
    if kind == "sac":
        return SAC(
            "MlpPolicy", env, learning_rate=config.learning_rate, buffer_size=config.buffer_size,
            learning_starts=config.learning_starts, batch_size=config.sac_batch_size,
            gamma=config.gamma, train_freq=config.train_freq,
            gradient_steps=config.gradient_steps, seed=config.seed, device="cpu", verbose=0,
            tensorboard_log=tensorboard,
            policy_kwargs={"net_arch": {"pi": arch, "qf": arch}},
        )
    raise ValueError(f"unknown algorithm {kind!r}; valid: 'ppo', 'sac'")


def init_from_bc(model: BaseAlgorithm, bc_path: str | os.PathLike[str]) -> None:
    """Copy the policy weights of a BC model zip into ``model`` (same algorithm and net_arch)."""
    path = Path(bc_path)
    if not path.is_file():
        raise FileNotFoundError(f"--init-bc: no BC model file at {path}")
    cls = type(model)
    try:
        bc = cls.load(path, device="cpu")
    except Exception as exc:  # SB3 raises various errors for a zip of another algorithm
        raise ValueError(f"--init-bc: {path} is not a {cls.__name__} model ({exc})") from exc
    try:
        model.policy.load_state_dict(bc.policy.state_dict())
    except RuntimeError as exc:
        raise ValueError(
            f"--init-bc: the network of {path} does not match this run's net_arch "
            f"({exc.args[0].splitlines()[0]}); train with the same --net-arch"
        ) from exc


def train(config: TrainConfig, out: str | os.PathLike[str], *, progress_bar: bool = True,
          tensorboard: str | None = None, write_figure: bool = True) -> TrainResult:
    """Run the training of ``config`` and write the model files next to ``out`` (see module)."""
    if config.algo == "bc":
        from agents.rl.bc import train_bc

        return train_bc(config, out, progress_bar=progress_bar, write_figure=write_figure)
    if tensorboard is not None:
        import importlib.util

        if importlib.util.find_spec("tensorboard") is None:
            raise ValueError("--tensorboard needs the tensorboard package: pip install tensorboard")
    stem = model_stem(out)
    stem.parent.mkdir(parents=True, exist_ok=True)
    monitor = stem.with_name(stem.name + ".monitor.csv")
    env = make_training_env(config, monitor_path=monitor)
    try:
        model = build_model(config, env, tensorboard)
        if config.init_bc is not None:
            if config.algo != "ppo" and config.algo != "sac":
                raise ValueError("--init-bc needs --algo ppo or sac")
            init_from_bc(model, config.init_bc)
        callbacks = []
        if config.checkpoint_every > 0:
            meta = {"sb3_algo": type(model).__name__, "train_config": config.to_dict(),
                    "env_config": full_env_config(env), "scenario": "procedural",
                    "observation_shape": list(env.observation_space.shape or ()),
                    "action_shape": list(env.action_space.shape or ())}
            callbacks.append(AtomicCheckpoint(config.checkpoint_every,
                                              stem.with_name(stem.name + "_checkpoints"),
                                              stem.name, meta))
        start = time.perf_counter()
        model.learn(total_timesteps=config.timesteps, callback=callbacks,
                    progress_bar=progress_bar, tb_log_name=stem.name)
        wall = time.perf_counter() - start
        model_path = save_model_atomic(model, stem)
        summary = run_summary(config, model, env, monitor, wall)
    finally:
        env.close()
    cfg_path = write_json_atomic(summary, config_path(stem))
    figure = None
    if write_figure:
        from agents.figures.learning_curves import plot_learning_curves

        figure = plot_learning_curves({stem.name: monitor}, stem.with_suffix(".png"))
    return TrainResult(model_path, cfg_path, monitor, figure, summary)


def full_env_config(env: MultiCarVecEnv) -> dict[str, Any]:
    """Every ``EnvConfig`` key of the training env (what ``SB3Policy`` checks an env against)."""
    return env.envs[0].config.to_dict()


def run_summary(config: TrainConfig, model: BaseAlgorithm, env: MultiCarVecEnv,
                monitor: Path | None, wall: float) -> dict[str, Any]:
    """The config JSON content: config, spaces, versions and the measured figures."""
    import stable_baselines3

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
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(), "torch_threads":
                    torch.get_num_threads(), "python": platform.python_version()},
        "versions": {"stable_baselines3": stable_baselines3.__version__,
                     "torch": torch.__version__, "numpy": np.__version__},
    }


def monitor_stats(monitor: Path, last: int = 500) -> dict[str, Any]:
    """Mean return and success rate over the last ``last`` car episodes of a monitor CSV."""
    rows = read_monitor(monitor)
    if not rows:
        return {"episodes": 0}
    tail = rows[-last:]
    return {
        "episodes": len(rows),
        "window": len(tail),
        "mean_return": round(float(np.mean([r["r"] for r in tail])), 3),
        "success_rate": round(float(np.mean([r["success"] for r in tail])), 4),
        "collision_rate": round(float(np.mean([bool(r["collision"]) for r in tail])), 4),
        "mean_length": round(float(np.mean([r["l"] for r in tail])), 1),
    }


def read_monitor(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rows of a monitor CSV written by ``MultiCarVecEnv`` (numbers converted)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no monitor CSV at {p}")
    with p.open(encoding="utf-8") as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    rows = []
    for row in csv.DictReader(lines):
        if row.get("total_steps") in (None, ""):
            continue  # a line cut off by an interrupted run
        rows.append({"r": float(row["r"]), "l": int(row["l"]), "t": float(row["t"]),
                     "success": int(row["success"]), "collision": row["collision"],
                     "total_steps": int(row["total_steps"])})
    return rows
