"""``dsbp integrators``: run the integrator study and write its CSV, table and figure."""

from __future__ import annotations

import argparse

from agents.cli.types import float_in, int_in
from dsbp_env.studies.integrator_report import write_integrator_report
from dsbp_env.studies.integrator_study import IntegratorStudyConfig, run_integrator_study


def _run(args: argparse.Namespace) -> int:
    overrides: dict[str, object] = {}
    if args.horizon is not None:
        overrides["horizon"] = args.horizon
    if args.repeats is not None:
        overrides["repeats"] = args.repeats
    config = (
        IntegratorStudyConfig.quick(**overrides)
        if args.quick
        else IntegratorStudyConfig.from_dict(overrides)
    )
    result = run_integrator_study(config, progress=print)
    paths = write_integrator_report(result, args.out)
    print(f"study took {result.seconds:.1f} s on {result.machine}")
    for path in paths.values():
        print(f"wrote {path}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp integrators --out DIR [--horizon S] [--repeats N] [--quick]``."""
    p = sub.add_parser(
        "integrators",
        help="the paper's integrator study (error, time, stability of 8 methods)",
        description="Integrate the bicycle model at 15 m/s with steer pi/4 held using every "
        "method at steps 0.001..0.5 s; write integrators.csv, integrators.md and "
        "yaw_rate_stability.png.",
    )
    p.add_argument("--out", default="results/integrators", help="output folder")
    p.add_argument(
        "--horizon",
        type=float_in(0.0, 600.0, low_open=True),
        default=None,
        help="horizon [s] (default 3)",
    )
    p.add_argument(
        "--repeats", type=int_in(1, 1000), default=None, help="timed runs per step (default 5)"
    )
    p.add_argument("--quick", action="store_true", help="5 steps, 1 repeat (a few seconds)")
    p.set_defaults(func=_run)
