"""Figures of the IRRT-vs-RRT study: time/length distributions and example trees and paths."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from dsbp_env._util.atomic_io import save_figure_atomic
from dsbp_env.scenarios.scenario import Scenario
from planners.result import PlanResult

COLORS = {"IRRT": "tab:red", "RRT": "tab:blue", "IRRT-literal": "tab:gray"}


def plot_distributions(
    runs: Sequence[Mapping[str, object]], maps: Sequence[str], planners: Sequence[str], path: Path
) -> None:
    """Box plots of planning time and path length (successful runs) per map and planner."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    width = 0.8 / max(len(planners), 1)
    for ax, key, label in (
        (axes[0], "seconds", "planning time [s]"),
        (axes[1], "path_length_m", "path length [m]"),
    ):
        for j, planner in enumerate(planners):
            data = [
                [
                    float(r[key])
                    for r in runs  # type: ignore[arg-type]
                    if r["map"] == m and r["planner"] == planner and r["success"]
                ]
                for m in maps
            ]
            pos = np.arange(len(maps)) + (j - (len(planners) - 1) / 2) * width
            keep = [i for i, d in enumerate(data) if d]
            if not keep:
                continue
            bp = ax.boxplot(
                [data[i] for i in keep],
                positions=pos[keep],
                widths=width * 0.9,
                patch_artist=True,
                showfliers=True,
            )
            for box in bp["boxes"]:
                box.set_facecolor(COLORS.get(planner, "tab:green"))
                box.set_alpha(0.6)
            ax.plot([], [], "s", color=COLORS.get(planner, "tab:green"), label=planner)
        ax.set_xticks(np.arange(len(maps)), maps, rotation=20)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_yscale("log")
    axes[0].legend()
    fig.suptitle("IRRT vs RRT on the five road maps (successful runs)")
    save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
    plt.close(fig)


def plot_examples(
    scenarios: Mapping[str, Scenario],
    results: Mapping[tuple[str, str], PlanResult],
    planners: Sequence[str],
    path: Path,
) -> None:
    """One panel per (planner, map): obstacles, tree (thin) and path (thick)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    maps = list(scenarios)
    fig, axes = plt.subplots(
        len(planners), len(maps), figsize=(3.2 * len(maps), 3.2 * len(planners)), squeeze=False
    )
    for i, planner in enumerate(planners):
        for j, name in enumerate(maps):
            ax = axes[i, j]
            sc = scenarios[name]
            x0, y0, x1, y1 = sc.bounds
            for poly in sc.obstacle_arrays():
                ax.fill(poly[:, 0], poly[:, 1], color="0.2")
            spec = sc.vehicles[0]
            ax.add_patch(plt.Circle(spec.goal, spec.goal_radius, color="tab:green", alpha=0.3))
            res = results.get((planner, name))
            if res is not None:
                seg = res.tree.segments()
                if len(seg):
                    ax.add_collection(
                        LineCollection(
                            seg, colors=COLORS.get(planner, "k"), linewidths=0.3, alpha=0.5
                        )
                    )
                if not res.path.is_empty:
                    ax.plot(*res.path.positions.T, color="k", lw=1.8)
                ax.set_title(
                    f"{planner} / {name}\n{res.status.name}, "
                    f"{res.path.length:.0f} m, {res.stats.seconds:.2f} s",
                    fontsize=8,
                )
            ax.plot(*spec.start[:2], "o", color="tab:green")
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
    save_figure_atomic(fig, path, dpi=80, bbox_inches="tight")
    plt.close(fig)
