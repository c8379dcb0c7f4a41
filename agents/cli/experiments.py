"""``dsbp experiments STUDY``: the paper's planner experiments (CSV, markdown, PNG)."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.cli.types import float_in, int_in
from planners.experiments.benchmark_set import (
    CATEGORIES,
    CLOCKS,
    MODES,
    POLICIES,
    write_benchmark,
    write_witness_check,
)
from planners.experiments.irrt_study import ROAD_MAPS, write_irrt_study
from planners.experiments.multi_vehicle import write_multi_study
from planners.experiments.vehicle_scaling import write_scaling_study


def _run_irrt(args: argparse.Namespace) -> int:
    md = write_irrt_study(
        args.out,
        args.maps or ROAD_MAPS,
        args.seeds,
        args.budget,
        literal_seeds=args.literal_seeds,
        progress=not args.no_progress,
    )
    print(md)
    print(f"wrote {args.out}/runs.csv, summary.csv, summary.md, distributions.png, examples.png")
    return 0


def _run_multi(args: argparse.Namespace) -> int:
    print(write_multi_study(args.out, args.seeds, args.budget))
    print(f"wrote {args.out}/multi.md, multi_runs.csv and four-panel PNGs in {args.out}")
    return 0


def _run_scaling(args: argparse.Namespace) -> int:
    print(
        write_scaling_study(
            args.out,
            args.max_vehicles,
            args.seeds,
            args.obstacles,
            args.budget,
            clock=args.clock,
        )
    )
    print(f"wrote {args.out}/scaling_runs.csv, scaling.md and scaling.png")
    return 0


def _run_benchmark(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.witness_check:
        if not args.witnesses:
            raise ValueError("--witness-check needs --witnesses DIR")
        print(write_witness_check(out, Path(args.witnesses), args.categories, args.seeds))
        print(f"wrote {out / 'witnesses.md'}")
        return 0
    summarize = [Path(f) for f in args.summarize] if args.summarize else None
    witnesses = Path(args.witnesses) if args.witnesses else None
    print(
        write_benchmark(
            out,
            args.categories,
            args.seeds,
            args.budget,
            args.modes,
            args.policies,
            jobs=args.jobs,
            summarize=summarize,
            witnesses=witnesses,
            note=args.note,
            clock=args.clock,
            only_seeds=args.only_seeds,
        )
    )
    print(
        f"wrote {out / 'benchmark.md'}"
        + ("" if summarize else f" and {out / 'benchmark_runs.csv'}")
    )
    return 0


def _add_irrt(studies: argparse._SubParsersAction) -> None:
    p = studies.add_parser("irrt", help="IRRT vs RRT on the five road maps (paper's time table)")
    p.add_argument(
        "--seeds", type=int_in(1, 10_000), default=30, help="seeds per map and planner (default 30)"
    )
    p.add_argument(
        "--budget",
        type=float_in(0.0, 3600.0, low_open=True),
        default=5.0,
        help="seconds per run (default 5)",
    )
    p.add_argument("--out", default="results/irrt", help="output folder (default results/irrt)")
    p.add_argument(
        "--maps",
        nargs="*",
        default=None,
        choices=ROAD_MAPS,
        help="subset of the road maps (default all five)",
    )
    p.add_argument(
        "--literal-seeds",
        type=int_in(0, 10_000),
        default=5,
        help="seeds of the literal-reading IRRT (1 s budget each; default 5)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run_irrt)


def _add_clock(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--clock",
        choices=list(CLOCKS),
        default="wall",
        help="the budgets' clock: wall time (default) or process CPU time (steadier on a "
        "shared machine)",
    )


def _add_scaling(studies: argparse._SubParsersAction) -> None:
    p = studies.add_parser("scaling", help="DSBP time vs number of vehicles (IRRT vs RRT)")
    p.add_argument(
        "--max-vehicles", type=int_in(1, 64), default=8, help="largest number of cars (8)"
    )
    p.add_argument(
        "--seeds", type=int_in(1, 10_000), default=10, help="scenarios per vehicle count (10)"
    )
    p.add_argument(
        "--obstacles", type=int_in(0, 1000), default=10, help="obstacles per scenario (10)"
    )
    p.add_argument(
        "--budget",
        type=float_in(0.0, 3600.0, low_open=True),
        default=5.0,
        help="DSBP budget per run [s] (5)",
    )
    _add_clock(p)
    p.add_argument("--out", default="results/scaling", help="output folder")
    p.set_defaults(func=_run_scaling)


def _add_multi(studies: argparse._SubParsersAction) -> None:
    p = studies.add_parser("multi", help="obstacle_rich and narrow_passage four-panel figures")
    p.add_argument("--seeds", type=int_in(1, 10_000), default=20, help="seeds per scenario (20)")
    p.add_argument(
        "--budget",
        type=float_in(0.0, 3600.0, low_open=True),
        default=5.0,
        help="DSBP budget per run [s] (5)",
    )
    p.add_argument("--out", default="results/multi", help="output folder")
    p.set_defaults(func=_run_multi)


def _add_benchmark(studies: argparse._SubParsersAction) -> None:
    p = studies.add_parser("benchmark", help="the benchmark categories, paper DSBP vs alternatives")
    p.add_argument(
        "--seeds", type=int_in(1, 10_000), default=10, help="instances per category (10)"
    )
    p.add_argument(
        "--budget",
        type=float_in(0.0, 3600.0, low_open=True),
        default=30.0,
        help="DSBP budget per run [s] (30)",
    )
    p.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=list(CATEGORIES))
    p.add_argument(
        "--only-seeds",
        nargs="+",
        type=int_in(0, 9_999),
        default=None,
        metavar="SEED",
        help="run only these of the --seeds instances (e.g. to complete a category)",
    )
    p.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    p.add_argument("--policies", nargs="+", default=list(POLICIES), choices=list(POLICIES))
    p.add_argument(
        "--jobs", type=int_in(1, 64), default=1, help="runs in parallel, one process each (1)"
    )
    p.add_argument(
        "--summarize",
        nargs="+",
        metavar="CSV",
        default=None,
        help="only write the table of earlier runs (their benchmark_runs.csv files)",
    )
    p.add_argument(
        "--witnesses",
        default=None,
        metavar="DIR",
        help="keep one verified plan per instance in DIR/<category>.json (a plan "
        "already there is kept; with --witness-check only re-check them)",
    )
    p.add_argument(
        "--witness-check",
        action="store_true",
        help="re-verify the witnesses in --witnesses and report per category",
    )
    p.add_argument("--note", default="", help="a sentence added to the table's header")
    _add_clock(p)
    p.add_argument("--out", default="results/benchmark", help="output folder")
    p.set_defaults(func=_run_benchmark)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp experiments irrt|scaling|multi|benchmark``."""
    experiments = sub.add_parser(
        "experiments", help="reproduce the paper's planner experiments (CSV, markdown, PNG)"
    )
    studies = experiments.add_subparsers(dest="study", metavar="STUDY")
    studies.required = True
    _add_irrt(studies)
    _add_scaling(studies)
    _add_multi(studies)
    _add_benchmark(studies)
