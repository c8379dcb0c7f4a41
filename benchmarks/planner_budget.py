"""Benchmark of budget accuracy: wall time of IRRT and DSBP against their budget, set-up included.

Square maps of 100, 300, 700 and 1000 m with ten long walls; one car (IRRT) or four cars
(DSBP) crossing the map; budgets 0.1, 0.5 and 2 s; goal radii 5 m, 600 m and 1e6 m (the
reachability check must clip its grid to the map). Every run starts with empty distance-field
caches, so the set-up (the lazily tiled field, the goal check, the connectivity proof when
affordable) is inside the measured time; compiled kernels (IRRT, X_obs, VT, its DP) are loaded
once by warm-up runs first (a one-off cost of the process, printed). Run ``r`` of a row has
seed ``r``. Prints wall time over budget (median and worst of ``--repeats`` runs), the worst CPU
time over budget, whether the worst is within 10 % (on the planners' clock), and the process's
peak RSS so far, how many DSBP runs reached the timing stage (X_obs and VT: the phase that
overran the 2 s budgets before it checked the deadline), with the machine line (and its load
average) before and after. ``--clock cpu`` makes the planners' clock (``time.perf_counter``) the
process CPU time: on a shared machine a wall-clock budget also measures the waiting for a core.

    python benchmarks/planner_budget.py [--repeats 3] [--sides 100 1000] [--goal-radii 5 1e6]
                                        [--budgets 0.1 2] [--clock wall|cpu]
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from dsbp_env import procedural_scenario
from dsbp_env._util.machine_info import machine_summary
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from planners import Budget, DSBPConfig, DSBPPlanner, IRRTPlanner, PlanningProblem, PlanningSpace
from planners import distance_field as df
from planners.vt import VTConfig

BUDGETS = (0.1, 0.5, 2.0)  # [s]


def _walls(side: float) -> tuple:
    step = side / 12
    return tuple(
        (
            (step * (i + 1), 0.15 * side),
            (step * (i + 1) + 2.0, 0.15 * side),
            (step * (i + 1) + 2.0, 0.85 * side),
            (step * (i + 1), 0.85 * side),
        )
        for i in range(10)
    )


def _scenario(side: float, goal_radius: float) -> Scenario:
    cars = tuple(
        VehicleSpec(
            start=(4.0, 10.0 + 10 * i, 0.0),
            goal=(side - 20, side - 20 - 10 * i),
            goal_radius=goal_radius,
            priority=i,
        )
        for i in range(4)
    )
    return Scenario(
        name=f"walls_{side:g}", bounds=(0.0, 0.0, side, side), obstacles=_walls(side), vehicles=cars
    )


def _clear_caches() -> None:
    df._WHOLE_CACHE.clear()
    df._TILED_CACHE.clear()


def _run(name: str, sc: Scenario, budget_s: float, seed: int) -> tuple[float, float, bool]:
    """Wall and CPU time [s] of one run from empty caches, and whether DSBP reached its timing
    stage (X_obs begun for some car)."""
    _clear_caches()
    t0, c0 = time.monotonic(), time.process_time()
    timed = False
    if name == "IRRT":
        IRRTPlanner(PlanningSpace.from_scenario(sc), seed=seed).solve(
            PlanningProblem.from_scenario(sc, 0), Budget(max_seconds=budget_s)
        )
    else:
        res = DSBPPlanner.for_scenario(sc, seed=seed).solve(sc, Budget(max_seconds=budget_s))
        timed = res.stage_seconds["xobs"] > 0.0
    return time.monotonic() - t0, time.process_time() - c0, timed


def _warm_up() -> tuple[float, float]:
    """Wall and CPU time [s] of the warm-up: DSBP on the 100 m map (0.5 s budget), then on a
    small two-car map, once as is and once with VT's whole DP (every kernel a run can use)."""
    t0, c0 = time.monotonic(), time.process_time()
    _run("DSBP", _scenario(100.0, 5.0), 0.5, 0)
    small = procedural_scenario(2, 3, 0, 50.0)
    for cfg in (DSBPConfig(), DSBPConfig(vt=VTConfig(dp_fallback=True, feasibility_check_after=1))):
        DSBPPlanner.for_scenario(small, cfg, seed=0).solve(small, Budget(max_seconds=5.0))
    return time.monotonic() - t0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sides", type=float, nargs="+", default=[100.0, 300.0, 700.0, 1000.0])
    ap.add_argument("--goal-radii", type=float, nargs="+", default=[5.0, 600.0, 1e6])
    ap.add_argument("--budgets", type=float, nargs="+", default=list(BUDGETS))
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="the planners' clock: wall time, or process CPU time (shared machines)",
    )
    args = ap.parse_args()
    if args.clock == "cpu":
        time.perf_counter = time.process_time  # budgets in CPU seconds
    print(f"machine: {machine_summary()}")
    wall, cpu = _warm_up()
    print(
        f"warm-up (first DSBP calls of the process; load the compiled kernels of IRRT, X_obs, "
        f"VT and its DP once): wall {wall:.2f} s, CPU {cpu:.2f} s"
    )
    print(f"budgets on the {args.clock} clock; ratios of the worst run over the budget")
    print(
        "planner  map[m]  goal_r[m]  budget[s]  wall/budget median  worst  cpu/budget worst  "
        "<=1.1  RSS[MB]  timed"
    )
    worst_all = 0.0
    for side in args.sides:
        for goal_r in args.goal_radii:
            sc = _scenario(side, goal_r)
            for budget_s in args.budgets:
                for name in ("IRRT", "DSBP"):
                    runs = np.array([_run(name, sc, budget_s, rep) for rep in range(args.repeats)])
                    times = runs[:, :2] / budget_s
                    timed = f"{int(runs[:, 2].sum())}/{args.repeats}" if name == "DSBP" else "-"
                    on_clock = times[:, 1] if args.clock == "cpu" else times[:, 0]
                    worst_all = max(worst_all, float(on_clock.max()))
                    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
                    print(
                        f"{name:7s} {side:7.0f} {goal_r:9.3g} {budget_s:9.1f}  "
                        f"{np.median(times[:, 0]):18.3f}  {times[:, 0].max():5.3f}  "
                        f"{times[:, 1].max():16.3f}  "
                        f"{'yes' if on_clock.max() <= 1.1 else 'NO':>5s}  {rss:7.0f}  {timed:>5s}",
                        flush=True,
                    )
    print(f"worst {args.clock} time / budget over all runs: {worst_all:.3f}")
    print(f"machine: {machine_summary()}")


if __name__ == "__main__":
    main()
