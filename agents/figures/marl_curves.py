"""One learning-curve figure for every algorithm: car goal rate against samples and wall-clock.

    python -m agents.figures.marl_curves --out curves.png \
        mappo=results/marl/mappo_4car_s0/curve.csv ippo=... ppo=agents/models/ppo_4car.monitor.csv

Inputs are the ``curve.csv`` of ``python -m agents.marl.train_vector`` (per iteration: samples,
wall-clock seconds, goal rate of the cars that ended in the batch) or the ``NAME.monitor.csv``
of ``dsbp train`` (per car episode: success, samples so far, seconds since the start). The goal
rate is the fraction of car episodes that reached the goal, a rolling mean over ``window``
iterations (curves) or ``20 * window`` car episodes (monitors). Samples are agent-steps.
"""

from __future__ import annotations

import argparse
import csv
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from agents.figures.learning_curves import _save, rolling_mean


def read_series(path: str | os.PathLike[str], window: int) -> tuple[np.ndarray, ...]:
    """``(samples, wall_s, goal_rate)`` of a curve.csv or a monitor CSV."""
    lines = [ln for ln in Path(path).read_text().splitlines() if not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    if not rows:
        raise ValueError(f"{path}: no rows")
    if "goal_rate" in rows[0]:  # train_vector curve.csv
        rows = [r for r in rows if r["goal_rate"]]
        x = np.array([float(r["samples"]) for r in rows])
        t = np.array([float(r["wall_s"]) for r in rows])
        y = np.array([float(r["goal_rate"]) for r in rows])
        return x, t, rolling_mean(y, window)
    x = np.array([float(r["total_steps"]) for r in rows])
    t = np.array([float(r["t"]) for r in rows])
    y = np.array([float(r["success"]) for r in rows])
    return x, t, rolling_mean(y, 20 * window)


def plot_marl_curves(
    series: Mapping[str, str | os.PathLike[str]],
    out: str | os.PathLike[str],
    window: int = 5,
    title: str = "training on 4-car procedural maps",
) -> Path:
    """Two panels (goal rate vs samples, vs wall-clock minutes); returns the PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not series:
        raise ValueError("plot_marl_curves needs at least one curve")
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(10, 3.8), dpi=100)
    for label, path in series.items():
        x, t, y = read_series(path, window)
        ax_s.plot(x, y, label=label)
        ax_t.plot(t / 60.0, y, label=label)
    ax_s.set(
        xlabel="training samples (car steps)",
        ylabel="car episodes at goal (fraction)",
        ylim=(-0.02, 1.02),
        title="against samples",
    )
    ax_t.set(
        xlabel="training wall-clock [min] (2 shared cores)",
        ylim=(-0.02, 1.02),
        title="against wall-clock",
    )
    for ax in (ax_s, ax_t):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, Path(out))


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``LABEL=path`` pairs and ``--out`` PNG."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("series", nargs="+", help="LABEL=curve.csv or LABEL=NAME.monitor.csv")
    parser.add_argument("--out", required=True, help="PNG to write")
    parser.add_argument("--window", type=int, default=5, help="rolling window (iterations)")
    parser.add_argument("--title", default="training on 4-car procedural maps")
    args = parser.parse_args(argv)
    pairs = {}
    for item in args.series:
        label, sep, path = item.partition("=")
        if not sep:
            raise SystemExit(f"marl_curves: error: {item!r}: use LABEL=PATH")
        pairs[label] = path
    print(plot_marl_curves(pairs, args.out, window=args.window, title=args.title))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
