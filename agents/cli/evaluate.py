"""``dsbp evaluate``: policies × scenarios → per-episode JSONL, summary CSV/JSON/Markdown, PNGs."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from typing import Any

from agents.cli.exits import EXIT_FAILED, EXIT_INTERRUPTED
from agents.cli.types import int_in, seed_arg
from agents.evaluation.evaluate import evaluate
from agents.evaluation.report import markdown_table
from agents.evaluation.runner import EvaluationError, available_cpus
from dsbp_env._util.extras import require
from dsbp_env.envs.config import EnvConfig

MAX_EPISODES = 10**9
MAX_WORKERS = 4096

EXAMPLE = (
    "dsbp evaluate --scenario narrow_passage --scenario intersection --policy dsbp "
    "--policy ppo --policy naive --policy random --episodes 20 --seed 0 --workers 2 "
    "--out results/eval --video"
)


def _add_what_arguments(p: argparse.ArgumentParser) -> None:
    """What is evaluated: the scenarios and the policies."""
    p.add_argument(
        "--scenario",
        action="append",
        required=True,
        metavar="NAME_OR_FILE",
        help="a built-in name, a scenario JSON file, 'procedural:V:O:SEED' (one "
        "procedural scenario) or 'procedural:N[:cars=C][:obstacles=O][:seed=S]' (N "
        "procedural scenarios, one table row, episode e on scenario e %% N; default "
        "2 cars, 10 obstacles, seeds 0..N-1), or heldout2, heldout4, heldout8 (the 100 "
        "frozen held-out procedural maps with 2, 4 or 8 cars); repeat for several",
    )
    p.add_argument(
        "--policy",
        action="append",
        required=True,
        metavar="SPEC",
        help="dsbp, naive, random, ppo, sac, bc (shipped models), ppo=PATH, sac=PATH, "
        "bc=PATH or sb3=PATH; repeat for several",
    )


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    """How the episodes run: how many, seeded how, on which workers."""
    p.add_argument(
        "--episodes",
        type=int_in(1, MAX_EPISODES),
        default=10,
        help="episodes per scenario (or procedural set) and policy (default 10)",
    )
    p.add_argument("--seed", type=seed_arg, default=0, help="evaluation seed (default 0)")
    p.add_argument(
        "--workers",
        type=int_in(1, MAX_WORKERS),
        default=1,
        help="local worker processes (default 1; at most the number of CPUs); "
        "results do not depend on it",
    )
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="where the episodes run: local processes (default) or Ray tasks on a "
        "Ray cluster (extra ray); results are the same",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="auto|HOST:PORT",
        help="with --backend ray: the cluster to join ('auto': the one this machine "
        "is part of; HOST:PORT: its head node); default: a new Ray instance on this "
        "machine",
    )


def _add_output_arguments(p: argparse.ArgumentParser) -> None:
    """What is written, the env settings, and resuming."""
    p.add_argument("--out", default="results/eval", help="output folder (default results/eval)")
    p.add_argument(
        "--video",
        action="store_true",
        help="write an MP4 of the first episode per scenario and policy",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the summary (rows and settings) as JSON on stdout",
    )
    p.add_argument(
        "--max-steps",
        type=int_in(1, 10**6),
        default=None,
        help="EnvConfig.max_steps of every env (default: the env's 500)",
    )
    p.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an EnvConfig key for every env, e.g. --env start_jitter_xy=1.0 (a "
        "deterministic policy on a fixed scenario repeats one episode unless the "
        "starts are jittered); repeat for several",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the finished episodes of an earlier cut-off run in --out",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG bar charts")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``dsbp evaluate`` to the subcommands."""
    p = sub.add_parser(
        "evaluate",
        help="compare policies (expert, RL models, baselines) on scenarios",
        description="Run --episodes episodes of every --policy on every --scenario and write a "
        "table per scenario and policy: success rate, per-car success, collision rates "
        "(obstacle / vehicle / boundary), makespan, path length, minimum separation, episode "
        "return and compute per decision. Files in --out: episodes.jsonl (one line per finished "
        "episode, written at once), episodes.csv, summary.csv, summary.json, summary.md, "
        "success_rate.png, outcomes.png, makespan.png, and with --video "
        "videos/SCENARIO__POLICY.mp4 (the first episode).",
        epilog=f"example: {EXAMPLE}",
    )
    for add in (_add_what_arguments, _add_run_arguments, _add_output_arguments):
        add(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``dsbp evaluate`` (exit 0; bad input raises a ValueError -> exit 2)."""
    env = parse_env_options(args.env)
    if args.max_steps is not None:
        env["max_steps"] = args.max_steps
    note_worker_cap("dsbp evaluate", args.workers, getattr(args, "backend", "local"))
    command = "dsbp evaluate " + " ".join(
        shlex.quote(a) for a in (sys.argv[2:] if sys.argv[1:2] == ["evaluate"] else [])
    )
    try:
        backend = _backend(args)
        report = evaluate(
            args.scenario,
            args.policy,
            args.out,
            episodes=args.episodes,
            seed=args.seed,
            workers=args.workers,
            video=args.video,
            figures=not args.no_figures,
            progress=not args.no_progress,
            resume=args.resume,
            env=env,
            command=command.strip(),
            backend=backend,
        )
    except EvaluationError as exc:
        print(f"dsbp evaluate: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(
            f"dsbp evaluate: interrupted; the finished episodes are in {args.out}/"
            "episodes.jsonl (rerun with --resume to complete them)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if args.json:
        print(json.dumps(report.document, allow_nan=False))
    else:
        print(markdown_table(report.rows), end="")
        for kind, path in report.files.items():
            print(f"{kind}: {path}")
    return 0


def _backend(args: argparse.Namespace) -> Any:
    """``None`` (local processes) or a ``RayBackend`` from --backend/--address."""
    if args.backend == "local":
        if args.address is not None:
            raise ValueError("--address is for --backend ray (the Ray cluster to join)")
        return None
    if args.workers != 1:
        raise ValueError(
            "--workers is for --backend local; --backend ray uses every CPU of the Ray cluster"
        )
    ray_backend = require("agents.evaluation.ray_backend", "ray", what="--backend ray")
    return ray_backend.RayBackend(address=args.address)


def note_worker_cap(command: str, workers: int, backend: str = "local") -> None:
    """Say on stderr when the local backend will run fewer ``workers`` (one per CPU)."""
    cpus = available_cpus()
    if backend == "local" and workers > cpus:
        print(
            f"{command}: note: --workers {workers} capped at {cpus}, the number of CPUs",
            file=sys.stderr,
        )


def parse_env_options(items: list[str]) -> dict[str, Any]:
    """``["key=value", ...]`` to a dict; values are JSON literals (``1.0``, ``true``) or text.

    Unknown keys are rejected by ``EnvConfig`` (ValueError naming the key) when the envs are
    built; a malformed item raises a ValueError here.
    """
    known = set(EnvConfig().to_dict())
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--env {item!r}: use KEY=VALUE, e.g. --env start_jitter_xy=1.0")
        if key not in known:
            raise ValueError(
                f"--env {item!r}: unknown EnvConfig key {key!r}; valid keys: "
                f"{', '.join(sorted(known))}"
            )
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out
