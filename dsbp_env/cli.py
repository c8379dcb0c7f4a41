"""``dsbp`` subcommands contributed by ``dsbp_env`` (integrator study, scenarios)."""

from __future__ import annotations

import argparse
import importlib

_COMMAND_MODULES = ("dsbp_env.studies.integrator_cli", "dsbp_env.scenarios.cli")


def register_modules(sub: argparse._SubParsersAction, modules: tuple[str, ...]) -> None:
    """Call ``register(sub)`` of each module that exists (missing ones are skipped)."""
    for name in modules:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and name.startswith(exc.name):
                continue
            raise
        module.register(sub)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this package's subcommands to the ``dsbp`` parser."""
    register_modules(sub, _COMMAND_MODULES)
