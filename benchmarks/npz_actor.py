"""The shipped SB3 actors against their NumPy ``.npz`` export: action difference and cost.

For every model in ``agents/models/`` it collects the observations of every car along the
model's own episodes on the three built-in scenarios and along the naive policy's, then prints
the largest absolute difference between ``model.predict(obs, deterministic=True)`` (torch,
one thread) and ``NumpyActorPolicy``'s actions, and the CPU time of one decision for two cars
(``SB3Policy.act`` vs ``NumpyActorPolicy.act``, median of repeated calls). Needs the rl extra.

    python benchmarks/npz_actor.py
    python benchmarks/npz_actor.py --repeats 2000
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np
import torch

import dsbp_env
from agents.policies import make_policy
from agents.policies.numpy_policy import NumpyActorPolicy
from agents.policies.registry import MODELS_DIR
from agents.policies.sb3_policy import SB3Policy
from dsbp_env._util.machine_info import machine_summary

SCENARIOS = ("narrow_passage", "obstacle_rich", "intersection")


def observations(policy: SB3Policy, steps: int = 100) -> np.ndarray:
    """Every car's observations along the model's and the naive policy's episodes."""
    naive, rows = make_policy("naive"), []
    for scenario in SCENARIOS:
        env = dsbp_env.parallel_env(scenario, **policy.env_overrides())
        for seed, driver in ((0, policy), (1, naive)):
            obs, _ = env.reset(seed=seed)
            driver.reset(env, seed)
            for _ in range(steps):
                if not env.agents:
                    break
                rows += [obs[a] for a in env.agents]
                obs, *_ = env.step(driver.act(obs, env))
    return np.stack(rows).astype(np.float32)


def decision_ms(policy: object, repeats: int) -> float:
    """Median CPU time of one ``act`` for the two cars of narrow_passage [ms]."""
    env = dsbp_env.parallel_env("narrow_passage", **policy.env_overrides())
    obs, _ = env.reset(seed=0)
    policy.reset(env, 0)
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        policy.act(obs, env)
        times.append(time.process_time() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1000, help="act calls timed per model")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(machine_summary())
    print(
        "| model | algo | observations | max abs difference | SB3 ms / decision | "
        "NumPy ms / decision |"
    )
    print("|---|---|---:|---:|---:|---:|")
    for zip_path in sorted(MODELS_DIR.glob("*.zip")):
        sb3, npz = SB3Policy(zip_path), NumpyActorPolicy(zip_path.with_suffix(".npz"))
        obs = observations(sb3)
        expected, _ = sb3.model.predict(obs, deterministic=True)
        diff = float(np.abs(npz.actor.act(obs) - expected).max())
        print(
            f"| {zip_path.stem} | {sb3.algo} | {len(obs)} | {diff:.1e} | "
            f"{decision_ms(sb3, args.repeats):.3f} | {decision_ms(npz, args.repeats):.3f} |"
        )


if __name__ == "__main__":
    main()
