"""``dsbp train`` (PPO / SAC / behaviour cloning on procedural scenarios) and ``dsbp export-npz``
(a model's actor as plain arrays); both need the extra ``rl`` (torch and stable-baselines3,
imported when the command runs). The command chooses between ``agents.rl.train`` (PPO, SAC)
and ``agents.rl.bc`` (behaviour cloning)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from agents.cli.types import MAX_SEED, float_in, int_in
from agents.rl.config import ALGOS, BC_TARGETS, DEFAULT_TRAIN_ENV, TEACHERS, TrainConfig
from dsbp_env._util.extras import require
from dsbp_env.errors import short

# Flat TrainConfig keys (TrainConfig.from_dict puts "teacher", "bc_into", ... into their
# sub-configs).
_OVERRIDE_KEYS: tuple[str, ...] = (
    "algo",
    "timesteps",
    "seed",
    "n_cars",
    "n_obstacles",
    "n_envs",
    "teacher",
    "bc_into",
    "demo_episodes",
    "bc_epochs",
    "learning_rate",
    "checkpoint_every",
    "init_bc",
    "dagger_rounds",
    "dagger_episodes",
)


def parse_net_arch(text: str) -> list[int]:
    """``"128,128"`` to ``[128, 128]``; anything else raises a ValueError naming --net-arch."""
    try:
        arch = [int(h) for h in text.split(",")]
    except ValueError:
        arch = []
    if not arch or any(h < 1 or h > 65536 for h in arch):
        raise ValueError(
            f"--net-arch must be comma-separated layer widths in [1, 65536], "
            f"e.g. 128,128; got {short(text)}"
        )
    return arch


def parse_json_object(text: str, what: str) -> dict[str, Any]:
    """A JSON object from ``text``; bad JSON or another type raises a ValueError naming ``what``."""
    try:
        value = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"{what}: not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise ValueError(f"{what}: must be a JSON object of keys, got a {type(value).__name__}")
    return value


def read_config_file(path: str) -> dict[str, Any]:
    """The TrainConfig keys in ``--config FILE`` (a model's config JSON gives its train_config)."""
    file = Path(path)
    if not file.is_file():
        kind = (
            "a directory"
            if file.is_dir()
            else "missing"
            if not file.exists()
            else ("not a regular file")
        )
        raise ValueError(f"--config {path!r}: {kind}; give a JSON file")
    values = parse_json_object(file.read_text(encoding="utf-8"), f"--config {path!r}")
    values = values.get("train_config", values)  # accept a model's config JSON too
    if not isinstance(values, dict):
        raise ValueError(f"--config {path!r}: train_config must be a JSON object")
    return values


def train_values(args: argparse.Namespace) -> dict[str, Any]:
    """The TrainConfig keys of the command line (on top of ``--config``)."""
    values = read_config_file(args.config) if args.config is not None else {}
    values.update({k: getattr(args, k) for k in _OVERRIDE_KEYS if getattr(args, k) is not None})
    if args.net_arch is not None:
        values["net_arch"] = parse_net_arch(args.net_arch)
    if args.env is not None:
        values["env"] = {
            **values.get("env", DEFAULT_TRAIN_ENV),
            **parse_json_object(args.env, "--env"),
        }
    if values.get("algo") == "bc" and args.timesteps is not None:
        raise ValueError("--timesteps has no meaning for --algo bc (use --demo-episodes)")
    if values.get("init_bc") and values.get("algo") == "bc":
        raise ValueError("--init-bc initialises PPO/SAC from a BC model; use it with --algo ppo")
    return values


def _print_result(result: Any) -> None:
    s = result.summary
    print(f"model:   {result.model_path}")
    print(f"config:  {result.config_path}")
    if result.monitor_path is not None:
        print(f"monitor: {result.monitor_path}")
    if result.figure_path is not None:
        print(f"figure:  {result.figure_path}")
    if "bc" in s:
        bc = s["bc"]
        print(
            f"bc: {bc['demo_samples']} samples from {bc['demo_episodes']} {bc['teacher']} "
            f"episodes; held-out {bc['loss']} {bc['heldout_loss_before']} -> "
            f"{bc['heldout_loss_after']}; action correlation {bc['heldout_action_correlation']}"
        )
    else:
        f = s["final"]
        print(
            f"{s['timesteps']} samples in {s['wall_seconds']} s ({s['samples_per_second']} "
            f"samples/s); last {f.get('window', 0)} car episodes: mean return "
            f"{f.get('mean_return')}, success {f.get('success_rate')}"
        )


def _run_train(args: argparse.Namespace) -> int:
    config = TrainConfig.from_dict(train_values(args))
    torch = require("torch", "rl", what="dsbp train")
    torch.set_num_threads(args.threads)
    if config.algo == "bc" and args.resume:
        raise ValueError("--resume continues a PPO or SAC run; --algo bc has no checkpoints")
    if config.algo == "bc":
        bc = require("agents.rl.bc", "rl", what="dsbp train")
        result = bc.train_bc(config, args.out, progress_bar=not args.no_progress)
    else:
        rl_train = require("agents.rl.train", "rl", what="dsbp train")
        result = rl_train.train(
            config,
            args.out,
            progress_bar=not args.no_progress,
            tensorboard=args.tensorboard,
            resume=args.resume,
        )
    _print_result(result)
    return 0


def _run_export_npz(args: argparse.Namespace) -> int:
    require("torch", "rl", what="dsbp export-npz").set_num_threads(1)
    export_npz = require("agents.rl.export_npz", "rl", what="dsbp export-npz").export_npz
    if args.out is not None and len(args.models) != 1:
        raise ValueError("--out names one file: give one MODEL.zip with it")
    for model in args.models:
        print(f"{model} -> {export_npz(model, args.out)}")
    return 0


def _add_export_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export-npz",
        help="export SB3 models' actors to .npz (driven without torch; extra rl)",
        description="Write the deterministic actor of each SB3 model zip (weights, activation, "
        "output squashing, shapes and the env settings of its config JSON) to "
        "NAME.npz beside it; NumpyActorPolicy drives it without torch. The files "
        "are byte-for-byte reproducible.",
    )
    p.add_argument("models", nargs="+", metavar="MODEL.zip", help="SB3 model zip(s)")
    p.add_argument(
        "--out", default=None, help="output .npz (one model only; default: beside the zip)"
    )
    p.set_defaults(func=_run_export_npz)


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    """What is trained, for how long, and where it goes."""
    p.add_argument(
        "--algo",
        choices=ALGOS,
        default=None,
        help="ppo (default), sac, or bc (behaviour cloning from --teacher)",
    )
    p.add_argument(
        "--timesteps",
        type=int_in(1, 10**10),
        default=None,
        help="training samples, one per car per step (default 200000)",
    )
    p.add_argument("--out", required=True, help="model path without .zip, e.g. models/ppo")
    p.add_argument(
        "--seed", type=int_in(0, MAX_SEED), default=None, help="seed of torch and the envs (0)"
    )
    p.add_argument(
        "--config",
        default=None,
        help="JSON file of TrainConfig keys (or a model's config JSON) to start from",
    )
    p.add_argument("--threads", type=int_in(1, 256), default=1, help="torch threads (default 1)")
    p.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bar")


def _add_env_arguments(p: argparse.ArgumentParser) -> None:
    """The training scenarios and env copies."""
    g = p.add_argument_group("training envs")
    g.add_argument(
        "--n-cars",
        dest="n_cars",
        type=int_in(1, 64),
        default=None,
        help="cars per procedural scenario (2)",
    )
    g.add_argument(
        "--n-obstacles",
        dest="n_obstacles",
        type=int_in(0, 1000),
        default=None,
        help="obstacles per procedural scenario (10)",
    )
    g.add_argument(
        "--n-envs",
        dest="n_envs",
        type=int_in(1, 256),
        default=None,
        help="env copies stepped together (4)",
    )
    g.add_argument(
        "--env", default=None, help="JSON of EnvConfig overrides, e.g. '{\"max_steps\": 400}'"
    )


def _add_learner_arguments(p: argparse.ArgumentParser) -> None:
    """The network, optimiser, checkpoints and logs of PPO / SAC."""
    g = p.add_argument_group("PPO / SAC")
    g.add_argument(
        "--net-arch", dest="net_arch", default=None, help="hidden layers, e.g. 128,128 (default)"
    )
    g.add_argument(
        "--learning-rate",
        dest="learning_rate",
        type=float_in(0.0, 1.0, low_open=True),
        default=None,
    )
    g.add_argument(
        "--checkpoint-every",
        dest="checkpoint_every",
        type=int_in(0, 10**10),
        default=None,
        help="samples between checkpoints (50000; 0: none)",
    )
    g.add_argument(
        "--resume",
        action="store_true",
        help="continue a cut run from the newest checkpoint of OUT_checkpoints/ (same config "
        "and seed; at most --checkpoint-every samples are repeated)",
    )
    g.add_argument("--tensorboard", default=None, help="TensorBoard log folder (optional)")
    g.add_argument(
        "--init-bc",
        dest="init_bc",
        default=None,
        help="initialise the PPO policy from this BC model zip",
    )


def _add_imitation_arguments(p: argparse.ArgumentParser) -> None:
    """Behaviour cloning and DAgger."""
    g = p.add_argument_group("behaviour cloning (--algo bc)")
    g.add_argument(
        "--teacher",
        choices=TEACHERS,
        default=None,
        help="teacher of --algo bc (dsbp: the DSBP expert)",
    )
    g.add_argument(
        "--bc-into",
        dest="bc_into",
        choices=BC_TARGETS,
        default=None,
        help="network fitted by BC: PPO's actor-critic (default) or SAC's actor",
    )
    g.add_argument(
        "--demo-episodes",
        dest="demo_episodes",
        type=int_in(1, 10**6),
        default=None,
        help="teacher episodes for BC (50)",
    )
    g.add_argument("--bc-epochs", dest="bc_epochs", type=int_in(1, 10**5), default=None)
    g.add_argument(
        "--dagger-rounds",
        dest="dagger_rounds",
        type=int_in(0, 100),
        default=None,
        help="DAgger rounds after BC: the clone drives, the teacher labels (0)",
    )
    g.add_argument(
        "--dagger-episodes",
        dest="dagger_episodes",
        type=int_in(1, 10**6),
        default=None,
        help="episodes per DAgger round (50)",
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp train`` and ``dsbp export-npz``."""
    _add_export_parser(sub)
    p = sub.add_parser(
        "train",
        help="train a PPO/SAC/BC baseline on procedural scenarios (extra rl)",
        description="Train one policy shared by all cars on procedurally generated scenarios "
        "(new scenario per episode, normalized actions, black-death padding). "
        "Writes OUT.zip, OUT.json (config + figures), OUT.monitor.csv, OUT.png and "
        "OUT_checkpoints/.",
    )
    for add in (
        _add_run_arguments,
        _add_env_arguments,
        _add_learner_arguments,
        _add_imitation_arguments,
    ):
        add(p)
    p.set_defaults(func=_run_train)
