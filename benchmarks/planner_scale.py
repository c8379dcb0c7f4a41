"""Benchmark of DSBP against the number of cars: success, time, cost per stage, exponents.

Two series of procedural scenarios (``dsbp_env.procedural_scenario``, routes that conflict near
the centre), ``--seeds`` maps each:

- ``forest``: 10 obstacles, 8 / 12 / 16 cars on a 120 m map (20 cars do not fit there: 150 m);
- ``open``: no obstacles, 20 cars on 150 m and 30 cars on 180 m (the open maps of
  ``dsbp experiments benchmark``).

Each run is DSBP (paper mode, goal policy ``leave``; restarts re-plan the failed car,
``--replan all``: every car) with a wall-clock budget of ``--budget``
seconds (generous by default, since the machine may be shared) and reports its wall time and
its CPU time (``time.process_time``, less sensitive to other processes). Printed per row:
success within the budget, within 5 s of wall time and within 5 s of CPU time (a run that
finished in under 5 s would have finished under a 5 s budget too), median times, the median
seconds of each stage (IRRT paths, X_obs grids, VT timings) and the passes made; then, per
stage, the exponent ``p`` of a least-squares fit ``time ~ N^p`` over the 120 m forests. The
machine line (with its load average) is printed before and after.

``--clock cpu`` makes the planners' clock (``time.perf_counter``) the process CPU time for the
whole run, so budgets and stage times are CPU seconds: on a machine shared with other busy
processes a wall-clock budget measures the load as much as the planner.

    python benchmarks/planner_scale.py [--seeds 10] [--budget 30] [--counts 8 12 16 20]
                                       [--clock wall|cpu] [--replan failed|all]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

import numpy as np

import dsbp_env
from dsbp_env._util.machine_info import machine_summary
from planners import Budget, DSBPPlanner

OPEN_SIZE = {10: 120.0, 20: 150.0, 30: 180.0}  # open-map sides [m] (the benchmark set's)
STAGES = ("paths", "xobs", "vt")


def run_one(
    n: int, n_obstacles: int, size: float, seed: int, budget_s: float, replan: str = "failed"
) -> dict:
    """One DSBP run; its outcome and times."""
    scenario = dsbp_env.procedural_scenario(n, n_obstacles, seed, size)
    cpu0, wall0 = time.process_time(), time.monotonic()
    res = DSBPPlanner.for_scenario(scenario, seed=seed, replan=replan).solve(
        scenario, Budget(max_seconds=budget_s)
    )
    wall = time.monotonic() - wall0
    kind = ""
    if res.failures:
        f = res.failures[0]
        kind = f"{f.stage}/{f.status.value}"
    return {
        "success": res.success,
        "wall": wall,
        "cpu": time.process_time() - cpu0,
        "attempts": res.attempts,
        "failure": kind,
        **res.stage_seconds,
    }


def summary_row(label: str, n: int, runs: list[dict]) -> str:
    """One table row."""
    ok = [r for r in runs if r["success"]]
    wall = np.array([r["wall"] for r in runs])
    cpu = np.array([r["cpu"] for r in runs])
    in5 = sum(r["success"] and r["wall"] <= 5.0 for r in runs)
    in5cpu = sum(r["success"] and r["cpu"] <= 5.0 for r in runs)
    stage = " ".join(f"{np.median([r[s] for r in runs]):6.3f}" for s in STAGES)
    fails = Counter(r["failure"] for r in runs if not r["success"])
    why = ", ".join(f"{k} x{v}" for k, v in fails.most_common()) or "-"
    return (
        f"{label:7s} {n:3d} {len(ok):3d}/{len(runs):<3d} {in5:3d}/{len(runs):<3d} "
        f"{in5cpu:3d}/{len(runs):<3d} {np.median(wall):7.2f} {np.median(cpu):7.2f} "
        f"{stage}  {np.median([r['attempts'] for r in runs]):4.1f}  {why}"
    )


def exponents(series: dict[int, list[dict]]) -> dict[str, float]:
    """Least-squares slope of log(median stage time) on log(N), per stage and in total."""
    ns = np.array(sorted(series), dtype=float)
    out = {}
    for key in (*STAGES, "cpu", "wall"):
        med = np.array([np.median([r[key] for r in series[int(n)]]) for n in ns])
        keep = med > 0
        if keep.sum() >= 2:
            out[key] = float(np.polyfit(np.log(ns[keep]), np.log(med[keep]), 1)[0])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--budget", type=float, default=30.0, help="wall-clock budget per run [s]")
    ap.add_argument(
        "--counts",
        type=int,
        nargs="+",
        default=[8, 12, 16, 20],
        help="car counts of the forest series",
    )
    ap.add_argument(
        "--open-counts",
        type=int,
        nargs="*",
        default=[20, 30],
        help="car counts of the open series (10, 20 or 30)",
    )
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="the planners' clock: wall time or process CPU time",
    )
    ap.add_argument(
        "--replan",
        choices=("failed", "all"),
        default="failed",
        help="what a restart re-plans (DSBPConfig.replan)",
    )
    args = ap.parse_args()
    if args.clock == "cpu":
        time.perf_counter = time.process_time  # budgets and stage times in CPU seconds
    print(f"machine: {machine_summary()}")
    print(
        f"budget {args.budget:g} s ({args.clock} clock) per run, {args.seeds} seeds per row, "
        f"restarts re-plan {args.replan!r}"
    )
    print(
        "series    N  success  <=5s wall <=5s cpu  wall[s]  cpu[s]  paths  xobs   vt     "
        "passes  failures (first)"
    )
    forest: dict[int, list[dict]] = {}
    rows = [("forest", n, 10, 120.0 if n <= 16 else 150.0) for n in args.counts]
    rows += [("open", n, 0, OPEN_SIZE[n]) for n in args.open_counts]
    for label, n, n_obs, size in rows:
        runs = [
            run_one(n, n_obs, size, seed, args.budget, args.replan) for seed in range(args.seeds)
        ]
        if label == "forest" and n <= 16:  # the exponents: one map size
            forest[n] = runs
        print(summary_row(label, n, runs), flush=True)
    if len(forest) >= 2:
        fit = exponents(forest)
        print(
            "exponents (median time ~ N^p, forest series on 120 m): "
            + ", ".join(f"{k} {v:.2f}" for k, v in fit.items())
        )
    print(f"machine: {machine_summary()}")


if __name__ == "__main__":
    main()
