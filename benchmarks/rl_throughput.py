"""Throughput of the RL training pipeline: PPO learning samples/s with the batched VecEnv.

One sample = one car for one control step. Everything uses the ``dsbp train`` defaults of
``agents.rl.config.TrainConfig`` (2 cars, 10 obstacles, 4 worlds, PPO n_steps 256, batch 256,
10 epochs, MLP 2x128; not retuned) and one torch thread. In one run it measures:

1. ``PPO.learn`` samples/s on ``agents.rl.vec_env.MultiCarVecEnv`` (all worlds in one
   ``dsbp_env.vector_env`` step) against the previous adapter, a Python loop over one
   ``parallel_env`` per copy (``benchmarks/legacy_vec_env.py``), on the same env code, with
   the default 4 worlds and with 16 (``--n-envs``; same PPO settings otherwise: n_steps is per
   slot, so the rollout grows with the worlds, batch size and epochs do not change);
2. the same on a fixed map (``procedural:2:10:0``) against a new procedural map per episode;
3. the VecEnv alone with random actions (both adapters), and ``SAC.learn`` (new adapter);
4. with ``--baseline-rev REV [REV ...]``: ``PPO.learn`` with the code of each git revision
   (its own env, adapter and PPO set-up, checked out into a temporary worktree and run in a
   subprocess, same worlds); the first is the figure the targets refer to ("today's"), a
   second one (e.g. the previous release) shows a round's change in the same run.

Wall-clock and process CPU time are both reported (the CPU figure is the one-core cost, less
sensitive to other load on the machine); ratios use CPU time. With ``--repeat`` the rows are
run in turn (new, previous, baseline, fixed map, then again), so that a change of load hits
all of them; the load average is printed at the start and at the end.

    python benchmarks/rl_throughput.py --baseline-rev c930adc   # 16k PPO samples per row
    python benchmarks/rl_throughput.py --scale 0.25 --n-envs 4  # quicker
    python benchmarks/rl_throughput.py --baseline-rev c930adc --n-envs 4 --repeat 3  # loaded
                                                                    # machine: best of 3
    python benchmarks/rl_throughput.py --baseline-rev c930adc d31a9a3 --n-envs 4 --repeat 3

The table is also written to ``--out`` (Markdown, atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from legacy_vec_env import LoopMultiCarVecEnv

from agents.rl.config import TrainConfig
from agents.rl.train import build_model
from agents.rl.vec_env import MultiCarVecEnv
from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.machine_info import load_average, machine_summary

ROOT = Path(__file__).resolve().parent.parent

# Run in the baseline revision's tree: PPO.learn with that revision's defaults (same settings),
# after a warm-up.
_BASELINE_SNIPPET = """
import json, sys, time, torch
torch.set_num_threads(1)
from agents.rl.config import TrainConfig
from agents.rl.train import build_model, make_training_env
config = TrainConfig(checkpoint_every=0, n_envs=int(sys.argv[2]))
# Warm-up outside the timed region (imports, torch, a revision's numba kernels: compiled or
# loaded from the cache), as the in-process rows are warm after their first run.
warm_env = make_training_env(config)
warm_env.seed(1)
build_model(config, warm_env).learn(2048)
warm_env.close()
env = make_training_env(config)
env.seed(0)
model = build_model(config, env)
phases = {"train": 0.0, "env": 0.0}
def timed_call(fn, key):
    def call(*args, **kwargs):
        c0 = time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            phases[key] += time.process_time() - c0
    return call
model.train = timed_call(model.train, "train")
env.step_wait = timed_call(env.step_wait, "env")
w, c = time.perf_counter(), time.process_time()
model.learn(int(sys.argv[1]))
w, c = time.perf_counter() - w, time.process_time() - c
print(json.dumps({"n": int(model.num_timesteps), "wall": w, "cpu": c, **phases}))
"""


def timed(fn: Callable[[], object]) -> tuple[float, float]:
    """(wall seconds, process CPU seconds) of ``fn()``."""
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def make_env(config: TrainConfig, adapter: type, scenario: str) -> MultiCarVecEnv:
    """A training VecEnv of ``config`` with the given adapter class and scenario."""
    env = adapter(
        scenario,
        n_envs=config.n_envs,
        env_config=config.env_config,
        reward_scale=config.reward_scale,
    )
    env.seed(config.seed)
    return env


def _timed_method(obj: object, name: str, phases: dict[str, float], key: str) -> None:
    """Wrap ``obj.name`` so that its process CPU time accumulates in ``phases[key]``."""
    fn = getattr(obj, name)

    def call(*args: object, **kwargs: object) -> object:
        c0 = time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            phases[key] += time.process_time() - c0

    setattr(obj, name, call)


def ppo_rate(
    config: TrainConfig, adapter: type, scenario: str, samples: int
) -> tuple[float, float, int, dict[str, float]]:
    """(samples/s wall, samples/s CPU, samples, CPU seconds per phase) of ``PPO.learn`` for
    ``samples`` samples. Phases: ``train`` (the gradient phase, ``PPO.train``), ``env``
    (``VecEnv.step_wait``) and ``sb3`` (the rest of the collection: policy forward,
    rollout buffer, callbacks)."""
    env = make_env(config, adapter, scenario)
    model = build_model(config, env)
    phases = {"train": 0.0, "env": 0.0}
    _timed_method(model, "train", phases, "train")
    _timed_method(env, "step_wait", phases, "env")
    wall, cpu = timed(lambda: model.learn(samples))
    n = int(model.num_timesteps)
    env.close()
    phases["sb3"] = cpu - phases["train"] - phases["env"]
    return n / wall, n / cpu, n, phases


def env_breakdown(config: TrainConfig, samples: int) -> dict[str, float]:
    """CPU µs per VecEnv step inside ``PPO.learn`` (procedural maps, after a warm-up
    rollout): the whole ``step_wait``, the three compiled kernels, the world resets, and the
    rest (the Python of the vector env and the adapter). An instrumented run: its timers
    (two ``process_time`` calls around each part) add a few µs per step."""
    import dsbp_env.core.batch as batch
    import dsbp_env.envs.observations as observations
    import dsbp_env.envs.transition as transition
    from dsbp_env.envs.vector import DSBPVectorEnv

    acc: dict[str, float] = {}
    patched = [
        (batch.ph, "step_worlds", "kernels"),
        (observations, "observe_worlds", "kernels"),
        (transition, "score_worlds", "kernels"),
        (DSBPVectorEnv, "_reset_world", "resets"),
    ]
    saved = [getattr(obj, name) for obj, name, _ in patched]
    try:
        for obj, name, key in patched:
            acc[key] = 0.0
            _timed_method(obj, name, acc, key)
        env = make_env(config, MultiCarVecEnv, "procedural")
        model = build_model(config, env)
        model.learn(2048)
        _timed_method(env, "step_wait", acc, "step_wait")
        acc.update(dict.fromkeys(("step_wait", "kernels", "resets"), 0.0))
        model.learn(samples, reset_num_timesteps=False)
        steps = (model.num_timesteps - 2048) / env.num_envs
        env.close()
    finally:
        for (obj, name, _), fn in zip(patched, saved, strict=True):
            setattr(obj, name, fn)
    per = {k: 1e6 * v / steps for k, v in acc.items()}
    per["rest"] = per["step_wait"] - per["kernels"] - per["resets"]
    return per


def env_rate(config: TrainConfig, adapter: type, samples: int) -> tuple[float, float]:
    """(samples/s wall, samples/s CPU) of the VecEnv alone under random actions."""
    env = make_env(config, adapter, "procedural")
    env.reset()
    rng = np.random.default_rng(0)
    steps = max(1, samples // env.num_envs)
    actions = rng.uniform(-1, 1, (steps, env.num_envs, 2)).astype(np.float32)

    def run() -> None:
        for a in actions:
            env.step(a)

    wall, cpu = timed(run)
    env.close()
    n = steps * env.num_envs
    return n / wall, n / cpu


def baseline_rate(
    rev: str, samples: int, n_envs: int
) -> tuple[float, float, int, dict[str, float]]:
    """PPO samples/s (wall, CPU) of git revision ``rev``'s own code, in a subprocess, with
    the CPU seconds of its phases (as ``ppo_rate``)."""
    with tempfile.TemporaryDirectory(prefix="dsbp-baseline-") as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree), rev],
            check=True,
        )
        try:
            env = {**os.environ, "PYTHONPATH": str(tree)}
            out = subprocess.run(
                [sys.executable, "-c", _BASELINE_SNIPPET, str(samples), str(n_envs)],
                cwd=tree,
                env=env,
                check=True,
                capture_output=True,
                text=True,
            )
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=True
            )
    r = json.loads(out.stdout.strip().splitlines()[-1])
    phases = {"train": r["train"], "env": r["env"], "sb3": r["cpu"] - r["train"] - r["env"]}
    return r["n"] / r["wall"], r["n"] / r["cpu"], int(r["n"]), phases


def _phases(p: dict[str, float], n: int) -> str:
    """CPU microseconds per sample of each phase."""
    return ", ".join(f"{k} {1e6 * p[k] / n:.0f} µs" for k in ("env", "sb3", "train"))


def _best_of(
    runs: dict[str, Callable[[], tuple]], repeat: int
) -> tuple[dict[str, tuple], dict[str, dict[str, float]]]:
    """Each run ``repeat`` times, interleaved. Per name: the result with the most samples per
    CPU second, and the smallest CPU µs per sample of each phase over the repeats (on a
    loaded machine a phase's minimum is the steadiest estimate of its own cost)."""
    best: dict[str, tuple] = {}
    low: dict[str, dict[str, float]] = {}
    for _ in range(repeat):
        for name, run in runs.items():
            r = run()
            if name not in best or r[1] > best[name][1]:
                best[name] = r
            per = {k: 1e6 * v / r[2] for k, v in r[3].items()}
            low[name] = {k: min(v, low.get(name, per)[k]) for k, v in per.items()}
    return best, low


def _phase_sum(p: dict[str, float]) -> str:
    return " + ".join(f"{k} {p[k]:.0f}" for k in ("env", "sb3", "train")) + (
        f" = {sum(p.values()):.0f} µs"
    )


def _same_train_ratios(new: dict[str, float], base: dict[str, float]) -> str:
    """Baseline / new CPU per sample with the gradient phase (identical work on both sides:
    same network, settings and samples) set to the smaller, then the larger of the two
    measured figures: the ratio without the load's noise on the shared part."""
    out = []
    for train in sorted((new["train"], base["train"])):
        b = base["env"] + base["sb3"] + train
        n = new["env"] + new["sb3"] + train
        out.append(f"{b / n:.2f}x")
    return " / ".join(out)


def _emit_baselines(
    emit: Callable[[str], None],
    revs: list[str],
    best: dict[str, tuple],
    low: dict[str, dict[str, float]],
    tag: str,
    repeat: int,
) -> None:
    """The rows of the baseline revisions (the first one is "today's", the figure the
    targets refer to: with the bound and the env budget for 3x)."""
    new = best["new"]
    for k, rev in enumerate(revs):
        base = best[f"base:{rev}"]
        note = f"new / baseline = {new[1] / base[1]:.2f}x; {_phases(base[3], base[2])}"
        if k == 0:
            # Amdahl: even a free env leaves the gradient phase and SB3's own collection.
            rest = (new[3]["train"] + new[3]["sb3"]) / new[2]  # CPU s per sample
            bound = (1.0 / base[1]) / rest
            budget = 1e6 * (1.0 / (3.0 * base[1]) - rest)  # env µs per sample for 3x
            note += (
                f"; bound with a free env: {bound:.2f}x; 3x needs the env at <= {budget:.0f} µs "
                "per sample"
            )
        emit(_row(f"PPO.learn, revision {rev} (its env and adapter), {tag}", *base[:2], note))
        if repeat > 1:
            lo_new, lo_base = sum(low["new"].values()), sum(low[f"base:{rev}"].values())
            emit(
                f"| per-phase minimum over the {repeat} runs, CPU µs per sample, {tag} | "
                f"| | new {_phase_sum(low['new'])}; revision {rev} "
                f"{_phase_sum(low[f'base:{rev}'])}; ratio {lo_base / lo_new:.2f}x; with one "
                f"gradient-phase cost for both (the same work; the smaller / larger of the two): "
                f"{_same_train_ratios(low['new'], low[f'base:{rev}'])} |"
            )


def _row(name: str, wall: float, cpu: float, extra: str = "") -> str:
    return f"| {name} | {wall:,.0f} | {cpu:,.0f} | {extra} |"


def main() -> int:
    """Run the measurements and print them as a Markdown table with the machine."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0, help="multiply every sample count")
    parser.add_argument(
        "--baseline-rev",
        nargs="+",
        default=None,
        help="git revisions whose own pipelines are timed as baselines (the first is the "
        "one the targets refer to; a second one shows the last round's change in the same run)",
    )
    parser.add_argument(
        "--out",
        default="benchmarks/results/rl/throughput.md",
        help="the printed table is also written here (Markdown)",
    )
    parser.add_argument(
        "--n-envs",
        type=int,
        nargs="+",
        default=[4, 16],
        help="worlds per VecEnv to measure (4 is the dsbp train default)",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="PPO rows: best (highest samples per CPU-s) of this many runs, "
        "interleaved (steadier on a loaded machine)",
    )
    args = parser.parse_args()
    if any(n < 1 for n in args.n_envs):
        parser.error("--n-envs must be >= 1")
    if not args.scale > 0:
        parser.error("--scale must be > 0")
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    torch.set_num_threads(1)
    lines: list[str] = []

    def emit(text: str, flush: bool = True) -> None:
        print(text, flush=flush)
        lines.append(text)

    config = TrainConfig.from_dict({"checkpoint_every": 0, "sac": {"learning_starts": 500}})
    counts = {
        k: max(2048, int(v * args.scale))
        for k, v in {"vecenv": 20_000, "ppo": 16_384, "sac": 4_000}.items()
    }
    fixed = f"procedural:{config.n_cars}:{config.n_obstacles}:0"
    emit(machine_summary({"torch": torch.__version__}))
    emit(
        f"config: {config.n_cars} cars, {config.n_obstacles} obstacles, {config.n_envs} worlds "
        f"({config.n_envs * config.n_cars} samples per step), PPO n_steps {config.ppo.n_steps}, "
        f"batch {config.ppo.batch_size}, {config.ppo.n_epochs} epochs, MLP {config.net_arch}\n"
    )
    emit("| what | samples/s wall | samples/s per CPU-s | note |\n|---|---:|---:|---|")
    for n_envs in args.n_envs:
        cfg = config.replace(n_envs=n_envs)
        tag = f"{n_envs} worlds" + (" (default)" if n_envs == config.n_envs else "")
        runs: dict[str, Callable[[], tuple]] = {
            "new": lambda cfg=cfg: ppo_rate(cfg, MultiCarVecEnv, "procedural", counts["ppo"]),
            "old": lambda cfg=cfg: ppo_rate(cfg, LoopMultiCarVecEnv, "procedural", counts["ppo"]),
        }
        for rev in args.baseline_rev or ():
            runs[f"base:{rev}"] = lambda n_envs=n_envs, rev=rev: baseline_rate(
                rev, counts["ppo"], n_envs
            )
        if n_envs == config.n_envs:
            runs["fixed"] = lambda cfg=cfg: ppo_rate(cfg, MultiCarVecEnv, fixed, counts["ppo"])
        best, low = _best_of(runs, args.repeat)
        new = best["new"]
        emit(
            _row(
                f"PPO.learn, MultiCarVecEnv (vector env), procedural, {tag}",
                *new[:2],
                f"{new[2]} samples; CPU per sample: {_phases(new[3], new[2])}",
            ),
            flush=True,
        )
        old = best["old"]
        emit(
            _row(
                f"PPO.learn, previous loop adapter, procedural, {tag}",
                *old[:2],
                f"new / previous = {new[1] / old[1]:.2f}x; {_phases(old[3], old[2])}",
            ),
            flush=True,
        )
        _emit_baselines(emit, args.baseline_rev or [], best, low, tag, args.repeat)
        if n_envs == config.n_envs:
            fix = best["fixed"]
            emit(
                _row(
                    f"PPO.learn, MultiCarVecEnv, fixed map {fixed}, {tag}",
                    *fix[:2],
                    f"procedural / fixed = {new[1] / fix[1]:.2f}",
                ),
                flush=True,
            )
    parts = env_breakdown(config, counts["ppo"])
    emit(
        "| inside PPO.learn: CPU µs per VecEnv step, procedural (instrumented run) | | | "
        f"step_wait {parts['step_wait']:.0f} = compiled kernels {parts['kernels']:.0f} + world "
        f"resets {parts['resets']:.0f} + Python of the vector env and adapter "
        f"{parts['rest']:.0f} |",
        flush=True,
    )
    env_new = env_rate(config, MultiCarVecEnv, counts["vecenv"])
    env_old = env_rate(config, LoopMultiCarVecEnv, counts["vecenv"])
    emit(_row("VecEnv alone, random actions, MultiCarVecEnv", *env_new), flush=True)
    emit(
        _row(
            "VecEnv alone, random actions, previous loop adapter",
            *env_old,
            f"new / previous = {env_new[1] / env_old[1]:.2f}x",
        ),
        flush=True,
    )
    sac_env = make_env(config, MultiCarVecEnv, "procedural")
    sac = build_model(config.replace(algo="sac"), sac_env)
    wall, cpu = timed(lambda: sac.learn(counts["sac"]))
    n = int(sac.num_timesteps)
    emit(_row("SAC.learn, MultiCarVecEnv", n / wall, n / cpu, f"{n} samples"))
    sac_env.close()
    load = load_average()
    if load is not None:
        emit("\nload average at the end: " + " ".join(f"{x:.2f}" for x in load))
    write_text_atomic(args.out, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
