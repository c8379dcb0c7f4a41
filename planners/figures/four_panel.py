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

from dsbp_env._util.atomic_io import save_figure_atomic
from dsbp_env.scenarios.scenario import Scenario
from planners.dsbp import DSBPResult
from planners.separation import pairwise_distances

_OTHER_COLORS = ("tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink",
                 "tab:olive", "tab:cyan")


def vehicle_colors(result: DSBPResult) -> dict[int, str]:
    """Colour per vehicle index: the highest-priority car red, the others distinct colours."""
    colors = {result.order[0]: "tab:red"}
    for k, v in enumerate(result.order[1:]):
        colors[v] = _OTHER_COLORS[k % len(_OTHER_COLORS)]
    return colors


def four_panel_figure(scenario: Scenario, result: DSBPResult, *, st_vehicle: int | None = None,
                      title: str | None = None) -> Any:
    """Build the four-panel matplotlib figure of a DSBP result (returns the Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle, Polygon

    colors = vehicle_colors(result)
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    ax_a, ax_b, ax_c, ax_d = axes.ravel()
    # (a) paths with trees
    x0, y0, x1, y1 = scenario.bounds
    for poly in scenario.obstacles:
        ax_a.add_patch(Polygon(np.asarray(poly), closed=True, color="0.35"))
    for plan in result.plans:
        c = colors[plan.vehicle]
        spec = scenario.vehicles[plan.vehicle]
        if plan.path_result is not None:
            seg = plan.path_result.tree.segments()
            if seg.size:
                ax_a.add_collection(LineCollection(seg, colors=c, linewidths=0.4, alpha=0.35))
            if not plan.path_result.path.is_empty:
                xy = plan.path_result.path.positions
                ax_a.plot(xy[:, 0], xy[:, 1], color=c, lw=2.2,
                          label=f"vehicle {plan.vehicle} (rank {plan.rank})")
        ax_a.plot(*spec.start[:2], "o", color=c, ms=6)
        ax_a.add_patch(Circle(spec.goal, spec.goal_radius, fill=False, ec=c, ls="--"))
    ax_a.set_xlim(x0, x1)
    ax_a.set_ylim(y0, y1)
    ax_a.set_aspect("equal")
    ax_a.set_xlabel("x [m]")
    ax_a.set_ylabel("y [m]")
    ax_a.set_title("(a) IRRT paths and trees")
    ax_a.legend(loc="best", fontsize=7)
    # (b) S–T map of one lower-priority car
    timed = [p for p in result.plans if p.vt_result is not None]
    if st_vehicle is None and timed:
        st_vehicle = max(timed, key=lambda p: p.rank).vehicle
    plan_b = next((p for p in timed if p.vehicle == st_vehicle), None)
    if plan_b is not None:
        vt = plan_b.vt_result
        grid = vt.xobs
        t_max = max(grid.t_clear, plan_b.timing.t_end if plan_b.timing else 0.0,
                    float(np.max(vt.tree.positions[:, 0])), 1.0) * 1.05
        if grid.n_rows:
            ax_b.imshow(grid.occupied.T, origin="lower", aspect="auto", cmap="Greys",
                        vmin=0, vmax=1, interpolation="nearest",
                        extent=(0.0, grid.t_clear, 0.0, 1.0))
        seg = vt.tree.segments()
        if seg.size:
            ax_b.add_collection(LineCollection(seg, colors="tab:blue", linewidths=0.6))
        if plan_b.timing is not None:
            tt = plan_b.timing
            t = np.linspace(0.0, tt.t_end, 400)
            ax_b.plot(t, tt.s_at(t) / tt.path_length, color="tab:red", lw=2.0,
                      label="chosen s(t)")
            ax_b.legend(loc="lower right", fontsize=8)
        ax_b.set_xlim(0.0, t_max)
        ax_b.set_ylim(0.0, 1.02)
        ax_b.set_title(f"(b) S–T map of vehicle {plan_b.vehicle}: X_obs black, VT tree blue")
    else:
        ax_b.set_title("(b) S–T map (no timed lower-priority vehicle)")
    ax_b.set_xlabel("t [s]")
    ax_b.set_ylabel("s (fraction of the path)")
    # (c) velocity profiles
    trajs = [p.timing for p in result.plans if p.timing is not None]
    for plan in result.plans:
        if plan.timing is None:
            continue
        t = np.linspace(0.0, plan.timing.t_end, 300)
        top = plan.rank == 0
        ax_c.plot(t, plan.timing.speed_at(t), color=colors[plan.vehicle],
                  lw=3.0 if top else 1.6, ls="-" if top else "--", zorder=2 if top else 3,
                  label=f"vehicle {plan.vehicle}")
    ax_c.set_xlabel("t [s]")
    ax_c.set_ylabel("speed [m/s]")
    ax_c.set_ylim(bottom=0.0)
    ax_c.set_title("(c) velocity profiles (highest priority red)")
    ax_c.legend(loc="best", fontsize=7)
    # (d) inter-vehicle distance
    if len(trajs) >= 2:
        t, pairs, dist = pairwise_distances(trajs, dt=0.02)
        ids = [tr.vehicle for tr in trajs]
        for p, (i, j) in enumerate(pairs):
            ax_d.plot(t, dist[:, p], lw=1.2, label=f"{ids[i]}–{ids[j]}")
        margin = 2.0 * timed[0].xobs.margin if timed else 0.0
        ax_d.axhline(margin, color="k", ls=":", lw=1.0, label="2 × margin")
        if len(pairs) <= 6:
            ax_d.legend(loc="best", fontsize=7)
    ax_d.set_xlabel("t [s]")
    ax_d.set_ylabel("footprint distance [m]")
    ax_d.set_ylim(bottom=0.0)
    ax_d.set_title("(d) distance between vehicles")
    for ax in (ax_b, ax_c, ax_d):
        ax.grid(alpha=0.3)
    if title is None:
        times = ", ".join(f"{tr.t_end:.1f}" for tr in trajs)
        title = (f"DSBP on {scenario.name}: planning {result.seconds:.2f} s, "
                 f"maneuver times [{times}] s")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def write_four_panel(scenario: Scenario, result: DSBPResult, path: str | os.PathLike[str],
                     **kwargs: Any) -> Path:
    """Draw and save the four-panel figure as PNG (atomic); returns the path."""
    import matplotlib.pyplot as plt

    fig = four_panel_figure(scenario, result, **kwargs)
    try:
        return save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
    finally:
        plt.close(fig)
