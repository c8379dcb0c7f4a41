"""Experiment 1: IRRT vs RRT on the five road maps (the paper's "Computational time" table).

``dsbp experiments irrt [--seeds N] [--budget S] [--out DIR]`` runs IRRT (K = 4) and RRT (the
same code with K = 1) for seeds ``0..N-1`` on ``open_field``, ``slalom``, ``bug_trap``, ``maze``
and ``corridor``, and writes into DIR (default ``results/irrt``):

- ``runs.csv``: one row per run (map, planner, seed, status, seconds, iterations, nodes,
  path length, path duration);
- ``summary.csv`` / ``summary.md``: per map and planner the success rate and the median and
  inter-quartile range (IQR, 25th-75th percentile) of planning time and path length, time over
  all runs (a failure counts with its full budget) and length over successful runs, plus the
  IRRT/RRT ratio of median times;
- ``distributions.png`` (box plots) and ``examples.png`` (seed 0 trees and paths).

The distance field of each map is built once before the timed runs (its build time is
reported separately), as every planner and vehicle of a map shares it. A few extra runs of the
literal reading of the paper (every member integrated for one horizon, no frontier matching:
``IRRT-literal``) with a short budget show why that reading is not used.
"""

from __future__ import annotations

import csv
import io
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

import dsbp_env
from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.machine_info import machine_summary
from dsbp_env._util.progress import progress_bar
from planners.figures.irrt_figures import plot_distributions, plot_examples
from planners.problem import PlanningProblem
from planners.result import Budget
from planners.rrt import IRRTPlanner, RRTPlanner
from planners.space import PlanningSpace

ROAD_MAPS: tuple[str, ...] = ("open_field", "slalom", "bug_trap", "maze", "corridor")
FIELDS = (
    "map",
    "planner",
    "seed",
    "status",
    "success",
    "seconds",
    "iterations",
    "nodes",
    "path_length_m",
    "duration_s",
)


def _csv_text(rows: Sequence[dict[str, object]], fields: Sequence[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row[k] for k in fields})
    return buf.getvalue()


def run_study(
    maps: Sequence[str] = ROAD_MAPS,
    seeds: int = 30,
    budget_s: float = 5.0,
    k: int = 4,
    literal_seeds: int = 5,
    literal_budget_s: float = 1.0,
    progress: bool = True,
) -> tuple[list[dict[str, object]], dict[str, float], dict[tuple[str, str], object], dict]:
    """Run every (map, planner, seed): runs, field build times, seed-0 results, scenarios."""

    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"seeds must be an int >= 1, got {seeds!r}")
    if not (isinstance(budget_s, int | float) and np.isfinite(budget_s) and budget_s > 0):
        raise ValueError(f"budget_s must be > 0 seconds, got {budget_s!r}")
    factories: dict[str, Callable[[PlanningSpace, int], IRRTPlanner]] = {
        "IRRT": lambda sp, s: IRRTPlanner(sp, {"k": k}, seed=s),
        "RRT": lambda sp, s: RRTPlanner(sp, seed=s),
        "IRRT-literal": lambda sp, s: IRRTPlanner(sp, {"k": k, "match_frontier": False}, seed=s),
    }
    jobs = [(m, p, s) for m in maps for p in ("IRRT", "RRT") for s in range(seeds)]
    jobs += [(m, "IRRT-literal", s) for m in maps for s in range(literal_seeds)]
    scenarios, problems, spaces, build = {}, {}, {}, {}
    for m in maps:
        scenarios[m] = dsbp_env.load_scenario(m)
        problems[m] = PlanningProblem.from_scenario(scenarios[m], 0)
        t0 = time.perf_counter()
        spaces[m] = PlanningSpace.from_scenario(scenarios[m], 0)
        _ = spaces[m].checker.field  # builds and caches the whole field (connectivity proof)
        build[m] = time.perf_counter() - t0
    bar = progress_bar(len(jobs), "irrt study", enabled=progress)
    runs: list[dict[str, object]] = []
    examples: dict[tuple[str, str], object] = {}
    try:
        for m, planner, seed in jobs:
            limit = literal_budget_s if planner == "IRRT-literal" else budget_s
            res = factories[planner](spaces[m], seed).solve(problems[m], Budget(max_seconds=limit))
            runs.append(
                {
                    "map": m,
                    "planner": planner,
                    "seed": seed,
                    "status": res.status.name,
                    "success": bool(res.success),
                    "seconds": round(res.stats.seconds, 5),
                    "iterations": res.stats.iterations,
                    "nodes": res.stats.nodes,
                    "path_length_m": round(res.path.length, 3) if res.success else "",
                    "duration_s": round(res.path.duration, 3) if res.success else "",
                }
            )
            if seed == 0:
                examples[(planner, m)] = res
            bar.update(1)
    finally:
        bar.close()
    return runs, build, examples, scenarios


def summarize(runs: Sequence[dict[str, object]]) -> list[dict[str, object]]:
    """Per (map, planner): n, success rate, median/IQR of time (all runs) and length (successes)."""
    keys = list(dict.fromkeys((r["map"], r["planner"]) for r in runs))
    out = []
    for m, p in keys:
        sel = [r for r in runs if r["map"] == m and r["planner"] == p]
        t = np.array([float(r["seconds"]) for r in sel])  # type: ignore[arg-type]
        lengths = np.array(
            [
                float(r["path_length_m"])
                for r in sel  # type: ignore[arg-type]
                if r["success"]
            ]
        )
        q = np.percentile(t, [25, 50, 75])
        lq = np.percentile(lengths, [25, 50, 75]) if lengths.size else np.full(3, np.nan)
        out.append(
            {
                "map": m,
                "planner": p,
                "runs": len(sel),
                "success_rate": round(float(np.mean([bool(r["success"]) for r in sel])), 3),
                "time_median_s": round(float(q[1]), 4),
                "time_q25_s": round(float(q[0]), 4),
                "time_q75_s": round(float(q[2]), 4),
                "length_median_m": round(float(lq[1]), 2),
                "length_q25_m": round(float(lq[0]), 2),
                "length_q75_m": round(float(lq[2]), 2),
            }
        )
    return out


def markdown_table(
    summary: Sequence[dict[str, object]], build: dict[str, float], budget_s: float, machine: str
) -> str:
    """The README table: IRRT next to RRT per map, with the time ratio."""
    lines = [
        f"IRRT (K = 4) vs RRT (K = 1), budget {budget_s:g} s per run. Time: median "
        "[IQR] over all runs (a failure counts its full budget); length: median [IQR] over "
        "successful runs.",
        "",
        "| map | planner | runs | success | time [s] | path length [m] | IRRT/RRT time |",
        "|---|---|---:|---:|---|---|---:|",
    ]
    by = {(s["map"], s["planner"]): s for s in summary}
    for m in dict.fromkeys(s["map"] for s in summary):
        rrt = by.get((m, "RRT"))
        for p in ("IRRT", "RRT", "IRRT-literal"):
            s = by.get((m, p))
            if s is None:
                continue
            ratio = ""
            if p == "IRRT" and rrt is not None and float(rrt["time_median_s"]) > 0:
                ratio = f"{float(s['time_median_s']) / float(rrt['time_median_s']):.2f}"
            length = (
                "–"
                if np.isnan(float(s["length_median_m"]))
                else f"{s['length_median_m']:.1f} [{s['length_q25_m']:.1f}, "
                f"{s['length_q75_m']:.1f}]"
            )
            lines.append(
                f"| {m} | {p} | {s['runs']} | {100 * float(s['success_rate']):.0f} % | "
                f"{s['time_median_s']:.3f} [{s['time_q25_s']:.3f}, {s['time_q75_s']:.3f}] | "
                f"{length} | {ratio} |"
            )
    lines += [
        "",
        "Distance-field build (once per map, shared, not in the times above): "
        + ", ".join(f"{m} {t:.2f} s" for m, t in build.items())
        + ".",
        "",
        f"Machine: {machine}.",
        "",
    ]
    return "\n".join(lines)


def write_irrt_study(
    out: str | os.PathLike[str],
    maps: Sequence[str] = ROAD_MAPS,
    seeds: int = 30,
    budget_s: float = 5.0,
    literal_seeds: int = 5,
    progress: bool = True,
) -> str:
    """Run the study and write ``runs.csv``, ``summary.csv``, ``summary.md``,
    ``distributions.png`` and ``examples.png`` into ``out``; returns the markdown."""
    out = Path(out)
    maps = tuple(maps) if maps else ROAD_MAPS
    runs, build, examples, scenarios = run_study(
        maps, seeds, budget_s, literal_seeds=literal_seeds, progress=progress
    )
    summary = summarize(runs)
    machine = machine_summary()
    write_text_atomic(out / "runs.csv", _csv_text(runs, FIELDS))
    write_text_atomic(out / "summary.csv", _csv_text(summary, list(summary[0])))
    md = markdown_table(summary, build, budget_s, machine)
    write_text_atomic(out / "summary.md", md)
    plot_distributions(runs, maps, ("IRRT", "RRT"), out / "distributions.png")
    plot_examples(scenarios, examples, ("IRRT", "RRT"), out / "examples.png")  # type: ignore[arg-type]
    return md
