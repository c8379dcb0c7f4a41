"""Benchmark of budget accuracy on large maps: wall time of IRRT and DSBP against the budget.

Square maps of 100, 300, 700 and 1000 m with ten long walls; one car (IRRT) or four cars
(DSBP) crossing the map; budgets 0.1, 0.5 and 2 s; goal radius 5 m and 600 m. Each run is in a
fresh process state for its world (the field caches are cleared first), so set-up is included.
Prints the wall time over the budget (median and worst of ``--repeats`` runs) and the peak RSS.

    python benchmarks/planning_budget.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from dsbp_env._util.machine_info import machine_summary
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from planners import Budget, DSBPPlanner, IRRTPlanner, PlanningProblem, PlanningSpace
from planners import distance_field as df


def _walls(side: float) -> tuple:
    step = side / 12
    return tuple(((step * (i + 1), 0.15 * side), (step * (i + 1) + 2.0, 0.15 * side),
                  (step * (i + 1) + 2.0, 0.85 * side), (step * (i + 1), 0.85 * side))
                 for i in range(10))


def _scenario(side: float, goal_radius: float) -> Scenario:
    cars = tuple(VehicleSpec(start=(4.0, 10.0 + 10 * i, 0.0), goal=(side - 20, side - 20 - 10 * i),
                             goal_radius=goal_radius, priority=i) for i in range(4))
    return Scenario(name=f"walls_{side:g}", bounds=(0.0, 0.0, side, side), obstacles=_walls(side),
                    vehicles=cars)


def _clear_caches() -> None:
    df._WHOLE_CACHE.clear()
    df._TILED_CACHE.clear()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sides", type=float, nargs="+", default=[100.0, 300.0, 700.0, 1000.0])
    ap.add_argument("--goal-radii", type=float, nargs="+", default=[5.0, 600.0])
    args = ap.parse_args()
    print(f"machine: {machine_summary()}")
    print("planner  map[m]  goal_r[m]  budget[s]  wall/budget median  worst")
    for side in args.sides:
        for goal_r in args.goal_radii:
            sc = _scenario(side, goal_r)
            for budget_s in (0.1, 0.5, 2.0):
                for name in ("IRRT", "DSBP"):
                    ratios = []
                    for rep in range(args.repeats):
                        _clear_caches()
                        t0 = time.perf_counter()
                        if name == "IRRT":
                            IRRTPlanner(PlanningSpace.from_scenario(sc), seed=rep).solve(
                                PlanningProblem.from_scenario(sc, 0),
                                                        Budget(max_seconds=budget_s))
                        else:
                            DSBPPlanner.for_scenario(sc, seed=rep).solve(
                                sc, Budget(max_seconds=budget_s))
                        ratios.append((time.perf_counter() - t0) / budget_s)
                    print(f"{name:7s} {side:7.0f} {goal_r:9.0f} {budget_s:9.1f}  "
                          f"{np.median(ratios):18.3f}  {max(ratios):5.3f}", flush=True)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS: {rss:.0f} MB")


if __name__ == "__main__":
    main()
