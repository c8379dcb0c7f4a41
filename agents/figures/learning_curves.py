"""Learning curves (PNG) from the monitor CSVs of ``dsbp train``.

dsbp learning-curves --out curves.png ppo=models/ppo.monitor.csv ...
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from agents.rl.monitor import read_monitor
from dsbp_env._util.atomic_io import save_figure_atomic


def rolling_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` values (same length as ``values``)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return v
    c = np.concatenate(([0.0], np.cumsum(v)))
    idx = np.arange(1, v.size + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def plot_learning_curves(
    monitors: Mapping[str, str | os.PathLike[str]],
    out: str | os.PathLike[str],
    window: int = 200,
    title: str = "RL training on procedural scenarios",
) -> Path:
    """Two panels (mean car-episode return, success rate) vs training samples; returns the PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not monitors:
        raise ValueError("plot_learning_curves needs at least one monitor CSV")
    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(10, 3.8), dpi=100)
    for label, path in monitors.items():
        rows = read_monitor(path)
        if not rows:
            continue
        x = np.array([r["total_steps"] for r in rows], dtype=np.float64)
        ret = np.array([r["r"] for r in rows])
        succ = np.array([r["success"] for r in rows], dtype=np.float64)
        ax_r.plot(x, rolling_mean(ret, window), label=label)
        ax_s.plot(x, rolling_mean(succ, window), label=label)
    ax_r.set(
        xlabel="training samples (car steps)",
        ylabel=f"return (mean of last {window})",
        title="car-episode return",
    )
    ax_s.set(
        xlabel="training samples (car steps)",
        ylabel="goal reached (fraction)",
        title="success rate",
        ylim=(-0.02, 1.02),
    )
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, Path(out))


def plot_bc_loss(
    losses: Sequence[float], out: str | os.PathLike[str], label: str = "imitation loss"
) -> Path:
    """Behaviour-cloning training loss per epoch; returns the PNG path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if len(losses) == 0:
        raise ValueError("plot_bc_loss needs at least one loss value")
    fig, ax = plt.subplots(figsize=(5, 3.5), dpi=100)
    ax.plot(np.arange(1, len(losses) + 1), losses, marker="o", ms=3)
    ax.set(xlabel="epoch", ylabel=label, title="behaviour cloning")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, Path(out))


def _save(fig: object, target: Path) -> Path:
    import matplotlib.pyplot as plt

    try:
        return save_figure_atomic(fig, target, format="png")
    finally:
        plt.close(fig)  # type: ignore[arg-type]


if __name__ == "__main__":  # the command line moved to the dsbp CLI
    raise SystemExit("python -m agents.figures.learning_curves moved: use `dsbp learning-curves`")
