"""``dsbp experiments scaling``: DSBP computation time vs number of vehicles, IRRT vs RRT.

The paper's time figure: for 1..8 cars on procedural scenarios
(``dsbp_env.procedural_scenario(n, n_obstacles, seed)``, routes that conflict near the map
centre), DSBP is run with IRRT paths and with RRT paths (same VT, same seeds, same budget),
after an untimed warm-up of the set-up both share (the cached distance field).
Writes ``scaling_runs.csv``, ``scaling.md`` and ``scaling.png`` under ``--out``.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import dsbp_env
from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.machine_info import machine_summary
from dsbp_env._util.progress import progress_bar
from planners.dsbp import DSBPConfig, DSBPPlanner
from planners.experiments.benchmark_set import planner_clock
from planners.figures.scaling import write_scaling_figure
from planners.problem import PlanningProblem
from planners.result import Budget
from planners.space import PlanningSpace

FIELDS = (
    "n_vehicles",
    "seed",
    "planner",
    "success",
    "status",
    "seconds",
    "paths_s",
    "xobs_s",
    "vt_s",
    "max_maneuver_s",
    "failure",
)


def run_scaling(
    max_vehicles: int = 8,
    seeds: int = 10,
    n_obstacles: int = 10,
    budget_s: float = 5.0,
    planners: Sequence[str] = ("irrt", "rrt"),
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run the study; one row per (vehicle count, seed, planner)."""

    if max_vehicles < 1 or seeds < 1 or n_obstacles < 0 or budget_s <= 0:
        raise ValueError("need max_vehicles >= 1, seeds >= 1, n_obstacles >= 0 and budget_s > 0")
    jobs = [(n, s, p) for n in range(1, max_vehicles + 1) for s in range(seeds) for p in planners]
    bar = progress_bar(len(jobs), "scaling", enabled=progress)
    rows = []
    scenarios: dict[tuple[int, int], Any] = {}
    for n, seed, planner in jobs:
        key = (n, seed)
        if key not in scenarios:
            scenarios[key] = dsbp_env.procedural_scenario(n, n_obstacles, seed)
            _warm_world(scenarios[key])
        res = DSBPPlanner.for_scenario(scenarios[key], seed=seed, path_planner=planner).solve(
            scenarios[key], Budget(max_seconds=budget_s)
        )
        ends = [tr.t_end for tr in res.trajectories if tr is not None]
        rows.append(
            {
                "n_vehicles": n,
                "seed": seed,
                "planner": planner,
                "success": res.success,
                "status": res.status.value,
                "seconds": res.seconds,
                "paths_s": res.stage_seconds["paths"],
                "xobs_s": res.stage_seconds["xobs"],
                "vt_s": res.stage_seconds["vt"],
                "max_maneuver_s": max(ends) if ends and res.success else float("nan"),
                "failure": str(res.failures[0]) if res.failures else "",
            }
        )
        bar.update(1)
    bar.close()
    return rows


def _warm_world(scenario: Any) -> None:
    """Build the cached set-up both path planners share (the distance field around every start
    and goal, the connectivity proof's field), untimed, so that neither pays it for the other
    (steady state)."""
    world = PlanningSpace.from_scenario(scenario)
    cfg = DSBPConfig()
    for v, spec in enumerate(scenario.vehicles):
        cfg.path_space(world, spec.params).check_problem(PlanningProblem.from_scenario(scenario, v))


def summary_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown table: per vehicle count and planner, time median [IQR], stages, success."""
    lines = [
        "| vehicles | path planner | total time median [IQR] (s) | IRRT/RRT stage (s) | "
        "X_obs (s) | VT (s) | success |",
        "|---:|---|---|---:|---:|---:|---:|",
    ]
    ns = sorted({r["n_vehicles"] for r in rows})
    for n in ns:
        for planner in sorted({r["planner"] for r in rows}):
            sel = [r for r in rows if r["n_vehicles"] == n and r["planner"] == planner]
            if not sel:
                continue
            t = np.array([r["seconds"] for r in sel])
            q1, q3 = np.percentile(t, [25, 75])
            stage = {k: np.median([r[k] for r in sel]) for k in ("paths_s", "xobs_s", "vt_s")}
            succ = 100.0 * np.mean([r["success"] for r in sel])
            lines.append(
                f"| {n} | {planner.upper()} | {np.median(t):.3f} [{q1:.3f}, {q3:.3f}] "
                f"| {stage['paths_s']:.3f} | {stage['xobs_s']:.4f} | {stage['vt_s']:.4f} "
                f"| {succ:.0f} % ({len(sel)}) |"
            )
    return "\n".join(lines) + "\n"


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Write the rows as CSV (atomic)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS)
    w.writeheader()
    w.writerows(rows)
    write_text_atomic(path, buf.getvalue())


def write_scaling_study(
    out: str | os.PathLike[str],
    max_vehicles: int = 8,
    seeds: int = 10,
    n_obstacles: int = 10,
    budget_s: float = 5.0,
    progress: bool = True,
    clock: str = "wall",
) -> str:
    """Run the study and write ``scaling_runs.csv``, ``scaling.md`` and ``scaling.png`` into
    ``out``; returns the markdown. ``clock``: the planners' clock, budgets and times included
    (``"wall"``, or ``"cpu"``: the process CPU time, steadier on a shared machine)."""
    start = machine_summary()
    with planner_clock(clock):
        rows = run_scaling(max_vehicles, seeds, n_obstacles, budget_s, progress=progress)
    out = Path(out)
    write_csv(rows, out / "scaling_runs.csv")
    unit = "CPU seconds" if clock == "cpu" else "wall seconds"
    md = (
        "# DSBP computation time vs number of vehicles\n\n"
        f"Procedural scenarios with {n_obstacles} obstacles, {seeds} seeds per count, "
        f"budget {budget_s:g} s per run; budgets and times in {unit}.\n\n"
        f"Machine at the start: {start}. At the end: {machine_summary()}.\n\n"
        + summary_markdown(rows)
    )
    write_text_atomic(out / "scaling.md", md)
    write_scaling_figure(
        rows, out / "scaling.png", title=f"DSBP on procedural scenarios ({seeds} seeds per count)"
    )
    return md
