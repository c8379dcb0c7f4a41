"""Throughput of the dsbp PettingZoo env, its rgb_array rendering, and two peer environments.

Prints env-steps/s and agent-steps/s for 2, 4 and 8 cars (32-beam lidar on, 20 obstacles, no
rendering), rgb_array frames/s at 600x600 in steady state (150-step trails), and the same
number of steps of the peers PettingZoo MPE ``simple_spread_v4`` (``mpe2==1.2.0``) and
highway-env ``highway-fast-v0`` (``highway-env==1.12.1``) with the ratios; a missing peer (or
another version) stops the script with a non-zero exit unless ``--skip-peers`` is given. Every
car is live in every timed step: the cars follow a cheap goal-pursuit policy and the episode
restarts as soon as one car reaches its goal or crashes. For dsbp and the peers alike only
``step`` is timed: the actions are made before the timed call and resets are not timed
(dsbp's reset is reported apart). Both wall-clock and process CPU time are reported (the CPU
figure is the one-core cost, less sensitive to other load on the machine).

    python benchmarks/env_throughput.py            # 3000 steps per measurement
    python benchmarks/env_throughput.py --skip-peers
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
from typing import Any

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


def render_fps(frames: int, lidar: bool, trail_steps: int = 150) -> tuple[float, float, int]:
    """rgb_array frames/s (wall, CPU) at 600x600 of a 4-car scenario in steady state: after
    ``trail_steps`` control steps (slow circles), so every trail has ``trail_steps + 1`` points.
    Returns (wall, CPU, trail points)."""
    env = dsbp_env.parallel_env(bench_scenario(4), render_mode="rgb_array", render_lidar=lidar,
                                action_type="physical", max_steps=10**6)
    env.reset(seed=0)
    for _ in range(trail_steps):
        env.step({a: np.array([0.5, 2.0]) for a in env.agents})
    assert env.agents, "every car stopped before the trails were long"
    env.render()
    points = len(env.world.trails()[0])
    wall, cpu, _ = timed(lambda: sum(env.render() is not None for _ in range(frames)))
    env.close()
    return frames / wall, frames / cpu, points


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


MPE2_VERSION = "1.2.0"  # the peer versions the README quotes (pinned in the Makefile)
HIGHWAY_ENV_VERSION = "1.12.1"


def require_peer(module: str, dist: str, pinned: str) -> Any:
    """Import a peer environment of the README's table, or exit non-zero saying how to
    install the pinned version (``--skip-peers`` runs without them)."""
    import importlib
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version(dist)
        imported = importlib.import_module(module)
    except (ImportError, PackageNotFoundError) as exc:
        raise SystemExit(f"env_throughput: peer {dist}=={pinned} is missing ({exc}); install it "
                         "with `make install-bench`, or pass --skip-peers") from None
    if found != pinned:
        raise SystemExit(f"env_throughput: peer {dist} {found} is installed, the README quotes "
                         f"{dist}=={pinned}; install it with `make install-bench`, or pass "
                         "--skip-peers")
    return imported


def _time_steps(step: Callable[[Any], bool], actions: list[Any], reset: Callable[[], None]
                ) -> tuple[float, float]:
    """(wall, CPU) seconds of the ``step`` calls alone: the actions are made beforehand and the
    resets (when ``step`` returns True) are not timed, as for dsbp."""
    wall = cpu = 0.0
    for action in actions:
        w0, c0 = time.perf_counter(), time.process_time()
        done = step(action)
        cpu += time.process_time() - c0
        wall += time.perf_counter() - w0
        if done:
            reset()
    return wall, cpu


def mpe_steps(n_agents: int, steps: int) -> tuple[float, float, str]:
    """mpe2 simple_spread_v4 with ``n_agents`` agents: (wall, CPU, version) of ``step`` alone."""
    mpe = require_peer("mpe2.simple_spread_v4", "mpe2", MPE2_VERSION)
    env = mpe.parallel_env(N=n_agents, max_cycles=10**6, continuous_actions=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    space = env.action_space(env.possible_agents[0])
    actions = [{a: rng.uniform(space.low, space.high).astype(space.dtype)
                for a in env.possible_agents} for _ in range(steps)]

    def step(action: dict[str, np.ndarray]) -> bool:
        env.step(action)
        return len(env.agents) < n_agents

    wall, cpu = _time_steps(step, actions, lambda: env.reset())
    return wall, cpu, MPE2_VERSION


def highway_steps(steps: int) -> tuple[float, float, str]:
    """highway-env highway-fast-v0 (one controlled car): (wall, CPU, version) of ``step``."""
    require_peer("highway_env", "highway-env", HIGHWAY_ENV_VERSION)
    import gymnasium

    env = gymnasium.make("highway-fast-v0")
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]

    def step(action: Any) -> bool:
        _, _, terminated, truncated, _ = env.step(action)
        return bool(terminated or truncated)

    wall, cpu = _time_steps(step, actions, lambda: env.reset())
    return wall, cpu, HIGHWAY_ENV_VERSION


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print (and optionally write) a Markdown report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="env steps per measurement")
    parser.add_argument("--frames", type=int, default=300, help="frames for the render test")
    parser.add_argument("--out", type=Path, default=None, help="also write the report here")
    parser.add_argument("--skip-peers", action="store_true",
                        help="do not time the peer envs (they are required otherwise)")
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
    fw, fc, points = render_fps(args.frames, lidar=False)
    lw, lc, _ = render_fps(args.frames, lidar=True)
    lines += ["", f"| rgb_array 600x600, 4 cars, {points}-point trails (steady state) "
              "| frames/s (wall) | frames/s (CPU) |", "|---|---|---|",
              f"| cars + trails | {fw:,.0f} | {fc:,.0f} |",
              f"| cars + trails + lidar rays | {lw:,.0f} | {lc:,.0f} |"]
    ours = results[4]["steps"] / results[4]["cpu"]
    lines += ["", "| peer (same number of steps, step alone timed) | version | env-steps/s (wall) "
              "| env-steps/s (CPU) | dsbp 4 cars / peer (CPU) |", "|---|---|---|---|---|"]
    peers = [] if args.skip_peers else [
        ("mpe2 simple_spread_v4, N=4, continuous", mpe_steps(4, args.steps)),
        ("highway-env highway-fast-v0", highway_steps(args.steps))]
    for name, (wall, cpu, ver) in peers:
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
