"""``dsbp`` subcommands contributed by ``planners`` (plan, experiments)."""

from __future__ import annotations

import argparse

from dsbp_env.cli import register_modules

_COMMAND_MODULES = ("planners.plan_command",)
_EXPERIMENT_MODULES = (
    "planners.experiments.irrt_study",
    "planners.experiments.vehicle_scaling",
    "planners.experiments.multi_vehicle",
    "planners.experiments.benchmark_set",
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp plan`` and ``dsbp experiments <study>``."""
    register_modules(sub, _COMMAND_MODULES)
    experiments = sub.add_parser(
        "experiments", help="reproduce the paper's planner experiments (CSV, markdown, PNG)"
    )
    studies = experiments.add_subparsers(dest="study", metavar="STUDY")
    studies.required = True
    register_modules(studies, _EXPERIMENT_MODULES)
