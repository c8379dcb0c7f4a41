"""Train BenchMARL's MAPPO, IPPO, MASAC (or another of its algorithms) on a dsbp scenario.

    dsbp marl benchmarl --algo mappo --scenario intersection --frames 1000000

It builds ``Experiment(task=dsbp_task(scenario, **env), algorithm_config=<algo>.get_from_yaml(),
model_config=MlpConfig, critic_model_config=MlpConfig, config=ExperimentConfig)`` with
BenchMARL's default YAML settings, except those given in ``RunSettings``, and runs it on the
CPU. Results (CSV scalars, the JSON of BenchMARL's reports, checkpoints) go under
``RunSettings.out``. ``RunSettings.experiment`` sets further ``ExperimentConfig`` fields
(``--set lr=0.0003`` on the command line), ``RunSettings.env`` EnvConfig keys (``--env
max_steps=300``). The command line is ``dsbp marl benchmarl`` (``agents.cli.marl``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from agents.marl.extras import require

ALGORITHMS = ("mappo", "ippo", "masac", "isac", "maddpg", "iddpg")


@dataclass(frozen=True)
class RunSettings:
    """What ``run`` trains: algorithm, scenario, frames, seed, output folder and overrides."""

    algo: str = "mappo"
    scenario: Any = "intersection"
    frames: int = 1_000_000  # env frames (steps of one env) to train for
    frames_per_batch: int | None = None  # collected per iteration (default: BenchMARL's)
    seed: int = 0
    out: str = "results/benchmarl"
    env: tuple[tuple[str, Any], ...] = ()  # EnvConfig keys
    experiment: tuple[tuple[str, Any], ...] = ()  # ExperimentConfig fields

    def __post_init__(self) -> None:
        if self.algo not in ALGORITHMS:
            raise ValueError(
                f"unknown algorithm {self.algo!r}; choose one of {', '.join(ALGORITHMS)}"
            )
        for name in ("frames", "frames_per_batch"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, int) or value < 1):
                raise ValueError(f"{name} must be an int >= 1, got {value!r}")


def _algorithm_config(algo: str) -> Any:
    algorithms = require("benchmarl.algorithms", "marl")
    name = {
        "mappo": "MappoConfig",
        "ippo": "IppoConfig",
        "masac": "MasacConfig",
        "isac": "IsacConfig",
        "maddpg": "MaddpgConfig",
        "iddpg": "IddpgConfig",
    }[algo]
    return getattr(algorithms, name).get_from_yaml()


def experiment_config(settings: RunSettings) -> Any:
    """BenchMARL's default ``ExperimentConfig`` with the settings' frames, folder and fields."""
    experiment = require("benchmarl.experiment", "marl")
    config = experiment.ExperimentConfig.get_from_yaml()
    known = {f.name for f in fields(config)}
    config.max_n_frames = settings.frames
    if settings.frames_per_batch is not None:
        config.on_policy_collected_frames_per_batch = settings.frames_per_batch
        config.off_policy_collected_frames_per_batch = settings.frames_per_batch
    config.loggers = ["csv"]
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    for key, value in settings.experiment:
        if key not in known:
            raise ValueError(
                f"{key}: not an ExperimentConfig field; fields: {', '.join(sorted(known))}"
            )
        setattr(config, key, value)
    out = Path(settings.out)
    out.mkdir(parents=True, exist_ok=True)
    config.save_folder = str(out)
    return config


def build_experiment(settings: RunSettings) -> Any:
    """The BenchMARL ``Experiment`` of ``settings`` (not yet run)."""
    from agents.marl.benchmarl_task import dsbp_task

    experiment = require("benchmarl.experiment", "marl")
    mlp = require("benchmarl.models.mlp", "marl")
    task = dsbp_task(settings.scenario, **dict(settings.env))
    return experiment.Experiment(
        task=task,
        algorithm_config=_algorithm_config(settings.algo),
        model_config=mlp.MlpConfig.get_from_yaml(),
        critic_model_config=mlp.MlpConfig.get_from_yaml(),
        seed=settings.seed,
        config=experiment_config(settings),
    )


def run(settings: RunSettings) -> Any:
    """Build and run the experiment; returns it (``folder_name``, ``total_frames``, ...)."""
    exp = build_experiment(settings)
    exp.run()
    return exp


if __name__ == "__main__":  # the command line moved to the dsbp CLI
    raise SystemExit("python -m agents.marl.benchmarl_run moved: use `dsbp marl benchmarl`")
