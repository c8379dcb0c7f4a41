"""First-use compile time of the numba core on a fresh cache, and the warm start (cache hit).

Each measurement is a new Python process that imports ``dsbp_env``, builds a 4-car
``parallel_env``, a ``vector_env`` (64 worlds) and a procedural ``vector_env`` (a new map per
world reset: the procedural generator's and the obstacle tables' kernels) and steps each once
(everything the envs compile runs then); the time (wall and process CPU) is from the first
statement to that point, imports included. The fresh run uses an empty
``NUMBA_CACHE_DIR``; the warm runs reuse it.
Targets: fresh <= 10 s, warm <= 1 s. ``--fresh-runs`` repeats the fresh measurement (each
with its own empty cache; the table gives the best and the median).

``--per-kernel N`` adds, from one more fresh run, the N kernels that cost the most CPU to
compile (numba's ``numba:compile`` events; a kernel's own time, without the kernels it calls,
which compile while it is being typed). Kernels that compiled code calls show up as
``name__inner`` (the version without a Python entry point, ``dsbp_env.jit``).

    python benchmarks/compile_time.py --fresh-runs 3 --per-kernel 25 \
        --out benchmarks/results/env/compile_time.md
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
import os
if os.environ.get("DSBP_COMPILE_PROFILE"):
    from numba.core import event
    stack, own = [], {}
    class Own(event.Listener):
        def on_start(self, e):
            stack.append([time.process_time(), 0.0])
        def on_end(self, e):
            start, inner = stack.pop()
            d = time.process_time() - start
            f = e.data["dispatcher"].py_func
            key = f.__module__ + "." + f.__qualname__
            n, t = own.get(key, (0, 0.0))
            own[key] = (n + 1, t + d - inner)
            if stack:
                stack[-1][1] += d
    event.register("numba:compile", Own())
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
if os.environ.get("DSBP_COMPILE_PROFILE"):
    for key, (n, t) in own.items():
        print("KERNEL", key, n, t)
print(time.perf_counter() - t0, time.process_time() - c0)
"""
BASE = (
    "import time; t0, c0 = time.perf_counter(), time.process_time(); "
    "import numpy, gymnasium, pettingzoo; "
    "print(time.perf_counter() - t0, time.process_time() - c0)"
)


def run(code: str, cache: str, profile: bool = False) -> tuple[float, float, list[str]]:
    """(in-process wall seconds, in-process CPU seconds, KERNEL lines) of one child process."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    env.pop("DSBP_COMPILE_PROFILE", None)
    if profile:
        env["DSBP_COMPILE_PROFILE"] = "1"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    lines = out.stdout.strip().splitlines()
    wall, cpu = lines[-1].split()
    return float(wall), float(cpu), [x for x in lines if x.startswith("KERNEL ")]


def fresh_run(profile: bool = False) -> tuple[float, float, list[str]]:
    """One child process on its own empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        return run(CHILD, cache, profile)


def kernel_table(lines: list[str], top: int) -> list[str]:
    """Markdown rows of the ``top`` most expensive compiles (own CPU time)."""
    rows = []
    for line in lines:
        _, name, n, t = line.split()
        rows.append((float(t), int(n), name))
    rows.sort(reverse=True)
    dsbp = sum(t for t, _, name in rows if name.startswith("dsbp_env."))
    other = sum(t for t, _, name in rows if not name.startswith("dsbp_env."))
    out = [
        "",
        f"Compiles of one fresh run: {len(rows)} functions, own CPU {dsbp:.2f} s in dsbp_env "
        f"kernels, {other:.2f} s in numba's and NumPy's implementations they use "
        "(the rest of the fresh time: imports, LLVM set-up, cache writes, the work itself).",
        "",
        "| kernel | versions | own compile CPU [s] |",
        "|---|---|---|",
    ]
    out += [f"| {name} | {n} | {t:.3f} |" for t, n, name in rows[:top]]
    return out


def main(argv: list[str] | None = None) -> int:
    """Measure and print (and optionally write) the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warm-runs", type=int, default=3)
    parser.add_argument("--fresh-runs", type=int, default=1)
    parser.add_argument("--per-kernel", type=int, default=0, metavar="N")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    from dsbp_env._util.atomic_io import write_text_atomic
    from dsbp_env._util.machine_info import machine_summary

    with tempfile.TemporaryDirectory() as cache:
        base = min(run(BASE, cache)[:2] for _ in range(3))
        fresh = run(CHILD, cache)[:2]
        warm = min(run(CHILD, cache)[:2] for _ in range(max(args.warm_runs, 1)))
    more = [fresh_run()[:2] for _ in range(max(args.fresh_runs, 1) - 1)]
    cpus = sorted([fresh[1]] + [m[1] for m in more])
    walls = sorted([fresh[0]] + [m[0] for m in more])
    lines = [
        f"Machine: {machine_summary()}",
        "",
        "| start | wall [s] | CPU [s] |",
        "|---|---|---|",
        f"| fresh numba cache: import + compile + build + first steps, best of {len(cpus)} | "
        f"{walls[0]:.2f} | {cpus[0]:.2f} |",
        f"| fresh, median of {len(cpus)} | {walls[len(walls) // 2]:.2f} | "
        f"{cpus[len(cpus) // 2]:.2f} |",
        f"| warm cache (cache hit), best of {args.warm_runs} | {warm[0]:.2f} | {warm[1]:.2f} |",
        f"| for scale: import numpy, gymnasium, pettingzoo | {base[0]:.2f} | {base[1]:.2f} |",
    ]
    if args.per_kernel > 0:
        lines += kernel_table(fresh_run(profile=True)[2], args.per_kernel)
    report = "\n".join(lines) + "\n"
    print(report)
    if args.out is not None:
        write_text_atomic(args.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
