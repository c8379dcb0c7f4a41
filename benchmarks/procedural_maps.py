"""Cost of a fresh procedural map, alone and as part of an environment reset.

Prints milliseconds per map of ``procedural_scenario(n_vehicles, n_obstacles, seed)`` for
2 cars / 10 obstacles and 4 cars / 20 obstacles over consecutive seeds (median and 95th
percentile over the seeds; CPU time of this process, so other load on a shared machine
inflates it less), and the time of ``env.reset()`` of a ``parallel_env`` with
``scenario="procedural"`` (a new map per reset: generation, convex partition, obstacle tables,
checks, start poses, observations) against the same env on one fixed map of the same size
(``procedural:N:M:0``), and of one world's reset in a procedural ``vector_env``
(``reset_worlds``). The first call is reported separately, in a new process
with an empty numba cache (compile) and again with that cache filled (warm start), CPU time
of the process, imports included.

    python benchmarks/procedural_maps.py [--seeds 300] [--out results/scenarios/procedural_maps.md]

The table is also written as Markdown to ``--out`` (atomically).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np
import shapely

from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.machine_info import machine_summary

CASES = ((2, 10), (4, 20))
_FIRST_CALL = (
    "import time; c = time.process_time(); "
    "from dsbp_env.scenarios.procedural import procedural_scenario; "
    "procedural_scenario(4, 20, 0); print(time.process_time() - c)"
)


def first_call_seconds() -> tuple[float, float]:
    """(fresh-cache, warm-cache) CPU seconds of a new process's first map, imports included."""
    with tempfile.TemporaryDirectory(prefix="dsbp-numba-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = [
            float(
                subprocess.run(
                    [sys.executable, "-c", _FIRST_CALL],
                    env=env,
                    check=True,
                    capture_output=True,
                    text=True,
                ).stdout.split()[-1]
            )
            for _ in range(2)
        ]
    return out[0], out[1]


def _ms(samples: list[float]) -> tuple[float, float]:
    a = np.asarray(samples) * 1e3
    return float(np.median(a)), float(np.percentile(a, 95))


def time_maps(n_vehicles: int, n_obstacles: int, seeds: int) -> tuple[float, float]:
    """(median, p95) ms per map over seeds 0 .. seeds-1."""
    from dsbp_env.scenarios.procedural import procedural_scenario

    out = []
    for seed in range(seeds):
        t0 = time.process_time()
        procedural_scenario(n_vehicles, n_obstacles, seed)
        out.append(time.process_time() - t0)
    return _ms(out)


def time_resets(n_vehicles: int, n_obstacles: int, resets: int) -> dict[str, tuple[float, float]]:
    """(median, p95) ms per ``reset()`` of a procedural env and of a fixed-map env."""
    import dsbp_env

    cfg = {"n_vehicles": n_vehicles, "n_obstacles": n_obstacles}
    envs = {
        "procedural (new map per reset)": dsbp_env.parallel_env(scenario="procedural", **cfg),
        "fixed map": dsbp_env.parallel_env(scenario=f"procedural:{n_vehicles}:{n_obstacles}:0"),
    }
    result = {}
    for name, env in envs.items():
        env.reset(seed=0)
        out = []
        for _ in range(resets):
            t0 = time.process_time()
            env.reset()
            out.append(time.process_time() - t0)
        result[name] = _ms(out)
    venv = dsbp_env.vector_env(scenario="procedural", num_envs=4, **cfg)
    obs, _ = venv.reset(seed=0)
    out = []
    for k in range(resets):
        mask = np.arange(4) == k % 4
        t0 = time.process_time()
        obs = venv.reset_worlds(mask, obs)
        out.append(time.process_time() - t0)
    result["vector env, one world reset with a new map"] = _ms(out)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=300, help="maps (and resets) per case")
    parser.add_argument("--out", default="benchmarks/results/scenarios/procedural_maps.md")
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    machine = machine_summary({"numba": numba.__version__, "shapely": shapely.__version__})
    fresh, warm = first_call_seconds()
    lines = [
        f"Machine: {machine}",
        "",
        f"First map in a new process (imports included, CPU): {fresh:.2f} s with an empty "
        f"numba cache (compile), {warm:.2f} s with the cache filled",
        "",
        "| cars / obstacles | what | ms median | ms p95 |",
        "|---|---|---:|---:|",
    ]
    for nv, no in CASES:
        med, p95 = time_maps(nv, no, args.seeds)
        lines.append(f"| {nv} / {no} | procedural_scenario | {med:.2f} | {p95:.2f} |")
        for name, (med, p95) in time_resets(nv, no, args.seeds).items():
            lines.append(f"| {nv} / {no} | env.reset(), {name} | {med:.2f} | {p95:.2f} |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    write_text_atomic(args.out, text)


if __name__ == "__main__":
    main()
