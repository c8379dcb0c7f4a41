"""First-use compile time of the numba core on a fresh cache, and the warm start (cache hit).

Each measurement is a new Python process that imports ``dsbp_env``, builds a 4-car
``parallel_env``, a ``vector_env`` (64 worlds) and a procedural ``vector_env`` (a new map per
world reset: the procedural generator's and the obstacle tables' kernels) and steps each once
(everything the envs compile runs then); the time (wall and process CPU) is from the first
statement to that point, imports included. The fresh run uses an empty
``NUMBA_CACHE_DIR``; the warm runs reuse it.
Targets: fresh <= 10 s, warm <= 1 s.

    python benchmarks/compile_time.py --out benchmarks/results/env/compile_time.md
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = """
import time
t0, c0 = time.perf_counter(), time.process_time()
import numpy as np
import dsbp_env
env = dsbp_env.parallel_env("intersection")
env.reset(seed=0)
env.step({a: env.action_space(a).sample() for a in env.agents})
venv = dsbp_env.vector_env("intersection", num_envs=64)
venv.reset(seed=0)
venv.step(np.zeros((64, venv.n_agents, 2)))
penv = dsbp_env.vector_env("procedural", num_envs=4, n_vehicles=4, n_obstacles=20)
penv.reset(seed=0)
penv.step(np.zeros((4, 4, 2)))
print(time.perf_counter() - t0, time.process_time() - c0)
"""
BASE = (
    "import time; t0, c0 = time.perf_counter(), time.process_time(); "
    "import numpy, gymnasium, pettingzoo; "
    "print(time.perf_counter() - t0, time.process_time() - c0)"
)


def run(code: str, cache: str) -> tuple[float, float]:
    """(in-process wall seconds, in-process CPU seconds) of one child process."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    wall, cpu = out.stdout.strip().splitlines()[-1].split()
    return float(wall), float(cpu)


def main(argv: list[str] | None = None) -> int:
    """Measure and print (and optionally write) the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warm-runs", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    from dsbp_env._util.atomic_io import write_text_atomic
    from dsbp_env._util.machine_info import machine_summary

    with tempfile.TemporaryDirectory() as cache:
        base = min(run(BASE, cache) for _ in range(3))
        fresh = run(CHILD, cache)
        warm = min(run(CHILD, cache) for _ in range(max(args.warm_runs, 1)))
    lines = [
        f"Machine: {machine_summary()}",
        "",
        "| start | wall [s] | CPU [s] |",
        "|---|---|---|",
        f"| fresh numba cache: import + compile + build + first steps | {fresh[0]:.2f} | "
        f"{fresh[1]:.2f} |",
        f"| warm cache (cache hit), best of {args.warm_runs} | {warm[0]:.2f} | {warm[1]:.2f} |",
        f"| for scale: import numpy, gymnasium, pettingzoo | {base[0]:.2f} | {base[1]:.2f} |",
    ]
    report = "\n".join(lines) + "\n"
    print(report)
    if args.out is not None:
        write_text_atomic(args.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
