"""Resuming a cut ``dsbp train`` run (PPO / SAC) from its newest checkpoint.

A run writes ``NAME_checkpoints/NAME_<samples>.zip`` (and its JSON: the config, the samples
and the training seconds so far) every ``checkpoint_every`` samples. ``--resume`` continues
from the newest checkpoint whose JSON holds this run's exact ``TrainConfig`` (another config
is refused, naming the keys that differ) and that loads; it repeats at most
``checkpoint_every`` samples. The env is re-seeded from the seed and the checkpoint's samples
and the rollout in progress is lost, so a resumed run is not bit-identical to an uncut one.

The monitor CSV keeps the car episodes up to the checkpoint; the resumed part is written to
``NAME.monitor.part.csv`` and merged into ``NAME.monitor.csv`` (samples and seconds shifted
by the checkpoint's) at every checkpoint and at the end, so the monitor always covers the
newest checkpoint.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env.errors import ConfigError


@dataclass(frozen=True)
class Checkpoint:
    """One checkpoint of a run: its model zip, samples and training seconds so far."""

    path: Path
    timesteps: int
    wall_seconds: float | None  # None for checkpoints of earlier versions (no record)


def checkpoint_folder(stem: Path) -> Path:
    """``NAME_checkpoints`` beside ``NAME``."""
    return stem.with_name(stem.name + "_checkpoints")


def _steps_of(path: Path, name: str) -> int | None:
    tail = path.stem[len(name) + 1 :]
    return int(tail) if path.stem.startswith(name + "_") and tail.isdigit() else None


def _normalized(config: dict[str, Any]) -> dict[str, Any]:
    return json.loads(json.dumps(config, sort_keys=True))


def _differing_keys(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    out = []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            out += _differing_keys(x, y, f"{prefix}{key}.")
        elif x != y:
            out.append(f"{prefix}{key}: {y!r} in the checkpoint vs {x!r} now")
    return out


def checkpoints(stem: Path, config: dict[str, Any]) -> list[Checkpoint]:
    """The checkpoints of the run at ``stem``, newest first, whose JSON records ``config``.

    No checkpoint, or a newest readable one of another config, raises a ConfigError.
    """
    folder = checkpoint_folder(stem)
    found = sorted(
        (s, p) for p in folder.glob(f"{stem.name}_*.zip") if (s := _steps_of(p, stem.name))
    )
    out: list[Checkpoint] = []
    want = _normalized(config)
    for steps, path in reversed(found):
        try:
            meta = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            continue  # no readable record: not a checkpoint to trust
        recorded = meta.get("train_config") if isinstance(meta, dict) else None
        if not isinstance(recorded, dict):
            continue
        if _normalized(recorded) != want:
            diff = "; ".join(_differing_keys(want, _normalized(recorded)))
            raise ConfigError(
                f"--resume: checkpoint {path} was trained with another config ({diff}); "
                "resume with the same config and seed, or train into another --out"
            )
        wall = meta.get("wall_seconds")
        out.append(Checkpoint(path, steps, float(wall) if wall is not None else None))
    if not out:
        raise ConfigError(
            f"--resume: no checkpoint of {stem.name} in {folder}; start without --resume"
        )
    return out


def resume_seed(seed: int, timesteps: int) -> int:
    """The env / torch seed of a run resumed at ``timesteps`` (differs from the first part)."""
    return int(np.random.SeedSequence([seed, timesteps]).generate_state(1)[0])


def _rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """(comment lines, complete rows) of a monitor CSV; a missing file has neither."""
    if not path.is_file():
        return [], []
    with path.open(encoding="utf-8") as fh:
        lines = fh.readlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if not ln.startswith("#")]
    rows = [
        r for r in csv.DictReader(body) if r.get("car") not in (None, "") and r.get("total_steps")
    ]
    return comments, rows


class MonitorMerge:
    """Keeps ``NAME.monitor.csv`` covering a resumed run (module doc).

    ``prefix`` rows are the first parts' episodes up to the checkpoint; ``part`` is the
    monitor the resumed env writes, its samples and seconds counted from the checkpoint.
    """

    def __init__(self, monitor: Path, checkpoint: Checkpoint) -> None:
        self.monitor = monitor
        self.part = monitor.with_name(monitor.name.replace(".monitor.csv", ".monitor.part.csv"))
        self.steps = checkpoint.timesteps
        comments, rows = _rows(monitor)
        self.comments = comments
        self.prefix = [r for r in rows if int(r["total_steps"]) <= self.steps]
        last_t = float(self.prefix[-1]["t"]) if self.prefix else 0.0
        self.seconds = checkpoint.wall_seconds if checkpoint.wall_seconds is not None else last_t
        self.fields = list(rows[0]) if rows else None

    def write(self) -> Path:
        """Rewrite the monitor: the prefix rows, then the part's rows shifted (atomic)."""
        _, part_rows = _rows(self.part)
        fields = self.fields or (list(part_rows[0]) if part_rows else None)
        buf = io.StringIO()
        buf.writelines(self.comments)
        if fields is not None:
            writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
            writer.writeheader()
            writer.writerows(self.prefix)
            for row in part_rows:
                shifted = dict(row)
                shifted["total_steps"] = str(int(row["total_steps"]) + self.steps)
                shifted["t"] = str(round(float(row["t"]) + self.seconds, 6))
                writer.writerow(shifted)
        return write_text_atomic(self.monitor, buf.getvalue())

    def finish(self) -> None:
        """Merge a last time and remove the part file."""
        self.write()
        if self.part.exists():
            os.remove(self.part)
