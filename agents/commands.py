"""``dsbp`` subcommands contributed by ``agents`` (the main job ``demo``)."""

from __future__ import annotations

import argparse
from pathlib import Path


def _run_demo(args: argparse.Namespace) -> int:
    from dsbp_env.studies.integrator_report import write_integrator_report
    from dsbp_env.studies.integrator_study import run_integrator_study

    out = Path(args.out) / "integrators"
    write_integrator_report(run_integrator_study(progress=print), out)
    print(f"demo: integrator study written to {out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp demo``."""
    demo = sub.add_parser("demo", help="the main job on the built-in default (writes results/)")
    demo.add_argument("--out", default="results", help="output folder (default: results)")
    demo.set_defaults(func=_run_demo)
