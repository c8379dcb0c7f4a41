"""Argument types of the ``dsbp`` subcommands (``agents.cli.types`` is their public home).

``int_in(lo, hi)`` and ``float_in(lo, hi)`` are argparse ``type=`` callables that refuse a value
outside its range with a message naming the range (argparse adds the flag name).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from dsbp_env.errors import short

MAX_SEED = 2**32 - 1  # the largest seed of every seeded command


def _num(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _range_text(lo: float, hi: float | None, low_open: bool) -> str:
    left = "(" if low_open else "["
    right = f"{_num(hi)}]" if hi is not None else "inf)"
    return f"{left}{_num(lo)}, {right}"


def int_in(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer in ``[lo, hi]`` (``hi`` None: no upper bound)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {short(text)}") from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(
                f"must be an integer in {_range_text(lo, hi, False)}, got {value}"
            )
        return value

    parse.__name__ = "integer"
    return parse


def float_in(
    lo: float, hi: float | None = None, *, low_open: bool = False
) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``low_open``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {short(text)}") from None
        too_low = value <= lo if low_open else value < lo
        if not math.isfinite(value) or too_low or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(
                f"must be a number in {_range_text(lo, hi, low_open)}, got {text}"
            )
        return value

    parse.__name__ = "number"
    return parse


def seed_arg(text: str) -> int:
    """An argparse type: a seed in ``[0, 2**32 - 1]``."""
    return int_in(0, MAX_SEED)(text)
