"""Train BenchMARL's MAPPO, IPPO, MASAC (or another of its algorithms) on a dsbp scenario.

    python -m agents.marl.benchmarl_run --algo mappo --scenario intersection --frames 1000000

It builds ``Experiment(task=dsbp_task(scenario, **env), algorithm_config=<algo>.get_from_yaml(),
model_config=MlpConfig, critic_model_config=MlpConfig, config=ExperimentConfig)`` with
BenchMARL's default YAML settings, except those given here, and runs it on the CPU. Results
(CSV scalars, the JSON of BenchMARL's reports, checkpoints) go under ``--out``. Extra
BenchMARL experiment settings: ``--set KEY=VALUE`` (an ``ExperimentConfig`` field, e.g.
``--set lr=0.0003``); EnvConfig keys: ``--env KEY=VALUE`` (e.g. ``--env max_steps=300``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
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
            raise ValueError(f"unknown --algo {self.algo!r}; choose one of {', '.join(ALGORITHMS)}")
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
                f"--set {key}: not an ExperimentConfig field; fields: {', '.join(sorted(known))}"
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


def _pairs(items: Sequence[str], flag: str) -> tuple[tuple[str, Any], ...]:
    out = []
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"{flag} {item!r}: use KEY=VALUE")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out.append((key.strip(), value))
    return tuple(out)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m agents.marl.benchmarl_run",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--algo", default="mappo", help=f"one of {', '.join(ALGORITHMS)}")
    p.add_argument(
        "--scenario",
        default="intersection",
        help="built-in name, 'procedural', 'procedural:V:O:SEED' or a JSON file",
    )
    p.add_argument("--frames", type=int, default=1_000_000, help="env frames to train for")
    p.add_argument(
        "--frames-per-batch",
        type=int,
        default=None,
        help="frames collected per iteration (default: BenchMARL's)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="results/benchmarl", help="output folder")
    p.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an EnvConfig key, e.g. --env max_steps=300; repeat for several",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an ExperimentConfig field, e.g. --set lr=0.0003; repeat for several",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Command line; bad input exits 2 with one line naming it."""
    from gymnasium.error import DependencyNotInstalled

    args = _parser().parse_args(argv)
    try:
        settings = RunSettings(
            algo=args.algo,
            scenario=args.scenario,
            frames=args.frames,
            frames_per_batch=args.frames_per_batch,
            seed=args.seed,
            out=args.out,
            env=_pairs(args.env, "--env"),
            experiment=_pairs(args.set, "--set"),
        )
        exp = build_experiment(settings)
    except (ValueError, TypeError, FileNotFoundError, DependencyNotInstalled) as exc:
        print(f"benchmarl_run: error: {exc}", file=sys.stderr)
        return 2
    exp.run()
    print(
        f"trained {exp.total_frames} frames in {exp.n_iters_performed} iterations; "
        f"results in {exp.folder_name}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
