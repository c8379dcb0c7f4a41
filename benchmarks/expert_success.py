"""Success rate of the DSBP expert driving the env (not a timed test).

For each built-in multi-car scenario (``obstacle_rich``, ``narrow_passage``, ``intersection``)
it runs ``--episodes`` episodes (seeds 0 .. N-1; the seed drives the expert's planner), and on
``--episodes`` procedurally generated scenarios (``procedural_scenario(2 + s % 3,
8 + s % 5, seed=s)``: 2-4 cars, 8-12 obstacles). An episode succeeds when every car reaches
its goal and none collides. It prints per scenario: success rate, collisions by kind,
truncated cars, mean makespan, compute per decision (planning included), replans and DSBP
attempts per episode, and the machine.

    python benchmarks/expert_success.py --episodes 50 [--scenarios NAME ...] [--json]
        [--out FILE.md] [--config '{"verify": false}'] [--gust-rate 0.05 --gust-sigma 0.5]

``--gust-rate`` pushes random cars during the episodes (to exercise replanning).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.expert import DSBPExpert, ExpertConfig  # noqa: E402
from agents.expert.rollout import COLLISION_KINDS, EpisodeOutcome, run_episode  # noqa: E402
from dsbp_env import procedural_scenario  # noqa: E402
from dsbp_env._util.atomic_io import write_text_atomic  # noqa: E402
from dsbp_env._util.machine_info import machine_summary  # noqa: E402
from dsbp_env.envs.parallel import parallel_env  # noqa: E402

SCENARIOS: tuple[str, ...] = ("obstacle_rich", "narrow_passage", "intersection", "procedural")


def gusts(rate: float, sigma: float, seed: int) -> Callable[[Any, int], None]:
    """A disturbance: before each decision, with probability ``rate`` one random live car is
    shifted sideways by N(0, sigma) metres and turned by N(0, sigma / 4) radians."""
    rng = np.random.default_rng(seed)

    def push(env: Any, step: int) -> None:
        del step
        world = env.world
        live = np.flatnonzero(world.alive)
        if live.size == 0 or rng.random() >= rate:
            return
        i = int(rng.choice(live))
        th = world.states[i, 2]
        d = rng.normal(0.0, sigma)
        world.states[i, 0] -= d * np.sin(th)
        world.states[i, 1] += d * np.cos(th)
        world.states[i, 2] += rng.normal(0.0, sigma / 4.0)

    return push


def run_scenario(
    name: str,
    episodes: int,
    config: ExpertConfig,
    env_config: dict[str, Any],
    gust: tuple[float, float] = (0.0, 0.0),
) -> list[EpisodeOutcome]:
    """``episodes`` expert episodes on ``name`` (or one per procedural seed)."""
    expert = DSBPExpert(config)
    outcomes = []
    env = None if name == "procedural" else parallel_env(name, **env_config)
    for seed in range(episodes):
        if name == "procedural":
            scenario = procedural_scenario(2 + seed % 3, 8 + seed % 5, seed=seed)
            ep_env = parallel_env(scenario, **env_config)
        else:
            assert env is not None
            ep_env = env
        disturb = gusts(gust[0], gust[1], 10_000 + seed) if gust[0] > 0 else None
        outcomes.append(run_episode(ep_env, expert, seed, disturb=disturb))
    return outcomes


def summarize(name: str, outcomes: list[EpisodeOutcome]) -> dict[str, Any]:
    """One table row of figures."""
    n = len(outcomes)
    ok = [o for o in outcomes if o.success]
    decisions = sum(o.decisions for o in outcomes)
    seconds = sum(o.act_seconds for o in outcomes)
    plan_s = sum(float(o.info.get("plan_seconds", 0.0)) for o in outcomes)
    return {
        "scenario": name,
        "episodes": n,
        "success_rate": len(ok) / n,
        "car_success_rate": sum(o.cars_at_goal for o in outcomes) / sum(o.n_cars for o in outcomes),
        "collisions": {k: sum(o.collisions[k] for o in outcomes) for k in COLLISION_KINDS},
        "truncated_cars": sum(o.truncated for o in outcomes),
        "mean_makespan_s": float(np.mean([o.makespan for o in ok])) if ok else float("nan"),
        "ms_per_decision": 1e3 * seconds / max(decisions, 1),
        "planning_ms_per_episode": 1e3 * plan_s / n,
        "replans_per_episode": sum(float(o.info.get("replans", 0)) for o in outcomes) / n,
        "dsbp_calls_per_episode": sum(float(o.info.get("plan_attempts", 0)) for o in outcomes) / n,
        "failed_seeds": [o.seed for o in outcomes if not o.success],
    }


def markdown(rows: list[dict[str, Any]], header: str) -> str:
    """The rows as a Markdown table."""
    lines = [
        header,
        "",
        "| scenario | episodes | success | car success | collisions (obst/veh/bound) | "
        "truncated cars | mean makespan [s] | ms / decision | planning ms / episode | "
        "replans / ep. | DSBP calls / ep. |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        c = r["collisions"]
        lines.append(
            f"| {r['scenario']} | {r['episodes']} | {100 * r['success_rate']:.0f} % | "
            f"{100 * r['car_success_rate']:.1f} % | {c['obstacle']}/{c['vehicle']}/"
            f"{c['boundary']} | {r['truncated_cars']} | {r['mean_makespan_s']:.2f} | "
            f"{r['ms_per_decision']:.1f} | {r['planning_ms_per_episode']:.0f} | "
            f"{r['replans_per_episode']:.2f} | {r['dsbp_calls_per_episode']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=50, help="episodes per scenario")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--config", default="{}", help="ExpertConfig fields as JSON")
    parser.add_argument("--env-config", default="{}", help="EnvConfig fields as JSON")
    parser.add_argument(
        "--gust-rate",
        type=float,
        default=0.0,
        help="probability per decision that a random car is pushed",
    )
    parser.add_argument(
        "--gust-sigma",
        type=float,
        default=0.5,
        help="standard deviation of a push sideways [m] (heading: sigma/4 rad)",
    )
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--out", type=Path, help="also write the Markdown table here")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    try:
        config = ExpertConfig.from_dict(json.loads(args.config))
        env_config = json.loads(args.env_config)
    except (ValueError, TypeError) as exc:
        parser.error(str(exc))
    rows = []
    t0 = time.perf_counter()
    for name in args.scenarios:
        ts = time.perf_counter()
        rows.append(
            summarize(
                name,
                run_scenario(
                    name, args.episodes, config, env_config, (args.gust_rate, args.gust_sigma)
                ),
            )
        )
        r = rows[-1]
        print(
            f"{name:15s} success {100 * r['success_rate']:5.1f} %  "
            f"({time.perf_counter() - ts:.0f} s)  failed seeds {r['failed_seeds']}",
            flush=True,
        )
    gust = (
        f", gusts: rate {args.gust_rate} / decision, sigma {args.gust_sigma} m"
        if args.gust_rate > 0
        else ""
    )
    header = (
        f"DSBP expert{gust}, {args.episodes} episodes per scenario "
        f"({time.perf_counter() - t0:.0f} s wall); machine: {machine_summary()}"
    )
    table = markdown(rows, header)
    if args.json:
        print(
            json.dumps(
                {"machine": machine_summary(), "config": config.to_dict(), "rows": rows}, indent=2
            )
        )
    else:
        print()
        print(table)
    if args.out is not None:
        write_text_atomic(args.out, table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
