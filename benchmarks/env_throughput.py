"""Throughput of the dsbp PettingZoo env, its rgb_array rendering, and two peer environments.

Prints env-steps/s and agent-steps/s for 2, 4 and 8 cars (32-beam lidar on, 20 obstacles, no
rendering), rgb_array frames/s at 600x600, and, when they are installed, the same number of
steps of PettingZoo MPE ``simple_spread`` (``mpe2``) and highway-env ``highway-fast-v0`` with
the ratios. Every car is live in every timed step: the cars follow a cheap goal-pursuit
policy and the episode restarts as soon as one car reaches its goal or crashes; only
``env.step`` is timed (``reset`` is reported apart). Both wall-clock and process CPU time are
reported (the CPU figure is the one-core cost, less sensitive to other load on the machine).

    python benchmarks/env_throughput.py            # 3000 steps per measurement
    python benchmarks/env_throughput.py --steps 500 --out results/env_throughput.md
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import numpy as np

import dsbp_env
from dsbp_env.atomic_io import atomic_path, write_text_atomic
from dsbp_env.machine_info import machine_summary
from dsbp_env.scenarios.scenario import Scenario

N_OBSTACLES = 20


def numpy_op_latency() -> float:
    """Process-CPU microseconds of one small NumPy ufunc call (a contention yardstick: the env
    step costs a few hundred of them)."""
    a = np.ones(4)
    best = math.inf
    for _ in range(5):
        c0 = time.process_time()
        for _ in range(20_000):
            np.add(a, a)
        best = min(best, (time.process_time() - c0) / 20_000)
    return best * 1e6


def bench_scenario(n_cars: int) -> Scenario:
    """A procedural scenario with ``n_cars`` cars and 20 obstacles (seed 0)."""
    return dsbp_env.procedural_scenario(n_cars, N_OBSTACLES, 0)


def timed(fn: Callable[[], int]) -> tuple[float, float, int]:
    """(wall seconds, CPU seconds, fn's count)."""
    w0, c0 = time.perf_counter(), time.process_time()
    count = fn()
    return time.perf_counter() - w0, time.process_time() - c0, count


def dsbp_steps(n_cars: int, steps: int) -> dict[str, float]:
    """Time ``steps`` calls of ``env.step`` with every car live.

    A cheap goal-pursuit policy (steer toward the goal bearing, observation entries 7 and 8,
    noisy speed) drives; the episode restarts as soon as one car ends. Only ``step`` is
    timed; ``reset`` is timed separately.
    """
    env = dsbp_env.parallel_env(bench_scenario(n_cars), max_steps=10**6)
    rng = np.random.default_rng(0)
    n = len(env.possible_agents)
    clock = {"wall": 0.0, "cpu": 0.0, "reset_cpu": 0.0, "resets": 0, "agent_steps": 0}
    obs, _ = env.reset(seed=0)

    def run(count: int) -> None:
        nonlocal obs
        for _ in range(count):
            if len(env.agents) < n:
                c0 = time.process_time()
                obs, _ = env.reset()
                clock["reset_cpu"] += time.process_time() - c0
                clock["resets"] += 1
            o = np.stack([obs[a] for a in env.agents])
            steer = np.clip(2.0 * np.arctan2(o[:, 8], o[:, 7]), -0.6, 0.6)
            speed = rng.uniform(6.0, 10.0, n)
            actions = {a: np.array([steer[i], speed[i]]) for i, a in enumerate(env.agents)}
            w0, c0 = time.perf_counter(), time.process_time()
            obs, *_ = env.step(actions)
            clock["cpu"] += time.process_time() - c0
            clock["wall"] += time.perf_counter() - w0
            clock["agent_steps"] += len(obs)

    run(min(200, steps))  # warm-up
    for key in clock:
        clock[key] = 0
    run(steps)
    return {"cars": n, "steps": steps, "obs_dim": env.observation_space("car_0").shape[0],
            **clock}


def render_fps(frames: int, lidar: bool) -> tuple[float, float]:
    """rgb_array frames/s (wall, CPU) at 600x600 of a 4-car scenario."""
    env = dsbp_env.parallel_env(bench_scenario(4), render_mode="rgb_array", render_lidar=lidar)
    env.reset(seed=0)
    env.render()
    wall, cpu, _ = timed(lambda: sum(env.render() is not None for _ in range(frames)))
    env.close()
    return frames / wall, frames / cpu


def save_frame(path: Path) -> None:
    """Write one rgb_array frame (4 cars after 15 steps, lidar rays) as PNG, atomically."""
    import imageio.v3 as iio

    env = dsbp_env.parallel_env(bench_scenario(4), render_mode="rgb_array", render_lidar=True)
    env.reset(seed=0)
    for _ in range(15):
        if env.agents:
            env.step({})
    frame = env.render()
    env.close()
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, frame)


def mpe_steps(n_agents: int, steps: int) -> tuple[float, float, str] | None:
    """mpe2 simple_spread with ``n_agents`` agents: (wall, CPU, version), None if missing."""
    try:
        from importlib.metadata import version

        from mpe2 import simple_spread_v3
    except ImportError:
        return None
    env = simple_spread_v3.parallel_env(N=n_agents, max_cycles=10**6, continuous_actions=True)
    env.reset(seed=0)
    for a in env.possible_agents:
        env.action_space(a).seed(0)

    def run() -> int:
        for _ in range(steps):
            if not env.agents:
                env.reset()
            env.step({a: env.action_space(a).sample() for a in env.agents})
        return steps

    wall, cpu, _ = timed(run)
    return wall, cpu, version("mpe2")


def highway_steps(steps: int) -> tuple[float, float, str] | None:
    """highway-env highway-fast-v0 (one controlled car): (wall, CPU, version) or None."""
    try:
        from importlib.metadata import version

        import gymnasium
        import highway_env  # noqa: F401
    except ImportError:
        return None
    env = gymnasium.make("highway-fast-v0")
    env.reset(seed=0)
    env.action_space.seed(0)

    def run() -> int:
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
        return steps

    wall, cpu, _ = timed(run)
    return wall, cpu, version("highway-env")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print (and optionally write) a Markdown report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="env steps per measurement")
    parser.add_argument("--frames", type=int, default=300, help="frames for the render test")
    parser.add_argument("--out", type=Path, default=None, help="also write the report here")
    parser.add_argument("--frame", type=Path, default=None,
                        help="also save a 600x600 rgb_array frame (4 cars, lidar rays) as PNG")
    args = parser.parse_args(argv)
    if args.steps < 10 or args.frames < 10:
        parser.error("--steps and --frames must be >= 10")

    lines = [f"Machine: {machine_summary()}",
             f"Small NumPy ufunc call: {numpy_op_latency():.2f} us CPU (contention yardstick)", "",
             f"dsbp_v0, {N_OBSTACLES} obstacles, 32-beam lidar, rk4 at 0.05 s, "
             f"{args.steps} timed env.step calls, every car live in every step:", "",
             "| cars | obs dim | env-steps/s (wall) | env-steps/s (CPU) | agent-steps/s (CPU) "
             "| reset (CPU) |",
             "|---|---|---|---|---|---|"]
    results = {}
    for n in (2, 4, 8):
        r = dsbp_steps(n, args.steps)
        results[n] = r
        reset_ms = 1e3 * r["reset_cpu"] / max(r["resets"], 1)
        lines.append(f"| {n} | {r['obs_dim']} | {r['steps'] / r['wall']:,.0f} | "
                     f"{r['steps'] / r['cpu']:,.0f} | {r['agent_steps'] / r['cpu']:,.0f} | "
                     f"{reset_ms:.2f} ms |")
        print(lines[-1], flush=True)
    fw, fc = render_fps(args.frames, lidar=False)
    lw, lc = render_fps(args.frames, lidar=True)
    lines += ["", "| rgb_array 600x600, 4 cars | frames/s (wall) | frames/s (CPU) |",
              "|---|---|---|",
              f"| cars + trails | {fw:,.0f} | {fc:,.0f} |",
              f"| cars + trails + lidar rays | {lw:,.0f} | {lc:,.0f} |"]
    ours = results[4]["steps"] / results[4]["cpu"]
    lines += ["", "| peer (same number of steps) | version | env-steps/s (wall) | "
              "env-steps/s (CPU) | dsbp 4 cars / peer (CPU) |", "|---|---|---|---|---|"]
    peers = [("mpe2 simple_spread_v3, N=4, continuous", mpe_steps(4, args.steps)),
             ("highway-env highway-fast-v0", highway_steps(args.steps))]
    for name, res in peers:
        if res is None:
            lines.append(f"| {name} | not installed | - | - | - |")
            continue
        wall, cpu, ver = res
        lines.append(f"| {name} | {ver} | {args.steps / wall:,.0f} | {args.steps / cpu:,.0f} | "
                     f"{ours / (args.steps / cpu):.2f} |")
    if args.frame is not None:
        save_frame(args.frame)
        lines += ["", f"frame: {args.frame}"]
    report = "\n".join(lines) + "\n"
    print(report)
    if args.out is not None:
        write_text_atomic(args.out, report)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
