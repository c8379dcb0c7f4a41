"""IRRT and RRT against OMPL's kinodynamic planners on the five road maps, in the same run.

OMPL (``pip install ompl==2.0.1``) plans with OUR dynamics as its state propagator (the
dynamic bicycle model, rk4, one ``integrate`` call per 0.1 s propagation step, constant v_x,
yaw wrapped inside the propagator) and OUR ``DistanceFieldChecker`` as a Python validity
callable, so only the algorithm differs. The state space is R^5 = (X, Y, theta, v_y, r) with
v_x held at the scenario speed, the control is the steering angle in [-max_steer, max_steer],
control durations are 1..10 steps of 0.1 s (our horizon is 1 s), and the goal region is the
scenario's goal disc on (X, Y). KPIECE1 and EST use an (X, Y) grid projection of 2.5 m cells;
oc.RRT uses goal bias 0.2 like ours. (oc.SST has no constructor in 2.0.1.)

Differences that favour OMPL: it checks states only at the 0.1 s propagation steps; our
planners also check 3 interpolated poses per step, inflated for the swept motion.
OMPL's random seed is not settable from its 2.0.1 Python bindings, so its runs are
independent repetitions; ours use seeds 0..N-1.

Prints, per map and planner: success rate, median time to the first solution (all runs, a
failure counted at its budget), median path length in metres (``PathControl.length()`` is in
seconds, so the length is summed from the interpolated states), and the time ratio to IRRT,
with the machine line (and its load average) before and after. ``--clock cpu`` measures every
planner, and bounds its budget, in process CPU seconds (ours: the planners' clock
``time.perf_counter`` becomes ``time.process_time``; OMPL: a termination condition on the same
clock instead of its wall-clock timer), for a machine shared with other jobs.
Writes ``results/irrt_ompl/summary.md`` and ``runs.csv``.

    .venv/bin/python benchmarks/planning_irrt_vs_ompl.py [--seeds 10] [--budget 5] [--clock cpu]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

import dsbp_env
from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.machine_info import machine_summary
from dsbp_env.integrators import integrate
from planners import (
    Budget,
    DistanceFieldChecker,
    IRRTPlanner,
    PlanningProblem,
    PlanningSpace,
    RRTPlanner,
)
from planners.experiments.irrt_study import ROAD_MAPS, _csv_text

DT = 0.1  # propagation step [s]
MAX_STEPS = 10  # longest control duration (1 s, our horizon)


def ompl_solve(
    planner_name: str,
    problem: PlanningProblem,
    checker: DistanceFieldChecker,
    budget_s: float,
    cpu: bool = False,
) -> dict[str, object]:
    """One OMPL run: time to first solution, exact or not, path length [m]."""
    from ompl import base as ob
    from ompl import control as oc

    params, v = checker.params, problem.speed
    space = ob.RealVectorStateSpace(5)
    bounds = ob.RealVectorBounds(5)
    x0, y0, x1, y1 = checker.bounds
    for i, (lo, hi) in enumerate(
        [(x0, x1), (y0, y1), (-math.pi, math.pi), (-10.0, 10.0), (-5.0, 5.0)]
    ):
        bounds.setLow(i, lo)
        bounds.setHigh(i, hi)
    space.setBounds(bounds)
    cspace = oc.RealVectorControlSpace(space, 1)
    cb = ob.RealVectorBounds(1)
    cb.setLow(-params.max_steer)
    cb.setHigh(params.max_steer)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)

    def valid(s: object) -> bool:
        pose = np.array([[s[0], s[1], s[2]]])  # type: ignore[index]
        return bool(checker.is_valid(pose)[0]) and abs(s[3]) < 10 and abs(s[4]) < 5  # type: ignore[index]

    def propagate(start: object, control: object, duration: float, result: object) -> None:
        x = np.array([[start[0], start[1], start[2], v, start[3], start[4]]])  # type: ignore[index]
        steps = max(round(duration / DT), 1)
        y = integrate("rk4", x, control[0], duration / steps, steps, params=params)[0]  # type: ignore[index]
        result[0] = y[0]  # type: ignore[index]
        result[1] = y[1]  # type: ignore[index]
        result[2] = (y[2] + math.pi) % (2 * math.pi) - math.pi  # type: ignore[index]
        result[3] = y[4]  # type: ignore[index]
        result[4] = y[5]  # type: ignore[index]

    ss.setStateValidityChecker(valid)
    ss.setStatePropagator(propagate)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(DT)
    si.setMinMaxControlDuration(1, MAX_STEPS)
    gx, gy = (float(c) for c in problem.goal)

    class DiscGoal(ob.GoalRegion):
        def __init__(self, si: object) -> None:
            super().__init__(si)
            self.setThreshold(problem.goal_radius)

        def distanceGoal(self, s: object) -> float:
            return math.hypot(s[0] - gx, s[1] - gy)  # type: ignore[index]

    start = space.allocState()
    for i, val in enumerate((problem.start[0], problem.start[1], problem.start[2], 0.0, 0.0)):
        start[i] = float(val)
    ss.addStartState(start)
    ss.setGoal(DiscGoal(si))
    if planner_name in ("KPIECE1", "EST"):
        space.registerDefaultProjection(
            ob.RealVectorOrthogonalProjectionEvaluator(space, [2.5, 2.5], [0, 1])
        )
    planner = getattr(oc, planner_name)(si)
    if planner_name == "RRT":
        planner.setGoalBias(0.2)
    ss.setPlanner(planner)
    t0 = time.perf_counter()
    if cpu:  # OMPL's own timer is the wall clock: stop it on the CPU clock instead
        ss.solve(ob.PlannerTerminationCondition(lambda: time.perf_counter() - t0 >= budget_s))
    else:
        ss.solve(budget_s)
    seconds = time.perf_counter() - t0
    exact = bool(ss.haveExactSolutionPath())
    length = float("nan")
    if exact:
        path = ss.getSolutionPath()
        path.interpolate()
        geo = path.asGeometric()
        pts = np.array(
            [[geo.getState(i)[0], geo.getState(i)[1]] for i in range(geo.getStateCount())]
        )
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return {
        "success": exact,
        "seconds": min(seconds, budget_s) if exact else budget_s,
        "path_length_m": length,
    }


def ours_solve(
    name: str, seed: int, problem: PlanningProblem, space: PlanningSpace, budget_s: float
) -> dict[str, object]:
    """One run of our IRRT or RRT."""
    cls = IRRTPlanner if name == "IRRT" else RRTPlanner
    planner = cls(space, seed=seed)
    res = planner.solve(problem, Budget(max_seconds=budget_s))
    return {
        "success": res.success,
        "seconds": res.stats.seconds if res.success else budget_s,
        "path_length_m": res.path.length if res.success else float("nan"),
    }


def main(argv: list[str] | None = None) -> int:
    """Run every planner on every map and print/write the comparison table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="runs per map and planner")
    ap.add_argument("--budget", type=float, default=5.0, help="seconds per run")
    ap.add_argument("--maps", nargs="*", default=list(ROAD_MAPS), choices=ROAD_MAPS)
    ap.add_argument("--out", default="results/irrt_ompl")
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="every planner's clock and budget: wall time, or process CPU time (shared machines)",
    )
    args = ap.parse_args(argv)
    try:
        import ompl
        from ompl import util as ou
    except ImportError:
        print("OMPL is not installed: .venv/bin/pip install ompl==2.0.1", file=sys.stderr)
        return 1
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    if args.clock == "cpu":
        time.perf_counter = time.process_time  # ours and OMPL's budgets in CPU seconds
    libraries = {"OMPL": getattr(ompl, "__version__", "2.0.1")}
    machine = machine_summary(libraries)
    print(f"machine: {machine}")
    print(f"times and budgets on the {args.clock} clock")
    planners = ("IRRT", "RRT", "oc.RRT", "oc.KPIECE1", "oc.EST")
    runs: list[dict[str, object]] = []
    for m in args.maps:
        problem = PlanningProblem.from_scenario(dsbp_env.load_scenario(m), 0)
        space = PlanningSpace.from_scenario(dsbp_env.load_scenario(m), 0)
        checker = space.checker
        _ = checker.field  # builds and caches the whole field before timing
        for name in planners:
            for seed in range(args.seeds):
                if name.startswith("oc."):
                    row = ompl_solve(name[3:], problem, checker, args.budget, args.clock == "cpu")
                else:
                    row = ours_solve(name, seed, problem, space, args.budget)
                runs.append({"map": m, "planner": name, "seed": seed, **row})
            sel = [r for r in runs if r["map"] == m and r["planner"] == name]
            print(
                f"  {m:10s} {name:11s} success {np.mean([r['success'] for r in sel]):.0%} "
                f"median {np.median([r['seconds'] for r in sel]):.3f} s",
                flush=True,
            )
    unit = "CPU seconds" if args.clock == "cpu" else "wall seconds"
    lines = [
        f"Time to first solution in {unit}, median over {args.seeds} runs (a failure counts "
        f"its {args.budget:g} s budget); path length median over successes; same dynamics "
        "(rk4, 0.1 s steps) and validity checker for all.",
        "",
        f"    python benchmarks/planning_irrt_vs_ompl.py --seeds {args.seeds} --budget "
        f"{args.budget:g} --clock {args.clock}",
        "",
        "| map | planner | success | median time [s] | time / IRRT | median length [m] |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for m in args.maps:
        med = {}
        for name in planners:
            sel = [r for r in runs if r["map"] == m and r["planner"] == name]
            med[name] = float(np.median([r["seconds"] for r in sel]))
        for name in planners:
            sel = [r for r in runs if r["map"] == m and r["planner"] == name]
            ok = [float(r["path_length_m"]) for r in sel if r["success"]]
            length = f"{np.median(ok):.1f}" if ok else "–"
            lines.append(
                f"| {m} | {name} | {100 * np.mean([r['success'] for r in sel]):.0f} % "
                f"| {med[name]:.3f} | {med[name] / med['IRRT']:.2f} | {length} |"
            )
    end = machine_summary(libraries)
    print(f"machine: {end}")
    lines += ["", f"Machine at the start: {machine}.", "", f"At the end: {end}.", ""]
    md = "\n".join(lines)
    out = Path(args.out)
    write_text_atomic(out / "summary.md", md)
    write_text_atomic(
        out / "runs.csv",
        _csv_text(runs, ["map", "planner", "seed", "success", "seconds", "path_length_m"]),
    )
    print(md)
    sys.stdout.flush()
    os._exit(0)  # OMPL 2.0.1 bindings can be noisy at interpreter shutdown


if __name__ == "__main__":
    sys.exit(main())
