"""Time per step of every integrator on the bicycle model for batches of 1, 64 and 1024 cars.

Run: ``.venv/bin/python benchmarks/integrators.py [--steps N] [--repeats R]``. Prints the
machine, then a table of microseconds per step (median of R runs of N steps) and per car-step.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from dsbp_env._util.machine_info import machine_summary
from dsbp_env.integrators import INTEGRATORS, get_integrator, march, vehicle_rhs
from dsbp_env.vehicle import VehicleParams

BATCHES = (1, 64, 1024)


def time_per_step(method: str, n_cars: int, n_steps: int, repeats: int, h: float = 0.01) -> float:
    """Median wall time [s] of one step for a batch of ``n_cars`` cars."""
    rng = np.random.default_rng(0)
    x0 = np.column_stack(
        [
            rng.uniform(-50, 50, (n_cars, 2)),
            rng.uniform(-np.pi, np.pi, n_cars),
            rng.uniform(5, 20, n_cars),
            np.zeros((n_cars, 2)),
        ]
    )
    f = vehicle_rhs(rng.uniform(-0.5, 0.5, n_cars), VehicleParams())
    steps = [h] * n_steps
    times = []
    for _ in range(repeats):
        integrator = get_integrator(method)
        start = time.perf_counter()
        march(integrator, f, x0, steps)
        times.append((time.perf_counter() - start) / n_steps)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    """Print the machine and the per-step timing table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=100, help="steps per timed run")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs (median)")
    args = parser.parse_args(argv)
    print(f"machine: {machine_summary()}")  # wall times: the load average says how loaded
    print(f"bicycle model, h = 0.01 s, {args.steps} steps per run, median of {args.repeats} runs")
    head = " | ".join(f"N={n} [us/step]" for n in BATCHES)
    print(f"| method | {head} | N={BATCHES[-1]} [us/car-step] |")
    print("|---|" + "---|" * (len(BATCHES) + 1))
    for method in INTEGRATORS:
        per = [time_per_step(method, n, args.steps, args.repeats) for n in BATCHES]
        cells = " | ".join(f"{t * 1e6:.1f}" for t in per)
        print(f"| {method} | {cells} | {per[-1] * 1e6 / BATCHES[-1]:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
