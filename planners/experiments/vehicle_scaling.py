"""``dsbp experiments scaling``: DSBP computation time vs number of vehicles, IRRT vs RRT.

The paper's time figure: for 1..8 cars on procedural scenarios
(``dsbp_env.procedural_scenario(n, n_obstacles, seed)``, routes that conflict near the map
centre), DSBP is run with IRRT paths and with RRT paths (same VT, same seeds, same budget).
Writes ``scaling_runs.csv``, ``scaling.md`` and ``scaling.png`` under ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.progress import progress_bar
from dsbp_env.cli_types import float_in, int_in

FIELDS = ("n_vehicles", "seed", "planner", "success", "status", "seconds", "irrt_s", "xobs_s",
          "vt_s", "max_maneuver_s", "failure")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp experiments scaling``."""
    p = sub.add_parser("scaling", help="DSBP time vs number of vehicles (IRRT vs RRT)")
    p.add_argument("--max-vehicles", type=int_in(1, 64), default=8,
                   help="largest number of cars (8)")
    p.add_argument("--seeds", type=int_in(1, 10_000), default=10,
                   help="scenarios per vehicle count (10)")
    p.add_argument("--obstacles", type=int_in(0, 1000), default=10,
                   help="obstacles per scenario (10)")
    p.add_argument("--budget", type=float_in(0.0, 3600.0, low_open=True), default=5.0,
                   help="DSBP budget per run [s] (5)")
    p.add_argument("--out", default="results/scaling", help="output folder")
    p.set_defaults(func=run)


def run_scaling(max_vehicles: int = 8, seeds: int = 10, n_obstacles: int = 10,
                budget_s: float = 5.0, planners: Sequence[str] = ("irrt", "rrt"),
                progress: bool = True) -> list[dict[str, Any]]:
    """Run the study; one row per (vehicle count, seed, planner)."""
    import dsbp_env
    from planners.dsbp import DSBPPlanner
    from planners.result import Budget

    if max_vehicles < 1 or seeds < 1 or n_obstacles < 0 or budget_s <= 0:
        raise ValueError("need --max-vehicles >= 1, --seeds >= 1, --obstacles >= 0, --budget > 0")
    jobs = [(n, s, p) for n in range(1, max_vehicles + 1) for s in range(seeds) for p in planners]
    bar = progress_bar(len(jobs), "scaling", enabled=progress)
    rows = []
    scenarios: dict[tuple[int, int], Any] = {}
    for n, seed, planner in jobs:
        key = (n, seed)
        if key not in scenarios:
            scenarios[key] = dsbp_env.procedural_scenario(n, n_obstacles, seed)
        res = DSBPPlanner.for_scenario(scenarios[key], seed=seed, path_planner=planner).solve(
            scenarios[key], Budget(max_seconds=budget_s))
        ends = [tr.t_end for tr in res.trajectories if tr is not None]
        rows.append({
            "n_vehicles": n, "seed": seed, "planner": planner, "success": res.success,
            "status": res.status.value, "seconds": res.seconds,
            "irrt_s": res.stage_seconds["irrt"], "xobs_s": res.stage_seconds["xobs"],
            "vt_s": res.stage_seconds["vt"],
            "max_maneuver_s": max(ends) if ends and res.success else float("nan"),
            "failure": str(res.failures[0]) if res.failures else "",
        })
        bar.update(1)
    bar.close()
    return rows


def summary_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown table: per vehicle count and planner, time median [IQR], stages, success."""
    lines = ["| vehicles | path planner | total time median [IQR] (s) | IRRT/RRT stage (s) | "
             "X_obs (s) | VT (s) | success |",
             "|---:|---|---|---:|---:|---:|---:|"]
    ns = sorted({r["n_vehicles"] for r in rows})
    for n in ns:
        for planner in sorted({r["planner"] for r in rows}):
            sel = [r for r in rows if r["n_vehicles"] == n and r["planner"] == planner]
            if not sel:
                continue
            t = np.array([r["seconds"] for r in sel])
            q1, q3 = np.percentile(t, [25, 75])
            stage = {k: np.median([r[k] for r in sel]) for k in ("irrt_s", "xobs_s", "vt_s")}
            succ = 100.0 * np.mean([r["success"] for r in sel])
            lines.append(f"| {n} | {planner.upper()} | {np.median(t):.3f} [{q1:.3f}, {q3:.3f}] "
                         f"| {stage['irrt_s']:.3f} | {stage['xobs_s']:.4f} | {stage['vt_s']:.4f} "
                         f"| {succ:.0f} % ({len(sel)}) |")
    return "\n".join(lines) + "\n"


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Write the rows as CSV (atomic)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS)
    w.writeheader()
    w.writerows(rows)
    write_text_atomic(path, buf.getvalue())


def run(args: argparse.Namespace) -> int:
    """Execute ``dsbp experiments scaling``."""
    from planners.figures.scaling import write_scaling_figure

    rows = run_scaling(args.max_vehicles, args.seeds, args.obstacles, args.budget)
    out = Path(args.out)
    write_csv(rows, out / "scaling_runs.csv")
    md = ("# DSBP computation time vs number of vehicles\n\n"
          f"Procedural scenarios with {args.obstacles} obstacles, {args.seeds} seeds per count, "
          f"budget {args.budget:g} s per run.\n\n" + summary_markdown(rows))
    write_text_atomic(out / "scaling.md", md)
    write_scaling_figure(rows, out / "scaling.png",
                         title=f"DSBP on procedural scenarios ({args.seeds} seeds per count)")
    print(md)
    print(f"wrote {out / 'scaling_runs.csv'}, {out / 'scaling.md'}, {out / 'scaling.png'}")
    return 0
