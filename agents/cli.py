"""The ``dsbp`` console script: one entry point, subcommands contributed by each package.

Each package exposes ``register(subparsers)`` in its ``cli`` module; a subcommand sets
``func`` on its parser, which receives the parsed namespace and returns an exit code.
Imports stay inside the commands, so ``dsbp --help`` is fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from dsbp_env.cli import register_modules

# Order of the packages whose ``cli.register`` contributes subcommands.
_CLI_MODULES = ("dsbp_env.cli", "planners.cli", "agents.commands", "agents.commands_rl")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="dsbp",
        description="Decoupled sampling-based planning for several cars: env, planners, agents.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    register_modules(sub, _CLI_MODULES)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dsbp`` command line; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, TypeError) as exc:
        print(f"dsbp {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
