"""``dsbp rollout``: success statistics of one policy over many episodes (JSON on stdout)."""

from __future__ import annotations

import argparse
import importlib.util
import json
from typing import Any

from agents.cli.types import int_in, seed_arg
from agents.policies.registry import make_policy
from agents.rl.rollout import HELD_OUT_SEED, rollout_stats
from dsbp_env._util.extras import require
from dsbp_env.envs.config import TRAINING_PROCEDURAL_SIZE


def _run(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("torch") is not None:  # an SB3 policy: one torch thread
        require("torch", "rl").set_num_threads(1)
    spec = f"sb3={args.policy}" if args.policy.endswith(".zip") else args.policy
    policy = make_policy(spec, seed=args.seed)
    env_config: dict[str, Any] = {"max_steps": 300}
    if args.scenario == "procedural":
        env_config |= {"n_vehicles": args.n_cars, "n_obstacles": args.n_obstacles}
    stats = rollout_stats(
        policy, args.scenario, args.episodes, seed=args.seed, env_config=env_config
    )
    print(json.dumps(stats))
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp rollout POLICY``."""
    p = sub.add_parser(
        "rollout",
        help="success statistics of a policy (JSON)",
        description="Drive POLICY for --episodes episodes and print its success "
        "and collision rates as JSON.",
    )
    p.add_argument("policy", help="a model zip, or a policy spec such as naive or ppo=PATH")
    p.add_argument(
        "--scenario", default="procedural", help="a scenario name or file, or procedural (default)"
    )
    p.add_argument("--episodes", type=int_in(1, 10**6), default=100, help="episodes (100)")
    p.add_argument(
        "--seed",
        type=seed_arg,
        default=HELD_OUT_SEED,
        help=f"seed of the episodes (default {HELD_OUT_SEED}, held out from training)",
    )
    cars, obstacles = TRAINING_PROCEDURAL_SIZE
    p.add_argument(
        "--n-cars",
        type=int_in(1, 64),
        default=cars,
        help=f"cars per procedural scenario ({cars}, as in training)",
    )
    p.add_argument(
        "--n-obstacles",
        type=int_in(0, 1000),
        default=obstacles,
        help=f"obstacles per procedural scenario ({obstacles}, as in training)",
    )
    p.set_defaults(func=_run)
