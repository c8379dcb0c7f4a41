"""``dsbp demo``: the main job (DSBP on narrow_passage, the expert in the env, a metrics table)."""

from __future__ import annotations

import argparse

from agents.cli.evaluate import note_worker_cap
from agents.cli.types import int_in, seed_arg
from agents.demo import run_demo


def _run(args: argparse.Namespace) -> int:
    note_worker_cap("dsbp demo", args.workers)
    return run_demo(args.out, seed=args.seed, episodes=args.episodes, workers=args.workers)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp demo``."""
    demo = sub.add_parser(
        "demo",
        help="the main job: DSBP on narrow_passage, the expert in the env (writes results/)",
        description="Plan DSBP on narrow_passage (four-panel figure), drive the "
        "DSBP expert in the env (MP4), and evaluate it beside the shipped RL models and the "
        "naive and random baselines (metrics table); everything goes to OUT/demo.",
    )
    demo.add_argument("--out", default="results", help="output folder (default: results)")
    demo.add_argument(
        "--seed", type=seed_arg, default=0, help="planner / evaluation seed (default 0)"
    )
    demo.add_argument(
        "--episodes",
        type=int_in(1, 10**6),
        default=5,
        help="episodes per policy in the metrics table (default 5)",
    )
    demo.add_argument(
        "--workers",
        type=int_in(1, 4096),
        default=1,
        help="worker processes (default 1; at most the number of CPUs)",
    )
    demo.set_defaults(func=_run)
