"""Benchmark of DSBP planning: total and per-stage time, iterations/s, VT quality, success.

- DSBP on ``obstacle_rich`` and ``narrow_passage``: median total planning time (wall clock and
  CPU time of this process, since the machine may be shared), per stage (IRRT, X_obs, VT),
  IRRT and VT iterations per second, and VT's arrival time over the exact DP optimum on the
  same lattice (median, 90th percentile, worst).
- Success within a 5 s budget over ``--seeds`` seeds (default 100) on every built-in scenario.

Runs on one core (BLAS threads pinned to 1). ``--clock cpu`` makes the planners' clock
(``time.perf_counter``: budgets and stage times) the process CPU time, for a machine shared
with other jobs; the wall and CPU totals are measured apart either way. Prints and writes the
machine line (and its load average) before and after. Writes ``results/dsbp/planning.md``.

    python benchmarks/planning.py [--seeds 100] [--budget 5] [--clock wall|cpu]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import dsbp_env  # noqa: E402
from dsbp_env._util.atomic_io import write_text_atomic  # noqa: E402
from dsbp_env._util.machine_info import machine_summary  # noqa: E402
from planners.dp_timing import earliest_arrival  # noqa: E402
from planners.dsbp import DSBPPlanner  # noqa: E402
from planners.result import Budget  # noqa: E402
from planners.separation import min_separation  # noqa: E402

TIMED = ("obstacle_rich", "narrow_passage")
PAPER_COMPUTATION = {"obstacle_rich": 10.0, "narrow_passage": 11.0}  # [s]


def run_scenario(name: str, seeds: int, budget_s: float) -> list[dict[str, float]]:
    """DSBP over seeds 0..seeds-1; one record per run."""
    sc = dsbp_env.load_scenario(name)
    rows = []
    for seed in range(seeds):
        w0, c0 = time.monotonic(), time.process_time()
        res = DSBPPlanner.for_scenario(sc, seed=seed).solve(sc, Budget(max_seconds=budget_s))
        cpu = time.process_time() - c0
        row = {
            "success": float(res.success),
            "wall": time.monotonic() - w0,
            "cpu": cpu,
            **{k: v for k, v in res.stage_seconds.items()},
        }
        irrt_it = sum(
            p.path_result.stats.iterations for p in res.plans if p.path_result is not None
        )
        vt_it = sum(p.vt_result.stats.iterations for p in res.plans if p.vt_result is not None)
        row["irrt_iter"], row["vt_iter"] = float(irrt_it), float(vt_it)
        if res.success:
            ratios = [
                p.vt_result.arrival_time / earliest_arrival(p.vt_result.lattice).arrival_time
                for p in res.plans
                if p.vt_result is not None
            ]
            row["ratio"] = float(np.max(ratios)) if ratios else float("nan")
            row["maneuver"] = max(tr.t_end for tr in res.trajectories)
            row["sep"] = min_separation(res.trajectories) if sc.n_vehicles > 1 else np.inf
        rows.append(row)
    return rows


def _med(rows: list[dict[str, float]], key: str) -> float:
    vals = [r[key] for r in rows if key in r and np.isfinite(r[key])]
    return float(np.median(vals)) if vals else float("nan")


def main() -> int:
    """Run the benchmark and print/write the tables."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--budget", type=float, default=5.0)
    ap.add_argument("--out", default="results/dsbp")
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="the planners' clock (budgets, stage times): wall time, or process CPU time",
    )
    args = ap.parse_args()
    if args.clock == "cpu":
        time.perf_counter = time.process_time
    info = machine_summary()
    print(f"machine: {info}", flush=True)
    results = {}
    for name in dsbp_env.BUILTIN_SCENARIOS:
        t0 = time.monotonic()
        results[name] = run_scenario(name, args.seeds, args.budget)
        print(f"  {name}: {args.seeds} runs in {time.monotonic() - t0:.1f} s", flush=True)
    end = machine_summary()
    print(f"machine: {end}", flush=True)
    lines = [
        f"    python benchmarks/planning.py --seeds {args.seeds} --budget {args.budget:g} "
        f"--clock {args.clock}",
        "",
        f"Machine at the start: {info}. At the end: {end}. One core (BLAS threads 1), "
        f"{args.seeds} seeds per scenario, budget {args.budget:g} s on the {args.clock} clock "
        f"(the planners' clock: budgets and the IRRT, X_obs and VT stage times).",
        "",
        "| scenario | total median wall (s) | total median CPU (s) | IRRT (s) | X_obs (s) "
        "| VT (s) | IRRT iter/s | VT iter/s | VT / DP arrival median (p90, max) | "
        "maneuver median (s) | paper computation (s) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|",
    ]
    for name in TIMED:
        rows = results[name]
        irrt_rate = sum(r["irrt_iter"] for r in rows) / max(sum(r["paths"] for r in rows), 1e-9)
        vt_rate = sum(r["vt_iter"] for r in rows) / max(sum(r["vt"] for r in rows), 1e-9)
        ratios = np.array([r["ratio"] for r in rows if "ratio" in r])
        lines.append(
            f"| {name} | {_med(rows, 'wall'):.3f} | {_med(rows, 'cpu'):.3f} | "
            f"{_med(rows, 'paths'):.3f} | {_med(rows, 'xobs'):.4f} | {_med(rows, 'vt'):.4f} | "
            f"{irrt_rate:,.0f} | {vt_rate:,.0f} | {np.median(ratios):.3f} "
            f"({np.percentile(ratios, 90):.3f}, {np.max(ratios):.3f}) | "
            f"{_med(rows, 'maneuver'):.2f} | {PAPER_COMPUTATION[name]:g} |"
        )
    lines += [
        "",
        "| scenario | vehicles | success within budget | total median wall (s) | "
        "worst wall (s) | total median CPU (s) | worst CPU (s) | least separation (m) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, rows in results.items():
        n = dsbp_env.load_scenario(name).n_vehicles
        succ = 100.0 * np.mean([r["success"] for r in rows])
        seps = [r["sep"] for r in rows if "sep" in r and np.isfinite(r["sep"])]
        sep = f"{min(seps):.2f}" if seps else "n/a"
        lines.append(
            f"| {name} | {n} | {succ:.0f} % | {_med(rows, 'wall'):.3f} | "
            f"{max(r['wall'] for r in rows):.3f} | {_med(rows, 'cpu'):.3f} | "
            f"{max(r['cpu'] for r in rows):.3f} | {sep} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    out = Path(args.out)
    write_text_atomic(out / "planning.md", "# DSBP planning benchmark\n\n" + text)
    print(f"wrote {out / 'planning.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
