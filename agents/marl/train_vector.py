"""Train MAPPO / IPPO (BenchMARL) on the vector env from a config file; resume; export.

    dsbp marl train --config agents/marl/configs/mappo_4car.json \
        --out results/marl/mappo_4car_s0 --seed 0          # train (checkpoints as it goes)
    dsbp marl train --config ... --out ... --resume        # continue a cut run
    dsbp marl train --config ... --out ... --export agents/models/X.npz

The config file (JSON, ``VectorRunConfig``'s fields, an unknown key is an error) holds
everything a run depends on: algorithm, scenario and EnvConfig keys, the number of worlds,
frames, PPO settings and network. A "frame" is one step of one world; the samples (agent-
steps, one car's transition) are ``frames * n_cars``: the figures report both.

The run folder (``out``, ``--out``) holds BenchMARL's experiment folder (CSV scalars,
``checkpoints/checkpoint_F.pt`` every ``checkpoint_every`` frames, the last 3 kept),
``run.json`` (the config and seed) and, while a process trains there, ``train.lock`` (its
pid: a second trainer is refused). ``train(..., resume=True)`` (``--resume``) restarts from
the newest checkpoint that loads (a checkpoint cut by a crash is skipped) up to ``frames``; a
run cut between checkpoints repeats at most ``checkpoint_every`` frames. ``curve.csv``
(frames, samples, wall-clock seconds, returns, goal and collision rates per iteration) is
rewritten at the end and by ``export``. ``export(out, PATH.npz)`` (``--export``) writes the
deterministic actor of the newest checkpoint as a plain-array model that
``agents.policies.numpy_policy.NumpyActorPolicy`` drives without torch. The command line is
``dsbp marl train`` (``agents.cli.marl``).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from agents.marl.extras import require
from dsbp_env._util.fields import (
    Int,
    choice,
    flag,
    integer,
    items,
    mapping,
    real,
    text,
    validate_fields,
)

ALGOS = ("mappo", "ippo")
RUN_FILE = "run.json"
LOCK_FILE = "train.lock"  # the pid of the process training in the folder


class RunFolderError(ValueError):
    """The run folder cannot take this training: it holds another run, a run that was not
    asked to be resumed, or is being trained by another live process."""


@dataclass(frozen=True)
class VectorRunConfig:
    """One BenchMARL run on ``DSBPTorchRLVectorEnv`` (units: frames = world steps)."""

    algo: str = choice("mappo", ALGOS)  # mappo (centralized critic on env.state()) or ippo
    scenario: str = text("procedural")  # any scenario the vector env takes
    env: dict[str, Any] = mapping(dict, "a dict of EnvConfig keys")  # EnvConfig keys
    reward_scale: float = real(0.1, lo=0.0, lo_open=True)  # learner's reward = env reward * it
    separation_penalty: float = real(0.0, lo=0.0)  # shaping per close pair and step (0: off)
    # [m] centre distance below which pairs are penalised
    separation_distance: float = real(8.0, lo=0.0, lo_open=True)
    # mappo: the critic reads env.state() and every car's observation (agents.marl.critic_state)
    critic_observations: bool = flag(False)
    num_envs: int = integer(32, lo=1)  # worlds stepped together
    frames: int = integer(1_000_000, lo=1)  # world steps to train for
    frames_per_batch: int = integer(3200, lo=1)  # world steps collected per iteration
    minibatch_size: int = integer(800, lo=1)  # world steps per minibatch
    minibatch_iters: int = integer(4, lo=1)  # passes over each collected batch
    lr: float = real(3e-4, lo=0.0, lo_open=True)
    gamma: float = real(0.99, lo=0.0, hi=1.0)
    lmbda: float = real(0.95, lo=0.0, hi=1.0)  # GAE lambda
    entropy_coef: float = real(0.0, lo=0.0)
    clip_epsilon: float = real(0.2, lo=0.0, lo_open=True)
    # actor and critic hidden layers (tanh)
    num_cells: tuple[int, ...] = items((128, 128), Int(lo=1), "layer widths")
    # frames between checkpoints and between BenchMARL's deterministic evaluations (multiples
    # of the batch)
    checkpoint_every: int = integer(64_000, lo=1)
    evaluation_every: int = integer(64_000, lo=1)
    evaluation_worlds: int = integer(8, lo=1)  # episodes per evaluation (one per world)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.critic_observations and self.algo != "mappo":
            raise ValueError(
                f"critic_observations is a mappo setting (its centralized critic); "
                f"algo is {self.algo!r}"
            )
        for name in ("checkpoint_every", "evaluation_every"):
            if getattr(self, name) % self.frames_per_batch:
                raise ValueError(
                    f"{name} ({getattr(self, name)}) must be a multiple of "
                    f"frames_per_batch ({self.frames_per_batch})"
                )
        if self.frames_per_batch % self.num_envs:
            raise ValueError(
                f"frames_per_batch ({self.frames_per_batch}) must be a multiple "
                f"of num_envs ({self.num_envs})"
            )

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "config") -> VectorRunConfig:
        """Build from a dict; an unknown key raises a ValueError naming it."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown}; keys: {', '.join(sorted(known))}")
        return cls(**data)

    @classmethod
    def from_file(cls, path: str | Path) -> VectorRunConfig:
        """Read a JSON config file."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"config file {str(path)!r} does not exist")
        return cls.from_dict(json.loads(path.read_text()), where=path.name)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        d = asdict(self)
        d["num_cells"] = list(self.num_cells)
        return d

    @property
    def n_cars(self) -> int:
        """Cars per world."""
        import dsbp_env
        from agents.marl.benchmarl_vector import scenario_source

        return dsbp_env.vector_env(
            scenario_source(self.scenario, self.env), num_envs=1, **self.env
        ).n_agents


def experiment_config(cfg: VectorRunConfig, out: Path) -> Any:
    """BenchMARL's ``ExperimentConfig`` of ``cfg`` writing under ``out``."""
    experiment = require("benchmarl.experiment", "marl")
    config = experiment.ExperimentConfig.get_from_yaml()
    values = {
        "max_n_frames": cfg.frames,
        "on_policy_collected_frames_per_batch": cfg.frames_per_batch,
        "on_policy_n_envs_per_worker": cfg.num_envs,
        "on_policy_minibatch_size": cfg.minibatch_size,
        "on_policy_n_minibatch_iters": cfg.minibatch_iters,
        "lr": cfg.lr,
        "gamma": cfg.gamma,
        "loggers": ["csv"],
        "render": False,
        "create_json": True,
        "evaluation_interval": cfg.evaluation_every,
        "evaluation_episodes": cfg.evaluation_worlds,
        "checkpoint_interval": cfg.checkpoint_every,
        "checkpoint_at_end": True,
        "keep_checkpoints_num": 3,
        "save_folder": str(out),
        "sampling_device": "cpu",
        "train_device": "cpu",
        "buffer_device": "cpu",
    }
    for key, value in values.items():
        setattr(config, key, value)
    return config


def build_experiment(cfg: VectorRunConfig, out: Path, seed: int) -> Any:
    """The BenchMARL ``Experiment`` of ``cfg`` (not yet run)."""
    from agents.marl.benchmarl_vector import dsbp_vector_task, masked_algorithm_config

    experiment = require("benchmarl.experiment", "marl")
    mlp = require("benchmarl.models.mlp", "marl")
    task = dsbp_vector_task(
        cfg.scenario,
        reward_scale=cfg.reward_scale,
        separation_penalty=cfg.separation_penalty,
        separation_distance=cfg.separation_distance,
        critic_observations=cfg.critic_observations,
        **cfg.env,
    )
    algo = masked_algorithm_config(
        cfg.algo, lmbda=cfg.lmbda, entropy_coef=cfg.entropy_coef, clip_epsilon=cfg.clip_epsilon
    )
    model = mlp.MlpConfig.get_from_yaml()
    model.num_cells = list(cfg.num_cells)
    out.mkdir(parents=True, exist_ok=True)
    return experiment.Experiment(
        task=task,
        algorithm_config=algo,
        model_config=model,
        critic_model_config=model,
        seed=seed,
        config=experiment_config(cfg, out),
    )


def checkpoints(out: Path) -> list[Path]:
    """The checkpoints under ``out``, newest (most frames) first."""
    files = list(Path(out).glob("*/checkpoints/checkpoint_*.pt"))
    return sorted(files, key=lambda p: int(p.stem.rsplit("_", 1)[1]), reverse=True)


def _loads(path: Path) -> bool:
    torch = require("torch", "marl")
    try:
        torch.load(path, map_location="cpu", weights_only=False)
    except Exception:  # a file cut by a crash
        return False
    return True


def newest_checkpoint(out: Path) -> Path | None:
    """The newest checkpoint under ``out`` that loads, or None."""
    for path in checkpoints(out):
        if _loads(path):
            return path
    return None


def reload(checkpoint: Path, frames: int | None = None) -> Any:
    """The experiment of ``checkpoint`` (BenchMARL's ``reload_from_file``)."""
    experiment = require("benchmarl.experiment", "marl")
    patch = {} if frames is None else {"max_n_frames": frames}
    return experiment.Experiment.reload_from_file(str(checkpoint), experiment_patch=patch)


def _write_run_file(out: Path, cfg: VectorRunConfig, seed: int) -> None:
    from dsbp_env._util.atomic_io import write_text_atomic

    path = out / RUN_FILE
    record = {"config": cfg.to_dict(), "seed": seed}
    if path.is_file():  # a resumed run: the same run, perhaps for more frames
        old = json.loads(path.read_text())
        recorded = VectorRunConfig.from_dict({**old["config"], "frames": cfg.frames})
        same = recorded.to_dict() == record["config"]
        if not same or old["seed"] != seed:
            raise RunFolderError(f"{path} records another run ({old}); train into another folder")
    write_text_atomic(path, json.dumps(record, indent=2, sort_keys=True) + "\n")


def _take_lock(out: Path) -> Path:
    """``out/train.lock`` with this process's pid; a live other trainer is refused (a lock
    left by a process that has ended is taken over)."""
    import os

    path = out / LOCK_FILE
    if path.is_file():
        text = path.read_text().strip()
        pid = int(text) if text.isdigit() else 0
        try:
            alive = pid > 0 and pid != os.getpid() and (os.kill(pid, 0) is None)
        except OSError:
            alive = False
        if alive:
            raise RunFolderError(
                f"{out} is being trained by process {pid} ({path}); train into another "
                "folder or stop that process"
            )
        path.unlink()
    with open(path, "x") as fh:
        fh.write(str(os.getpid()))
    return path


def train(cfg: VectorRunConfig, out: Path, seed: int, resume: bool = False) -> Any:
    """Run (or with ``resume`` continue) the training; returns the finished experiment."""
    out = Path(out)
    if not resume and checkpoints(out):
        raise RunFolderError(f"{out} already holds a run; resume it or train into another folder")
    out.mkdir(parents=True, exist_ok=True)
    lock = _take_lock(out)
    try:
        _write_run_file(out, cfg, seed)
        start = newest_checkpoint(out) if resume else None
        exp = reload(start, cfg.frames) if start is not None else build_experiment(cfg, out, seed)
        exp.run()
        write_curve(out, cfg.n_cars)
    finally:
        lock.unlink(missing_ok=True)
    return exp


def actor_arrays(exp: Any) -> dict[str, Any]:
    """The shared actor's layers as arrays (hidden ``w{i}, b{i}``; ``w_out, b_out``: loc)."""
    import numpy as np

    policy = exp.group_policies["agents"]
    params = dict(policy.named_parameters())
    weights = sorted(
        (k for k in params if k.endswith(".weight")), key=lambda k: int(k.rsplit(".", 2)[-2])
    )
    if any(params[k].ndim != 2 for k in weights):
        raise ValueError("only actors with shared parameters (share_policy_params) export")
    arrays: dict[str, Any] = {}
    for i, key in enumerate(weights):
        w = params[key].detach().numpy().astype(np.float32)
        b = params[key[: -len("weight")] + "bias"].detach().numpy().astype(np.float32)
        if i < len(weights) - 1:
            arrays[f"w{i}"], arrays[f"b{i}"] = w, b
        else:  # logits = (loc, scale) per action entry: the deterministic action is tanh(loc)
            half = w.shape[0] // 2
            arrays["w_out"], arrays["b_out"] = w[:half], b[:half]
    return arrays


def export(out: Path, target: Path, checkpoint: Path | None = None) -> Path:
    """Write the actor of the newest checkpoint under ``out`` to ``target`` (.npz)."""
    import numpy as np

    from agents.policies.numpy_policy import NPZ_FORMAT, NPZ_VERSION
    from agents.policies.sb3_policy import MODEL_ENV_KEYS
    from dsbp_env.envs.config import EnvConfig

    if target.suffix != ".npz":
        raise ValueError(f"the exported model must end in .npz, got {str(target)!r}")
    checkpoint = checkpoint or newest_checkpoint(out)
    if checkpoint is None:
        raise ValueError(f"{out} holds no checkpoint to export")
    record = json.loads((out / RUN_FILE).read_text())
    cfg = VectorRunConfig.from_dict(record["config"])
    exp = reload(checkpoint)
    arrays = actor_arrays(exp)
    n_out = arrays["w_out"].shape[0]
    arrays["action_low"] = -np.ones(n_out, dtype=np.float32)
    arrays["action_high"] = np.ones(n_out, dtype=np.float32)
    env_cfg = EnvConfig.from_dict(cfg.env).to_dict()
    if env_cfg["action_type"] != "normalized":
        raise ValueError("only models trained on normalized actions export")
    header = {
        "format": NPZ_FORMAT,
        "format_version": NPZ_VERSION,
        "sb3_algo": cfg.algo.upper(),
        "library": "benchmarl",
        "policy_class": "shared MLP actor, TanhNormal (deterministic)",
        "hidden": [int(arrays[f"w{i}"].shape[0]) for i in range(len(cfg.num_cells))],
        "activation": "tanh",
        "output": "tanh",
        "observation_shape": [int(arrays["w0"].shape[1])],
        "action_shape": [n_out],
        "preprocessing": "float32 cast (flat Box observations; normalized by the env itself)",
        "action_type": "normalized",
        "env_config": {k: env_cfg[k] for k in MODEL_ENV_KEYS},
        "trained_on": {
            "scenario": cfg.scenario,
            "frames": int(exp.total_frames),
            "samples": int(exp.total_frames) * cfg.n_cars,
            "seed": record["seed"],
            "checkpoint": checkpoint.name,
            **{k: env_cfg[k] for k in ("n_vehicles", "n_obstacles", "max_steps")},
        },
        "run_config": cfg.to_dict(),
    }
    write_npz(target, {"header": np.array(json.dumps(header, sort_keys=True)), **arrays})
    write_curve(out, cfg.n_cars)
    return target


def write_npz(path: Path, arrays: dict[str, Any]) -> Path:
    """The arrays as an ``.npz`` (fixed entry order and timestamp: reproducible bytes),
    written atomically; the SB3 exporter's format, without its SB3 imports."""
    import io
    import zipfile

    import numpy as np

    from dsbp_env._util.atomic_io import atomic_path

    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buffer.getvalue())
    return path


CURVE_COLUMNS = {  # curve.csv column -> BenchMARL scalar file
    "frames": "counters_total_frames",
    "wall_s": "timers_total_time",
    "train_return": "collection_agents_reward_episode_reward_mean",
    "eval_return": "eval_agents_reward_episode_reward_mean",
    "goal_rate": "dsbp_goal_rate",
    "collision_rate": "dsbp_collision_rate",
    "alive_fraction": "dsbp_alive_fraction",
}


def _scalar(folder: Path, name: str) -> dict[int, float]:
    """``{step: value}`` of one BenchMARL CSV scalar (the last row of a repeated step wins:
    a resumed run repeats the steps after its checkpoint)."""
    import csv

    files = list(folder.glob(f"*/*/scalars/{name}.csv"))
    rows: dict[int, float] = {}
    for file in files:
        for row in csv.reader(file.open()):
            if len(row) >= 2:
                rows[int(float(row[0]))] = float(row[-1])
    return rows


def write_curve(out: Path, n_cars: int) -> Path:
    """``out/curve.csv``: one row per iteration (frames, samples, wall-clock, rates)."""
    from dsbp_env._util.atomic_io import write_text_atomic

    columns = {k: _scalar(Path(out), v) for k, v in CURVE_COLUMNS.items()}
    steps = sorted(columns["frames"])
    lines = ["iteration,frames,samples,wall_s," + ",".join(list(CURVE_COLUMNS)[2:])]
    for s in steps:
        frames = int(columns["frames"][s])
        rest = [columns[k].get(s) for k in list(CURVE_COLUMNS)[2:]]
        lines.append(
            ",".join(
                [
                    str(s),
                    str(frames),
                    str(frames * n_cars),
                    f"{columns['wall_s'].get(s, float('nan')):.2f}",
                    *("" if v is None else f"{v:.5g}" for v in rest),
                ]
            )
        )
    return write_text_atomic(Path(out) / "curve.csv", "\n".join(lines) + "\n")


if __name__ == "__main__":  # the command line moved to the dsbp CLI
    raise SystemExit("python -m agents.marl.train_vector moved: use `dsbp marl train`")
