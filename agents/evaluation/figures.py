"""Bar charts of an evaluation summary (PNG): success rate, per-car outcomes, makespan.

Only drawing here; the numbers come from ``agents.evaluation.report.summarize``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dsbp_env._util.atomic_io import save_figure_atomic

_OUTCOME_STYLE: tuple[tuple[str, str, str], ...] = (
    ("car_success_rate", "goal", "tab:green"),
    ("crash_obstacle_rate", "obstacle", "tab:brown"),
    ("crash_vehicle_rate", "vehicle", "tab:red"),
    ("crash_boundary_rate", "boundary", "tab:purple"),
    ("timeout_rate", "timeout", "0.6"),
)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _layout(
    rows: Sequence[dict[str, Any]],
) -> tuple[list[str], list[str], dict[tuple[str, str], dict[str, Any]]]:
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    return scenarios, policies, {(r["scenario"], r["policy"]): r for r in rows}


def _save(fig: Any, path: Path, dpi: int = 100) -> Path:
    """Write ``fig`` as PNG atomically (temp file, then ``os.replace``) and close it."""
    plt = _pyplot()
    try:
        return save_figure_atomic(fig, path, dpi=dpi, bbox_inches="tight", format="png")
    finally:
        plt.close(fig)


def _grouped_bars(
    rows: Sequence[dict[str, Any]],
    key: str,
    ylabel: str,
    title: str,
    err: str | None = None,
    ylim: tuple[float, float] | None = None,
) -> Any:
    plt = _pyplot()
    scenarios, policies, table = _layout(rows)
    fig, ax = plt.subplots(
        figsize=(max(5.0, 1.6 * len(scenarios) * max(1, len(policies)) / 2), 3.6)
    )
    width = 0.8 / max(1, len(policies))
    x = np.arange(len(scenarios))
    for k, policy in enumerate(policies):
        vals = [table.get((s, policy), {}).get(key) for s in scenarios]
        heights = [np.nan if v is None else v for v in vals]
        yerr = None
        if err is not None:
            yerr = [
                np.nan if table.get((s, policy), {}).get(err) is None else table[(s, policy)][err]
                for s in scenarios
            ]
        pos = x - 0.4 + width * (k + 0.5)
        ax.bar(pos, heights, width, yerr=yerr, capsize=3, label=policy)
        for px, v in zip(pos, vals, strict=True):
            if v is None:
                ax.text(px, 0.0, "n/a", ha="center", va="bottom", fontsize=7, rotation=90)
    ax.set_xticks(x, scenarios, rotation=15 if len(scenarios) > 3 else 0)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return fig


def success_figure(rows: Sequence[dict[str, Any]]) -> Any:
    """Success rate (every car at its goal) per scenario and policy, with 95 % intervals."""
    fig = _grouped_bars(
        rows,
        "success_rate",
        "success rate",
        "Episodes with every car at its goal (95 % Wilson interval)",
        ylim=(0.0, 1.05),
    )
    ax = fig.axes[0]
    scenarios, policies, table = _layout(rows)
    width = 0.8 / max(1, len(policies))
    for k, policy in enumerate(policies):
        for i, s in enumerate(scenarios):
            r = table.get((s, policy))
            if r is None:
                continue
            px = i - 0.4 + width * (k + 0.5)
            ax.plot([px, px], [r["success_ci95_low"], r["success_ci95_high"]], color="k", lw=1)
    return fig


def outcome_figure(rows: Sequence[dict[str, Any]]) -> Any:
    """Per-car outcomes (goal / obstacle / vehicle / boundary / timeout) as stacked bars."""
    plt = _pyplot()
    scenarios, policies, table = _layout(rows)
    ncols = min(3, len(scenarios))
    nrows = -(-len(scenarios) // ncols)
    fig, axes = plt.subplots(
        nrows,
        ncols,
        figsize=(max(3.5, 1.6 + 0.75 * len(policies)) * ncols, 3.4 * nrows),
        squeeze=False,
        sharey=True,
    )
    for ax in axes.ravel()[len(scenarios) :]:
        ax.set_visible(False)
    for ax, s in zip(axes.ravel(), scenarios, strict=False):
        x = np.arange(len(policies))
        bottom = np.zeros(len(policies))
        for key, name, color in _OUTCOME_STYLE:
            vals = np.array([table.get((s, p), {}).get(key) or 0.0 for p in policies])
            ax.bar(x, vals, 0.7, bottom=bottom, color=color, label=name)
            bottom += vals
        ax.set_xticks(x, policies, rotation=30, ha="right")
        ax.set_title(s)
        ax.set_ylim(0.0, 1.0)
        ax.grid(axis="y", alpha=0.3)
    for row in axes:
        row[0].set_ylabel("fraction of cars")
    axes[0][ncols - 1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("Per-car outcome: goal, collision (obstacle / vehicle / boundary), timeout")
    fig.tight_layout()
    return fig


def makespan_figure(rows: Sequence[dict[str, Any]]) -> Any:
    """Mean makespan of the successful episodes (n/a where no episode succeeded)."""
    return _grouped_bars(
        rows,
        "makespan_s",
        "makespan [s]",
        "Time until the last car reaches its goal (successful episodes)",
        err="makespan_std_s",
    )


def write_figures(
    rows: Sequence[dict[str, Any]], out_dir: str | os.PathLike[str]
) -> dict[str, Path]:
    """Write ``success_rate.png``, ``outcomes.png`` and ``makespan.png``; returns the paths."""
    out = Path(out_dir)
    if not rows:
        raise ValueError("write_figures needs at least one summary row")
    return {
        "success": _save(success_figure(rows), out / "success_rate.png"),
        "outcomes": _save(outcome_figure(rows), out / "outcomes.png"),
        "makespan": _save(makespan_figure(rows), out / "makespan.png"),
    }
