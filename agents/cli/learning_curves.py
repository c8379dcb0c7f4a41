"""``dsbp learning-curves``: the learning curves of training runs from their monitor CSVs."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.cli.types import int_in
from agents.figures.learning_curves import plot_learning_curves


def _run(args: argparse.Namespace) -> int:
    pairs = {}
    for item in args.monitors:
        label, sep, path = item.partition("=")
        if not sep:
            label, path = Path(item).name.split(".")[0], item
        pairs[label] = path
    print(plot_learning_curves(pairs, args.out, window=args.window))
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp learning-curves LABEL=monitor.csv ... --out PNG``."""
    p = sub.add_parser(
        "learning-curves",
        help="plot training runs' learning curves (PNG)",
        description="Mean car-episode return and success rate against training "
        "samples, one curve per monitor CSV.",
    )
    p.add_argument("monitors", nargs="+", help="LABEL=path/to/NAME.monitor.csv (or a path)")
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument(
        "--window",
        type=int_in(1, 10**6),
        default=200,
        help="rolling-mean window (episodes, default 200)",
    )
    p.set_defaults(func=_run)
