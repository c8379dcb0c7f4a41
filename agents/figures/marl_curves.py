"""One learning-curve figure for every algorithm: car goal rate against samples and wall-clock.

    dsbp marl curves --out curves.png \
        mappo=results/marl/mappo_4car_s0/curve.csv ippo=... ppo=agents/models/ppo_4car.monitor.csv

Inputs are the ``curve.csv`` of ``dsbp marl train`` (per iteration: samples,
wall-clock seconds, goal rate of the cars that ended in the batch) or the ``NAME.monitor.csv``
of ``dsbp train`` (per car episode: success, samples so far, seconds since the start). The goal
rate is the fraction of car episodes that reached the goal, a rolling mean over ``window``
iterations (curves) or ``20 * window`` car episodes (monitors). Samples are agent-steps.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from agents.figures.learning_curves import _save, rolling_mean


def _require_columns(path: str | os.PathLike[str], row: Mapping[str, str], names: tuple) -> None:
    missing = [n for n in names if n not in row]
    if missing:
        raise ValueError(
            f"{path}: neither a curve.csv nor a monitor CSV (no column {', '.join(missing)})"
        )


def read_series(path: str | os.PathLike[str], window: int) -> tuple[np.ndarray, ...]:
    """``(samples, wall_s, goal_rate)`` of a curve.csv or a monitor CSV."""
    lines = [ln for ln in Path(path).read_text().splitlines() if not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    if not rows:
        raise ValueError(f"{path}: no rows")
    if "goal_rate" in rows[0]:  # train_vector curve.csv
        _require_columns(path, rows[0], ("samples", "wall_s", "goal_rate"))
        rows = [r for r in rows if r["goal_rate"]]
        x = np.array([float(r["samples"]) for r in rows])
        t = np.array([float(r["wall_s"]) for r in rows])
        y = np.array([float(r["goal_rate"]) for r in rows])
        return x, t, rolling_mean(y, window)
    _require_columns(path, rows[0], ("total_steps", "t", "success"))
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
    data = {label: read_series(path, window) for label, path in series.items()}
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(10, 3.8), dpi=100)
    for i, (label, (x, t, y)) in enumerate(data.items()):
        style = ("-", "--", ":")[(i // 10) % 3]  # the colour cycle has 10 colours
        ax_s.plot(x, y, style, label=label)
        ax_t.plot(t / 60.0, y, style, label=label)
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


if __name__ == "__main__":  # the command line moved to the dsbp CLI
    raise SystemExit("python -m agents.figures.marl_curves moved: use `dsbp marl curves`")
