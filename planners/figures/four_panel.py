"""The paper's four-panel DSBP figure: (a) paths and trees, (b) S–T map, (c) speeds, (d) distance.

(b) shows one car's (t, s) space: X_obs black, the VT tree blue, the chosen s(t) red (the
lowest-priority car by default). (c) draws the highest-priority car in red. (d) is the exact
footprint distance of every pair of present cars over time.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from dsbp_env._util.atomic_io import save_figure_atomic
from dsbp_env.scenarios.scenario import Scenario
from planners.dsbp import DSBPResult, VehiclePlan
from planners.separation import pairwise_distances
from planners.timed_trajectory import TimedTrajectory

_OTHER_COLORS = (
    "tab:blue",
    "tab:green",
    "tab:orange",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
)


def vehicle_colors(result: DSBPResult) -> dict[int, str]:
    """Colour per vehicle index: the highest-priority car red, the others distinct colours."""
    colors = {result.order[0]: "tab:red"}
    for k, v in enumerate(result.order[1:]):
        colors[v] = _OTHER_COLORS[k % len(_OTHER_COLORS)]
    return colors


def _draw_paths(ax: Axes, scenario: Scenario, result: DSBPResult, colors: dict[int, str]) -> None:
    """(a) the obstacles, every car's path tree, path, start and goal disc."""
    x0, y0, x1, y1 = scenario.bounds
    for poly in scenario.obstacles:
        ax.add_patch(Polygon(np.asarray(poly), closed=True, color="0.35"))
    for plan in result.plans:
        c = colors[plan.vehicle]
        spec = scenario.vehicles[plan.vehicle]
        if plan.path_result is not None:
            seg = plan.path_result.tree.segments()
            if seg.size:
                ax.add_collection(LineCollection(seg, colors=c, linewidths=0.4, alpha=0.35))
            if not plan.path_result.path.is_empty:
                xy = plan.path_result.path.positions
                ax.plot(
                    xy[:, 0],
                    xy[:, 1],
                    color=c,
                    lw=2.2,
                    label=f"vehicle {plan.vehicle} (rank {plan.rank})",
                )
        ax.plot(*spec.start[:2], "o", color=c, ms=6)
        ax.add_patch(Circle(spec.goal, spec.goal_radius, fill=False, ec=c, ls="--"))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) IRRT paths and trees")
    ax.legend(loc="best", fontsize=7)


def _draw_st_map(ax: Axes, plan: VehiclePlan | None) -> None:
    """(b) one car's (t, s) space: X_obs, the VT tree and the chosen timing."""
    ax.set_xlabel("t [s]")
    ax.set_ylabel("s (fraction of the path)")
    if plan is None or plan.vt_result is None:
        ax.set_title("(b) S–T map (no timed lower-priority vehicle)")
        return
    vt = plan.vt_result
    grid = vt.xobs
    t_max = (
        max(
            grid.t_clear,
            plan.timing.t_end if plan.timing else 0.0,
            float(np.max(vt.tree.positions[:, 0])),
            1.0,
        )
        * 1.05
    )
    if grid.n_rows:
        ax.imshow(
            grid.occupied.T,
            origin="lower",
            aspect="auto",
            cmap="Greys",
            vmin=0,
            vmax=1,
            interpolation="nearest",
            extent=(0.0, grid.t_clear, 0.0, 1.0),
        )
    seg = vt.tree.segments()
    if seg.size:
        ax.add_collection(LineCollection(seg, colors="tab:blue", linewidths=0.6))
    if plan.timing is not None:
        tt = plan.timing
        t = np.linspace(0.0, tt.t_end, 400)
        ax.plot(t, tt.s_at(t) / tt.path_length, color="tab:red", lw=2.0, label="chosen s(t)")
        ax.legend(loc="lower right", fontsize=8)
    ax.set_xlim(0.0, t_max)
    ax.set_ylim(0.0, 1.02)
    ax.set_title(f"(b) S–T map of vehicle {plan.vehicle}: X_obs black, VT tree blue")


def _draw_speeds(ax: Axes, result: DSBPResult, colors: dict[int, str]) -> None:
    """(c) every timed car's speed profile (the highest-priority car thick)."""
    for plan in result.plans:
        if plan.timing is None:
            continue
        t = np.linspace(0.0, plan.timing.t_end, 300)
        top = plan.rank == 0
        ax.plot(
            t,
            plan.timing.speed_at(t),
            color=colors[plan.vehicle],
            lw=3.0 if top else 1.6,
            ls="-" if top else "--",
            zorder=2 if top else 3,
            label=f"vehicle {plan.vehicle}",
        )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("speed [m/s]")
    ax.set_ylim(bottom=0.0)
    ax.set_title("(c) velocity profiles (highest priority red)")
    ax.legend(loc="best", fontsize=7)


def _draw_distances(ax: Axes, trajs: list[TimedTrajectory], margin: float) -> None:
    """(d) the exact footprint distance of every pair of cars over time."""
    if len(trajs) >= 2:
        t, pairs, dist = pairwise_distances(trajs, dt=0.02)
        ids = [tr.vehicle for tr in trajs]
        for p, (i, j) in enumerate(pairs):
            ax.plot(t, dist[:, p], lw=1.2, label=f"{ids[i]}–{ids[j]}")
        ax.axhline(2.0 * margin, color="k", ls=":", lw=1.0, label="2 × margin")
        if len(pairs) <= 6:
            ax.legend(loc="best", fontsize=7)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("footprint distance [m]")
    ax.set_ylim(bottom=0.0)
    ax.set_title("(d) distance between vehicles")


def four_panel_figure(
    scenario: Scenario,
    result: DSBPResult,
    *,
    st_vehicle: int | None = None,
    title: str | None = None,
) -> Figure:
    """Build the four-panel matplotlib figure of a DSBP result (returns the Figure).

    (b) shows ``st_vehicle`` (default: the lowest-priority timed car).
    """
    colors = vehicle_colors(result)
    fig = Figure(figsize=(11, 9))
    axes = fig.subplots(2, 2)
    ax_a, ax_b, ax_c, ax_d = axes.ravel()
    timed = [p for p in result.plans if p.vt_result is not None]
    if st_vehicle is None and timed:
        st_vehicle = max(timed, key=lambda p: p.rank).vehicle
    trajs = [p.timing for p in result.plans if p.timing is not None]
    _draw_paths(ax_a, scenario, result, colors)
    _draw_st_map(ax_b, next((p for p in timed if p.vehicle == st_vehicle), None))
    _draw_speeds(ax_c, result, colors)
    _draw_distances(ax_d, trajs, timed[0].xobs.margin if timed else 0.0)
    for ax in (ax_b, ax_c, ax_d):
        ax.grid(alpha=0.3)
    if title is None:
        times = ", ".join(f"{tr.t_end:.1f}" for tr in trajs)
        title = (
            f"DSBP on {scenario.name}: planning {result.seconds:.2f} s, maneuver times [{times}] s"
        )
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def write_four_panel(
    scenario: Scenario, result: DSBPResult, path: str | os.PathLike[str], **kwargs: Any
) -> Path:
    """Draw and save the four-panel figure as PNG (atomic); returns the path."""
    fig = four_panel_figure(scenario, result, **kwargs)
    return save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
