"""``dsbp marl ...``: multi-agent RL through the client libraries (each its own extra).

- ``dsbp marl train --config FILE --out DIR [--resume | --export PATH.npz]``: MAPPO / IPPO on
  the vector env from a config file (``agents.marl.train_vector``, extra ``marl``)
- ``dsbp marl benchmarl --algo ALGO --scenario S``: BenchMARL's algorithms on the PettingZoo
  task (``agents.marl.benchmarl_run``, extra ``marl``)
- ``dsbp marl rllib --scenario S --iterations N``: shared-policy PPO on RLlib
  (``agents.marl.rllib_ppo``, extra ``rllib``)
- ``dsbp marl curves LABEL=curve.csv ... --out PNG``: the learning-curve figure of every
  algorithm (``agents.figures.marl_curves``; no extra)
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from agents.cli.types import int_in, seed_arg
from agents.figures.marl_curves import plot_marl_curves
from agents.marl import benchmarl_run, train_vector
from dsbp_env._util.extras import require

_SCENARIO_HELP = "built-in name, 'procedural', 'procedural:V:O:SEED' or a JSON file"


def key_value_pairs(items: Sequence[str], flag: str) -> tuple[tuple[str, Any], ...]:
    """``("KEY=VALUE", ...)`` as ``((key, value), ...)``; a value is JSON if it parses (else
    the text); an item without ``=`` raises a ValueError naming ``flag``."""
    out = []
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"{flag} {item!r}: use KEY=VALUE")
        try:
            value = json.loads(text)
        except (json.JSONDecodeError, RecursionError):
            value = text
        out.append((key.strip(), value))
    return tuple(out)


# ---------------------------------------------------------------- dsbp marl train


def _run_train(args: argparse.Namespace) -> int:
    cfg = train_vector.VectorRunConfig.from_file(args.config)
    if args.frames is not None:
        cfg = replace(cfg, frames=args.frames)
    require("benchmarl", "marl", what="dsbp marl train")
    require("torch", "marl", what="dsbp marl train").set_num_threads(args.threads)
    if args.export is not None:
        print("wrote", train_vector.export(Path(args.out), Path(args.export)))
        return 0
    try:
        exp = train_vector.train(cfg, Path(args.out), args.seed, resume=args.resume)
    except train_vector.RunFolderError as exc:
        raise ValueError(f"{exc} (--resume continues a run; --out names another folder)") from exc
    print(
        f"trained {exp.total_frames} frames ({exp.total_frames * cfg.n_cars} samples) in "
        f"{exp.total_time:.0f} s; results in {exp.folder_name}"
    )
    return 0


def _add_train(cmds: argparse._SubParsersAction) -> None:
    p = cmds.add_parser(
        "train",
        help="MAPPO / IPPO on the vector env from a config file (extra marl)",
        description="Train BenchMARL's MAPPO or IPPO on the vector env from a JSON config "
        "(VectorRunConfig keys), checkpointing as it goes; --resume continues a cut run, "
        "--export writes the newest checkpoint's actor as a torch-free .npz model.",
    )
    p.add_argument("--config", required=True, help="JSON file of VectorRunConfig keys")
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument("--seed", type=seed_arg, default=0, help="training seed (default 0)")
    p.add_argument(
        "--frames", type=int_in(1, 10**12), default=None, help="override the config's frames"
    )
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint")
    p.add_argument(
        "--export",
        default=None,
        metavar="PATH.npz",
        help="only export the newest checkpoint's actor to PATH.npz",
    )
    p.add_argument("--threads", type=int_in(1, 256), default=1, help="torch threads (default 1)")
    p.set_defaults(func=_run_train)


# ---------------------------------------------------------------- dsbp marl benchmarl


def _run_benchmarl(args: argparse.Namespace) -> int:
    settings = benchmarl_run.RunSettings(
        algo=args.algo,
        scenario=args.scenario,
        frames=args.frames,
        frames_per_batch=args.frames_per_batch,
        seed=args.seed,
        out=args.out,
        env=key_value_pairs(args.env, "--env"),
        experiment=key_value_pairs(args.set, "--set"),
    )
    require("benchmarl", "marl", what="dsbp marl benchmarl")
    exp = benchmarl_run.build_experiment(settings)
    exp.run()
    print(
        f"trained {exp.total_frames} frames in {exp.n_iters_performed} iterations; "
        f"results in {exp.folder_name}"
    )
    return 0


def _add_benchmarl(cmds: argparse._SubParsersAction) -> None:
    p = cmds.add_parser(
        "benchmarl",
        help="BenchMARL's MAPPO, IPPO, MASAC, ... on a scenario (extra marl)",
        description="Train one of BenchMARL's algorithms on the PettingZoo task of a dsbp "
        "scenario with BenchMARL's default YAML settings (except those given here), on the "
        "CPU; CSV scalars, reports and checkpoints go under --out.",
    )
    p.add_argument("--algo", choices=benchmarl_run.ALGORITHMS, default="mappo")
    p.add_argument("--scenario", default="intersection", help=_SCENARIO_HELP)
    p.add_argument(
        "--frames", type=int_in(1, 10**12), default=1_000_000, help="env frames to train for"
    )
    p.add_argument(
        "--frames-per-batch",
        type=int_in(1, 10**9),
        default=None,
        help="frames collected per iteration (default: BenchMARL's)",
    )
    p.add_argument("--seed", type=seed_arg, default=0)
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
    p.set_defaults(func=_run_benchmarl)


# ---------------------------------------------------------------- dsbp marl rllib


def _run_rllib(args: argparse.Namespace) -> int:
    require("ray", "rllib", what="dsbp marl rllib")
    rllib_ppo = require("agents.marl.rllib_ppo", "rllib", what="dsbp marl rllib")
    env: dict[str, Any] = {"scenario": args.scenario}
    if args.max_steps is not None:
        env["max_steps"] = args.max_steps
    rllib_ppo.make_env(env).close()  # a bad scenario or key fails here, with its own message
    config = rllib_ppo.ppo_config(
        env,
        num_env_runners=args.num_env_runners,
        seed=args.seed,
        train_batch_size=args.train_batch,
        minibatch_size=args.minibatch,
        num_epochs=args.epochs,
    )
    rllib_ppo.train_on_ray(
        config,
        args.iterations,
        address=args.address,
        checkpoint_dir=args.checkpoint,
        log=sys.stdout,
    )
    return 0


def _add_rllib(cmds: argparse._SubParsersAction) -> None:
    p = cmds.add_parser(
        "rllib",
        help="shared-policy PPO on RLlib's new API stack (extra rllib)",
        description="Train one PPO policy shared by every car with RLlib (new API stack, "
        "ParallelPettingZooEnv); one line per iteration. --num-env-runners samples on Ray "
        "actors, --address places them on a running Ray cluster.",
    )
    p.add_argument("--scenario", default="intersection", help=_SCENARIO_HELP)
    p.add_argument(
        "--iterations", type=int_in(1, 10**9), default=20, help="PPO iterations (default 20)"
    )
    p.add_argument(
        "--num-env-runners",
        type=int_in(0, 4096),
        default=0,
        help="RLlib env-runner actors (0: sample in this process)",
    )
    p.add_argument(
        "--train-batch", type=int_in(1, 10**9), default=4000, help="env steps per iteration"
    )
    p.add_argument("--minibatch", type=int_in(1, 10**9), default=256)
    p.add_argument("--epochs", type=int_in(1, 10**6), default=5)
    p.add_argument("--seed", type=seed_arg, default=0)
    p.add_argument("--max-steps", type=int_in(1, 10**9), default=None, help="EnvConfig.max_steps")
    p.add_argument(
        "--address",
        default=None,
        help="Ray cluster to join ('auto' or HOST:PORT); default: a local instance",
    )
    p.add_argument("--checkpoint", default=None, help="folder for the final checkpoint")
    p.set_defaults(func=_run_rllib)


# ---------------------------------------------------------------- dsbp marl curves


def _run_curves(args: argparse.Namespace) -> int:
    pairs = {}
    for item in args.series:
        label, sep, path = item.partition("=")
        if not sep or not label:
            raise ValueError(f"{item!r}: use LABEL=PATH")
        pairs[label] = path
    print(plot_marl_curves(pairs, args.out, window=args.window, title=args.title))
    return 0


def _add_curves(cmds: argparse._SubParsersAction) -> None:
    p = cmds.add_parser(
        "curves",
        help="one learning-curve figure of every algorithm (PNG)",
        description="Car goal rate against training samples and wall-clock, one curve per "
        "curve.csv (dsbp marl train) or NAME.monitor.csv (dsbp train).",
    )
    p.add_argument("series", nargs="+", help="LABEL=run/curve.csv or LABEL=NAME.monitor.csv")
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument(
        "--window", type=int_in(1, 10**6), default=5, help="rolling window (iterations, 5)"
    )
    p.add_argument("--title", default="training on 4-car procedural maps")
    p.set_defaults(func=_run_curves)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp marl {train,benchmarl,rllib,curves}``."""
    parser = sub.add_parser(
        "marl",
        help="multi-agent RL: BenchMARL, RLlib, learning curves",
        description="Multi-agent RL through the client libraries, each in its own extra: "
        "train (MAPPO / IPPO on the vector env, extra marl), benchmarl (BenchMARL's "
        "algorithms on the PettingZoo task, extra marl), rllib (shared-policy PPO, extra "
        "rllib), curves (the learning-curve figure; no extra).",
    )
    cmds = parser.add_subparsers(dest="marl_command", metavar="ACTION")
    cmds.required = True
    for add in (_add_train, _add_benchmarl, _add_rllib, _add_curves):
        add(cmds)
