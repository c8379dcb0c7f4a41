"""Figure of the vehicle-scaling study: DSBP computation time vs number of vehicles."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from dsbp_env._util.atomic_io import save_figure_atomic

_COLORS = {"irrt": "tab:red", "rrt": "tab:blue"}


def write_scaling_figure(
    rows: Sequence[Mapping[str, object]], path: str | os.PathLike[str], title: str = ""
) -> Path:
    """Median (IQR band) total planning time vs number of vehicles per path planner."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    planners = sorted({str(r["planner"]) for r in rows})
    for planner in planners:
        ns = sorted({int(r["n_vehicles"]) for r in rows if r["planner"] == planner})
        med, lo, hi, succ = [], [], [], []
        for n in ns:
            sel = [r for r in rows if r["planner"] == planner and int(r["n_vehicles"]) == n]
            t = np.array([float(r["seconds"]) for r in sel])
            med.append(np.median(t))
            lo.append(np.percentile(t, 25))
            hi.append(np.percentile(t, 75))
            succ.append(100.0 * np.mean([bool(r["success"]) for r in sel]))
        c = _COLORS.get(planner, "tab:green")
        label = f"DSBP with {planner.upper()}"
        ax_t.plot(ns, med, "o-", color=c, label=label)
        ax_t.fill_between(ns, lo, hi, color=c, alpha=0.2)
        ax_s.plot(ns, succ, "o-", color=c, label=label)
    ax_t.set_xlabel("number of vehicles")
    ax_t.set_ylabel("total planning time [s] (median, IQR)")
    ax_t.set_title("computation time vs number of vehicles")
    ax_s.set_xlabel("number of vehicles")
    ax_s.set_ylabel("success rate [%]")
    ax_s.set_ylim(0, 105)
    ax_s.set_title("success within the budget")
    for ax in (ax_t, ax_s):
        ax.grid(alpha=0.3)
        ax.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        return save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
    finally:
        plt.close(fig)
