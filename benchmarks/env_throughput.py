"""Agent-steps/s of the dsbp envs (parallel B = 1, vector B = 64/256/1024) and of three peers.

Every env is timed on the same kind of work: ``step`` only, in steady state (after a warm-up),
with the actions prepared OUTSIDE the timed region. dsbp runs 4 cars, 32 lidar beams, 20
obstacles (``procedural_scenario(4, 20, 0)``), rk4 at 0.05 s, two substeps per step; the cars
follow a cheap goal-pursuit policy computed from the previous observation (outside the timed
region). An agent-step is one live car stepped once (finished cars leave, so a dsbp env step
counts only the cars still driving; the vector env's autoreset steps are timed and count 0).
Peers (pinned versions, each must be installed or the script fails):

* PettingZoo MPE2 ``simple_spread_v4`` (``mpe2==1.2.0``), N = 4, continuous actions;
* VMAS ``navigation`` on CPU, 1024 worlds, 4 agents, 32 lidar rays, ``torch.set_num_threads(1)``
  (``vmas==1.5.2``, ``torch==2.13.0``);
* highway-env ``highway-fast-v0`` (``highway-env==1.12.2``), one controlled car.

``render_fps`` (rgb_array frames/s in steady state) is kept for the harness test; the render
figures are ``benchmarks/render_throughput.py``'s.

With ``--baseline-python PY`` the dsbp parallel env is also timed on the same work in another
interpreter (e.g. the venv of a git worktree of an older version), for the speed-up ratio.
Figures are process CPU time (the one-core cost; wall time is printed too).

    python benchmarks/env_throughput.py --out benchmarks/results/env/throughput.md
    python benchmarks/env_throughput.py --baseline-python ../old/.venv/bin/python
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import numpy as np

N_CARS, N_OBSTACLES, N_BEAMS = 4, 20, 32
MPE2_VERSION = "1.2.0"  # the peer versions the README quotes (pinned in the Makefile)
VMAS_VERSION = "1.5.2"
HIGHWAY_ENV_VERSION = "1.12.2"
PEERS = (
    ("mpe2", "mpe2", MPE2_VERSION),
    ("vmas", "vmas", VMAS_VERSION),
    ("highway_env", "highway-env", HIGHWAY_ENV_VERSION),
)


class Clock:
    """Accumulates the wall and CPU time of the timed regions and the agent-steps done."""

    def __init__(self) -> None:
        self.wall = self.cpu = 0.0
        self.agent_steps = self.steps = 0

    def __enter__(self) -> Clock:
        self._w, self._c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.cpu += time.process_time() - self._c
        self.wall += time.perf_counter() - self._w

    def row(self, name: str, version: str) -> dict[str, object]:
        return {
            "name": name,
            "version": version,
            "steps": self.steps,
            "agent_steps_cpu": self.agent_steps / self.cpu,
            "agent_steps_wall": self.agent_steps / self.wall,
            "env_steps_cpu": self.steps / self.cpu,
        }


def _pursuit(obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Normalized actions ``(..., 2)``: steer toward the goal bearing, speed 6-10 m/s."""
    steer = np.clip(2.0 * np.arctan2(obs[..., 8], obs[..., 7]) / 0.6, -1.0, 1.0)
    speed = rng.uniform(-0.4, 0.0, steer.shape)  # 6..10 m/s of 0..20 m/s
    return np.stack((steer, speed), axis=-1)


def dsbp_parallel(steps: int) -> dict[str, object]:
    """The PettingZoo parallel env (one world); restarts when a car ends (reset untimed)."""
    import dsbp_env

    env = dsbp_env.parallel_env(
        dsbp_env.procedural_scenario(N_CARS, N_OBSTACLES, 0),
        action_type="normalized",
        max_steps=10**6,
    )
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    clock = Clock()
    for k in range(steps + 200):
        if k == 200:
            clock = Clock()  # warm-up done
        if len(env.agents) < N_CARS:
            obs, _ = env.reset()
        acts = _pursuit(np.stack([obs[a] for a in env.agents]), rng)
        actions = dict(zip(env.agents, acts, strict=True))
        with clock:
            obs, *_ = env.step(actions)
        clock.steps += 1
        clock.agent_steps += len(actions)
    return clock.row("dsbp parallel env (B = 1)", _version("dsbp"))


def dsbp_vector(n_worlds: int, steps: int) -> dict[str, object]:
    """The vector env with ``n_worlds`` worlds; autoresets (next step) are timed."""
    import dsbp_env

    env = dsbp_env.vector_env(
        dsbp_env.procedural_scenario(N_CARS, N_OBSTACLES, 0),
        num_envs=n_worlds,
        action_type="normalized",
        max_steps=10**6,
    )
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    clock = Clock()
    for k in range(steps + 20):
        if k == 20:
            clock = Clock()
        actions = _pursuit(obs, rng)
        with clock:
            obs, _, _, _, infos = env.step(actions)
        clock.steps += n_worlds
        clock.agent_steps += int((infos["active"] & ~infos["reset"][:, None]).sum())
    return clock.row(f"dsbp vector env (B = {n_worlds})", _version("dsbp"))


def mpe2_spread(steps: int) -> dict[str, object]:
    """MPE2 simple_spread_v4, N = 4, continuous actions, pre-sampled."""
    from mpe2 import simple_spread_v4

    env = simple_spread_v4.parallel_env(N=N_CARS, max_cycles=10**7, continuous_actions=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = [
        {a: rng.uniform(0.0, 1.0, 5).astype(np.float32) for a in env.possible_agents}
        for _ in range(64)
    ]
    clock = Clock()
    for k in range(steps + 200):
        if k == 200:
            clock = Clock()
        actions = pool[k % 64]
        with clock:
            env.step(actions)
        clock.steps += 1
        clock.agent_steps += N_CARS
    return clock.row("MPE2 simple_spread_v4 (N = 4)", _version("mpe2"))


def vmas_navigation(steps: int, n_worlds: int = 1024) -> dict[str, object]:
    """VMAS navigation on CPU (one thread), 4 agents, 32 lidar rays, pre-sampled actions."""
    import torch
    import vmas

    torch.set_num_threads(1)
    env = vmas.make_env(
        "navigation",
        num_envs=n_worlds,
        device="cpu",
        continuous_actions=True,
        seed=0,
        n_agents=N_CARS,
        n_lidar_rays=N_BEAMS,
    )
    env.reset()
    gen = torch.Generator().manual_seed(0)
    pool = [
        [torch.rand((n_worlds, 2), generator=gen) * 2.0 - 1.0 for _ in range(N_CARS)]
        for _ in range(16)
    ]
    clock = Clock()
    with torch.no_grad():
        for k in range(steps + 5):
            if k == 5:
                clock = Clock()
            actions = pool[k % 16]
            with clock:
                env.step(actions)
            clock.steps += n_worlds
            clock.agent_steps += n_worlds * N_CARS
    return clock.row(f"VMAS navigation CPU ({n_worlds} worlds, {N_BEAMS} rays)", _version("vmas"))


def highway(steps: int) -> dict[str, object]:
    """highway-env highway-fast-v0 (one controlled car), pre-sampled discrete actions."""
    import gymnasium
    import highway_env  # noqa: F401 - registers the envs

    env = gymnasium.make("highway-fast-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = rng.integers(0, env.action_space.n, 256).tolist()
    clock = Clock()
    for k in range(steps + 20):
        if k == 20:
            clock = Clock()
        with clock:
            _, _, terminated, truncated, _ = env.step(pool[k % 256])
        clock.steps += 1
        clock.agent_steps += 1
        if terminated or truncated:
            env.reset()
    return clock.row("highway-env highway-fast-v0", _version("highway-env"))


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "?"


def require_peer(module: str, dist: str, pinned: str) -> Any:
    """Import a peer of the README's table, or exit non-zero saying how to install the
    pinned version (a missing peer or another version fails loudly)."""
    import importlib
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version(dist)
        imported = importlib.import_module(module)
    except (ImportError, PackageNotFoundError) as exc:
        raise SystemExit(
            f"env_throughput: peer {dist}=={pinned} is missing ({exc}); install it "
            "with `make install-bench`"
        ) from None
    if found != pinned:
        raise SystemExit(
            f"env_throughput: peer {dist} {found} is installed, the README quotes "
            f"{dist}=={pinned}; install it with `make install-bench`"
        )
    return imported


def render_fps(frames: int, lidar: bool, trail_steps: int = 150) -> tuple[float, float, int]:
    """rgb_array frames/s (wall, CPU) at 600x600 of the 4-car scenario in steady state: after
    ``trail_steps`` control steps (slow circles) every trail has ``trail_steps + 1`` points.
    Returns (wall, CPU, trail points)."""
    import dsbp_env

    env = dsbp_env.parallel_env(
        dsbp_env.procedural_scenario(N_CARS, N_OBSTACLES, 0),
        render_mode="rgb_array",
        render_lidar=lidar,
        action_type="physical",
        max_steps=10**6,
    )
    env.reset(seed=0)
    for _ in range(trail_steps):
        env.step({a: np.array([0.5, 2.0]) for a in env.agents})
    assert env.agents, "every car stopped before the trails were long"
    env.render()
    points = len(env.world.trails()[0])
    clock = Clock()
    with clock:
        for _ in range(frames):
            env.render()
    env.close()
    return frames / clock.wall, frames / clock.cpu, points


def baseline(python: str, steps: int) -> dict[str, object]:
    """The parallel env timed in another interpreter (``--worker``), same work."""
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    out = subprocess.run(
        [python, __file__, "--worker", str(steps)],
        capture_output=True,
        text=True,
        check=False,
        env=env,
        cwd=Path(__file__).parent,
    )
    if out.returncode != 0:
        raise SystemExit(f"baseline interpreter {python} failed:\n{out.stderr}")
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row["name"] = "dsbp parallel env (B = 1), baseline interpreter"
    return row


def main(argv: list[str] | None = None) -> int:
    """Run every measurement and print (and optionally write) a Markdown report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="parallel/MPE2/highway steps")
    parser.add_argument(
        "--batch-steps", type=int, default=100, help="steps of the batched envs (vector, VMAS)"
    )
    parser.add_argument(
        "--baseline-python",
        default=None,
        help="an interpreter whose dsbp_env is the version to compare with",
    )
    parser.add_argument("--out", type=Path, default=None, help="also write the report here")
    parser.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker is not None:
        print(json.dumps(dsbp_parallel(args.worker)))
        return 0
    if args.steps < 10 or args.batch_steps < 5:
        parser.error("--steps must be >= 10 and --batch-steps >= 5")
    for module, dist, pinned in PEERS:
        require_peer(module, dist, pinned)
    from dsbp_env._util.atomic_io import write_text_atomic
    from dsbp_env._util.machine_info import machine_summary

    rows = [dsbp_parallel(args.steps)]
    if args.baseline_python:
        rows.append(baseline(args.baseline_python, args.steps))
    rows += [dsbp_vector(b, args.batch_steps) for b in (64, 256, 1024)]
    rows += [mpe2_spread(args.steps), vmas_navigation(args.batch_steps), highway(args.steps)]
    vmas_rate = rows[-2]["agent_steps_cpu"]
    lines = [
        f"Machine: {machine_summary()}",
        "",
        f"dsbp: {N_CARS} cars, {N_BEAMS} beams, {N_OBSTACLES} obstacles; step only, "
        "actions prepared outside the timed region, steady state.",
        "",
        "| env | version | agent-steps/s (CPU) | agent-steps/s (wall) | world-steps/s (CPU) "
        "| agent-steps / VMAS (CPU) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['version']} | {r['agent_steps_cpu']:,.0f} | "
            f"{r['agent_steps_wall']:,.0f} | {r['env_steps_cpu']:,.0f} | "
            f"{r['agent_steps_cpu'] / vmas_rate:.2f} |"
        )
        print(lines[-1], flush=True)
    if args.baseline_python:
        ratio = rows[0]["env_steps_cpu"] / rows[1]["env_steps_cpu"]
        lines += ["", f"dsbp parallel env-steps/s, this version / baseline: {ratio:.2f}x"]
    big = next(r for r in rows if r["name"] == "dsbp vector env (B = 1024)")
    mpe = next(r for r in rows if r["name"].startswith("MPE2"))
    lines += [
        f"dsbp vector B = 1024 / VMAS: {big['agent_steps_cpu'] / vmas_rate:.2f}x; "
        f"/ MPE2: {big['agent_steps_cpu'] / mpe['agent_steps_cpu']:.1f}x (agent-steps/s, "
        "CPU)"
    ]
    report = "\n".join(lines) + "\n"
    print(report)
    if args.out is not None:
        write_text_atomic(args.out, report)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
