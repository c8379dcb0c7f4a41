"""``dsbp experiments multi``: the paper's two multi-vehicle scenarios as four-panel figures.

For ``obstacle_rich`` and ``narrow_passage`` DSBP runs over ``--seeds`` seeds; the figure of the
first seed is written, and a table compares maneuver time and computation time (medians) with
the paper's 6 s / 7 s and 10 s / 11 s. Writes ``multi_runs.csv``, ``multi.md`` and
``four_panel_<scenario>.png`` under ``--out``.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any

import numpy as np

import dsbp_env
from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.progress import progress_bar
from planners.dp_timing import earliest_arrival
from planners.dsbp import DSBPPlanner
from planners.figures.four_panel import write_four_panel
from planners.result import Budget
from planners.separation import min_separation

SCENARIOS: tuple[str, ...] = ("obstacle_rich", "narrow_passage")
PAPER = {"obstacle_rich": (6.0, 10.0), "narrow_passage": (7.0, 11.0)}  # maneuver, computation [s]
FIELDS = (
    "scenario",
    "seed",
    "success",
    "seconds",
    "paths_s",
    "xobs_s",
    "vt_s",
    "maneuver_s",
    "maneuver_top_s",
    "maneuver_per_vehicle_s",
    "min_separation_m",
    "vt_over_dp",
)


def run_multi(
    seeds: int = 20, budget_s: float = 5.0, out: Path | None = None, progress: bool = True
) -> list[dict[str, Any]]:
    """Run DSBP on both scenarios; write the seed-0 figures to ``out`` when given."""

    if seeds < 1 or budget_s <= 0:
        raise ValueError(f"need seeds >= 1 and budget_s > 0, got {seeds!r} and {budget_s!r}")
    rows = []
    bar = progress_bar(seeds * len(SCENARIOS), "multi", enabled=progress)
    for name in SCENARIOS:
        sc = dsbp_env.load_scenario(name)
        for seed in range(seeds):
            res = DSBPPlanner.for_scenario(sc, seed=seed).solve(sc, Budget(max_seconds=budget_s))
            row: dict[str, Any] = {
                "scenario": name,
                "seed": seed,
                "success": res.success,
                "seconds": res.seconds,
                "paths_s": res.stage_seconds["paths"],
                "xobs_s": res.stage_seconds["xobs"],
                "vt_s": res.stage_seconds["vt"],
            }
            if res.success:
                ends = [tr.t_end for tr in res.trajectories]
                ratios = [
                    p.vt_result.arrival_time / earliest_arrival(p.vt_result.lattice).arrival_time
                    for p in res.plans
                    if p.vt_result is not None
                ]
                row.update(
                    maneuver_s=max(ends),
                    maneuver_top_s=ends[res.order[0]],
                    maneuver_per_vehicle_s=" ".join(f"{e:.2f}" for e in ends),
                    min_separation_m=min_separation(res.trajectories),
                    vt_over_dp=float(np.max(ratios)),
                )
            if out is not None and seed == 0:
                write_four_panel(sc, res, out / f"four_panel_{name}.png")
            rows.append(row)
            bar.update(1)
    bar.close()
    return rows


def summary_markdown(rows: list[dict[str, Any]]) -> str:
    """Markdown table beside the paper's numbers."""
    lines = [
        "| scenario | success | maneuver time median [IQR] (s) | highest-priority car (s) | "
        "paper maneuver (s) | "
        "computation time median [IQR] (s) | paper computation (s) | min separation "
        "(m, worst) | VT / DP arrival (median) |",
        "|---|---:|---|---:|---:|---|---:|---:|---:|",
    ]
    for name in SCENARIOS:
        sel = [r for r in rows if r["scenario"] == name]
        ok = [r for r in sel if r["success"]]
        t = np.array([r["seconds"] for r in sel])
        m = np.array([r["maneuver_s"] for r in ok]) if ok else np.array([np.nan])
        top = np.median([r["maneuver_top_s"] for r in ok]) if ok else float("nan")
        pm, pc = PAPER[name]
        sep = min((r["min_separation_m"] for r in ok), default=float("nan"))
        ratio = np.median([r["vt_over_dp"] for r in ok]) if ok else float("nan")
        lines.append(
            f"| {name} | {len(ok)}/{len(sel)} | {np.median(m):.2f} "
            f"[{np.percentile(m, 25):.2f}, {np.percentile(m, 75):.2f}] | {top:.2f} | {pm:g} | "
            f"{np.median(t):.3f} [{np.percentile(t, 25):.3f}, {np.percentile(t, 75):.3f}] | "
            f"{pc:g} | {sep:.2f} | {ratio:.3f} |"
        )
    return "\n".join(lines) + "\n"


def write_multi_study(
    out: str | os.PathLike[str], seeds: int = 20, budget_s: float = 5.0, progress: bool = True
) -> str:
    """Run the study and write ``multi_runs.csv``, ``multi.md`` and the seed-0 four-panel
    figures into ``out``; returns the markdown."""
    out = Path(out)
    rows = run_multi(seeds, budget_s, out, progress=progress)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS, restval="")
    w.writeheader()
    w.writerows(rows)
    write_text_atomic(out / "multi_runs.csv", buf.getvalue())
    md = (
        "# DSBP on the paper's two multi-vehicle scenarios\n\n"
        f"{seeds} seeds each, budget {budget_s:g} s. Maneuver time = the last car's "
        "arrival (the lower-priority car, which yields); computation time = total DSBP "
        "wall-clock time.\n\n" + summary_markdown(rows)
    )
    write_text_atomic(out / "multi.md", md)
    return md
