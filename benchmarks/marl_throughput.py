"""Training throughput of MAPPO / IPPO (BenchMARL) on the vector env, in samples per second.

Runs ``--iterations`` training iterations of a ``agents/marl/configs`` run (its worlds, batch,
minibatches and network; no checkpoints) in a temporary folder and prints, over the
iterations after the first (compilation and set-up), the frames (world steps) per second,
the samples (agent-steps: frames x cars) per second, the same for the live cars only, and
the split between collection (env + policy) and training (PPO updates). Needs the marl extra
(run it with the BenchMARL venv's python). One torch thread.

    python benchmarks/marl_throughput.py
    python benchmarks/marl_throughput.py --config agents/marl/configs/ippo_4car.json --iterations 20
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import importlib.util
import sys

from dsbp_env._util.machine_info import machine_summary

if importlib.util.find_spec("benchmarl") is None:  # make bench runs .venv, without it
    print(
        "marl_throughput: skipped, BenchMARL is not installed (run it with "
        ".venv-torchrl/bin/python, made by `make install-clients`)"
    )
    sys.exit(0)

import torch

from agents.marl.train_vector import VectorRunConfig, build_experiment


def _scalar(folder: Path, name: str) -> list[float]:
    files = list(folder.glob(f"*/*/scalars/{name}.csv"))
    if not files:
        raise SystemExit(f"error: BenchMARL wrote no {name}.csv under {folder}")
    return [float(row[-1]) for row in csv.reader(files[0].open()) if row]


def main() -> int:
    """Run the iterations and print the figures."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="agents/marl/configs/mappo_4car.json")
    p.add_argument("--iterations", type=int, default=12)
    args = p.parse_args()
    torch.set_num_threads(1)
    cfg = VectorRunConfig.from_file(args.config)
    frames = cfg.frames_per_batch * args.iterations
    cfg = replace(cfg, frames=frames, checkpoint_every=frames, evaluation_every=frames)
    n_cars = cfg.n_cars
    with tempfile.TemporaryDirectory() as tmp:
        exp = build_experiment(cfg, Path(tmp), seed=0)
        exp.config.checkpoint_at_end = False
        exp.run()
        folder = Path(tmp)
        collect = _scalar(folder, "timers_collection_time")[1:]
        train = _scalar(folder, "timers_training_time")[1:]
        alive = _scalar(folder, "dsbp_alive_fraction")[1:]
    n = len(collect)
    seconds = sum(collect) + sum(train)
    fps = n * cfg.frames_per_batch / seconds
    print(
        f"{cfg.algo} on {cfg.scenario} ({n_cars} cars), {cfg.num_envs} worlds, "
        f"{cfg.frames_per_batch} frames per iteration, {cfg.minibatch_iters} passes of "
        f"{cfg.frames_per_batch // cfg.minibatch_size} minibatches, MLP {list(cfg.num_cells)}"
    )
    print(f"iterations timed: {n} (after the first)")
    print(
        f"frames/s: {fps:,.0f}; samples/s (frames x cars): {fps * n_cars:,.0f}; "
        f"live-car samples/s: {fps * n_cars * sum(alive) / n:,.0f}"
    )
    print(
        f"collection {sum(collect) / seconds:.0%} / training {sum(train) / seconds:.0%} "
        f"of the time; 2e7 samples would take {2e7 / (fps * n_cars) / 3600:.2f} h"
    )
    print(f"machine: {machine_summary({'torch': torch.__version__})}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
