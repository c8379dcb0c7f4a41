"""``dsbp plan``: run DSBP on one scenario; print JSON or write the four-panel figure."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from agents.cli.types import float_in, seed_arg
from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env.scenarios.io import load_scenario
from planners.dsbp import MODES, PATH_PLANNERS, DSBPPlanner
from planners.figures.four_panel import write_four_panel
from planners.result import Budget
from planners.separation import min_separation
from planners.vt import GOAL_POLICIES


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp plan``."""
    p = sub.add_parser(
        "plan",
        help="plan every car of a scenario with DSBP (IRRT + VT)",
        description="Plan every car of a scenario with DSBP. With --json, print "
        "the plan as JSON; otherwise write the four-panel figure.",
    )
    p.add_argument("--scenario", required=True, help="built-in name or path to a JSON scenario")
    p.add_argument("--seed", type=seed_arg, default=0, help="planner seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the plan as JSON on stdout")
    p.add_argument(
        "--out",
        default=None,
        help="output folder for the figure (and plan.json); default results/plan",
    )
    p.add_argument(
        "--budget",
        type=float_in(0.0, 3600.0, low_open=True),
        default=5.0,
        help="total planning budget [s], in (0, 3600] (default 5)",
    )
    p.add_argument("--planner", choices=PATH_PLANNERS, default="irrt", help="path planner")
    p.add_argument(
        "--mode",
        choices=MODES,
        default="paper",
        help="DSBP mode: the paper's, or step-aside alternatives (default paper)",
    )
    p.add_argument(
        "--goal-policy",
        choices=GOAL_POLICIES,
        default="leave",
        help="a car at its goal leaves the world or parks there (default leave)",
    )
    p.add_argument(
        "--dt",
        type=float_in(1e-3, 10.0),
        default=0.1,
        help="trajectory sample period [s], in [0.001, 10] (default 0.1)",
    )
    p.set_defaults(func=run)


def plan_to_dict(result: Any, seed: int, dt: float) -> dict[str, Any]:
    """The JSON document of a DSBP result (trajectory rows ``[t, x, y, theta, v]``)."""
    trajs = [tr for tr in result.trajectories if tr is not None]
    sep = min_separation(trajs) if len(trajs) >= 2 else math.inf
    vehicles = []
    for plan in result.plans:
        path = plan.path_result.path if plan.path_result is not None else None
        tt = plan.timing
        vehicles.append(
            {
                "index": plan.vehicle,
                "priority_rank": plan.rank,
                "success": tt is not None,
                "path_length_m": path.length if path is not None and not path.is_empty else None,
                "maneuver_time_s": tt.t_end if tt is not None else None,
                "trajectory": tt.sample(dt).round(4).tolist() if tt is not None else [],
            }
        )
    return {
        "scenario": result.scenario,
        "seed": seed,
        "success": result.success,
        "status": result.status.value,
        "planning_time_s": result.seconds,
        "stage_seconds": dict(result.stage_seconds),
        "min_separation_m": sep if math.isfinite(sep) else None,
        "failures": [str(f) for f in result.failures],
        "vehicles": vehicles,
    }


def run(args: argparse.Namespace) -> int:
    """Execute ``dsbp plan``."""
    scenario = load_scenario(args.scenario)
    result = DSBPPlanner.for_scenario(
        scenario,
        seed=args.seed,
        path_planner=args.planner,
        mode=args.mode,
        goal_policy=args.goal_policy,
    ).solve(scenario, Budget(max_seconds=args.budget))
    doc = plan_to_dict(result, args.seed, args.dt)
    out = Path(args.out) if args.out is not None else None
    if args.json:
        text = json.dumps(doc, allow_nan=False)
        if out is not None:  # written before printing: a failed write prints no JSON
            write_text_atomic(out / "plan.json", text)
        print(text)
    else:
        folder = out if out is not None else Path("results") / "plan"
        fig_path = write_four_panel(
            scenario, result, folder / f"plan_{scenario.name}_seed{args.seed}.png"
        )
        sep = doc["min_separation_m"]
        print(
            f"{scenario.name}: {result.status.value} in {result.seconds:.3f} s "
            f"({args.planner.upper()} {result.stage_seconds['paths']:.3f} s, X_obs "
            f"{result.stage_seconds['xobs']:.3f} s, VT {result.stage_seconds['vt']:.3f} s); "
            f"min separation {'n/a' if sep is None else f'{sep:.2f} m'}"
        )
        for v in doc["vehicles"]:
            if v["success"]:
                print(
                    f"  vehicle {v['index']}: path {v['path_length_m']:.1f} m, "
                    f"maneuver {v['maneuver_time_s']:.2f} s"
                )
        for f in doc["failures"]:
            print(f"  {f}", file=sys.stderr)
        print(f"figure: {fig_path}")
    return 0 if result.success else 1
