"""Throughput of the RL training pipeline: the multi-car VecEnv alone, and PPO / SAC learning.

Prints learner samples/s (one sample = one car for one control step) of ``MultiCarVecEnv``
with random actions (2 cars per procedural scenario with 10 obstacles, 4 env copies, a new
scenario per episode), and of ``PPO.learn`` / ``SAC.learn`` on it with the ``dsbp train``
defaults (MLP 2x128, one torch thread). Wall-clock and process CPU time are both reported
(the CPU figure is the one-core cost, less sensitive to other load on the machine).

    python benchmarks/rl_throughput.py                  # 20k VecEnv, 16k PPO, 4k SAC samples
    python benchmarks/rl_throughput.py --scale 0.25     # quicker
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from agents.rl.config import TrainConfig
from agents.rl.train import build_model, make_training_env
from dsbp_env.machine_info import machine_summary


def timed(fn) -> tuple[float, float]:
    """(wall seconds, process CPU seconds) of ``fn()``."""
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def main() -> int:
    """Run the three measurements and print them with the machine."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0, help="multiply every sample count")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = TrainConfig(learning_starts=500, checkpoint_every=0)
    counts = {k: max(512, int(v * args.scale)) for k, v in
              {"vecenv": 20_000, "ppo": 16_384, "sac": 4_000}.items()}
    print(machine_summary())
    print(f"config: {config.n_cars} cars, {config.n_obstacles} obstacles, {config.n_envs} env "
          f"copies ({config.n_envs * config.n_cars} samples per step), MLP {config.net_arch}")

    env = make_training_env(config)
    env.seed(0)
    env.reset()
    rng = np.random.default_rng(0)
    steps = counts["vecenv"] // env.num_envs

    def run_env() -> None:
        for _ in range(steps):
            env.step(rng.uniform(-1, 1, (env.num_envs, 2)).astype(np.float32))

    wall, cpu = timed(run_env)
    n = steps * env.num_envs
    print(f"VecEnv (random actions): {n / wall:8.0f} samples/s wall, {n / cpu:8.0f} per CPU-s")
    for algo in ("ppo", "sac"):
        model = build_model(config.replace(algo=algo), env)
        wall, cpu = timed(lambda m=model, a=algo: m.learn(counts[a]))
        n = model.num_timesteps
        print(f"{algo.upper()}.learn:             {n / wall:8.0f} samples/s wall, "
              f"{n / cpu:8.0f} per CPU-s ({n} samples)")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
