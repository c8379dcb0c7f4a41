"""Witness plans of the benchmark instances: a verified plan shows that an instance is solvable.

A witness is one plan of one instance (category, seed) that passed the exact checks of
:func:`planners.experiments.benchmark_set.verify` every 0.02 s, *including* the check with every
car parked at its goal, so it is a solution under both goal policies. It is stored as JSON
(one file per category, ``{seed: record}``): per car the path poses ``(t, x, y, theta)``
rounded to 0.1 mm / 1e-5 rad and the timing knots ``(t, s, v)``; :func:`from_record` rebuilds
the timed trajectories exactly as stored, and :func:`check` re-verifies them, so the stored
plan itself is the witness (not the plan before rounding).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from dsbp_env._util.atomic_io import write_text_atomic
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory


def to_record(trajectories: list[TimedTrajectory], mode: str, policy: str) -> dict[str, Any]:
    """A JSON-able record of a plan (poses rounded as documented above)."""
    cars = []
    for tr in trajectories:
        p = tr.path
        cars.append({
            "t": np.round(p.t, 4).tolist(),
            "pose": np.column_stack([np.round(p.states[:, :2], 4),
                                     np.round(p.states[:, 2], 5)]).tolist(),
            "knots": np.round(np.column_stack([tr.t_knots, tr.s_knots, tr.v_knots]), 6)
            .tolist(),
            "length": tr.length, "width": tr.width, "vehicle": tr.vehicle, "parks": tr.parks,
        })
    return {"mode": mode, "goal_policy": policy, "cars": cars}


def from_record(record: dict[str, Any]) -> list[TimedTrajectory]:
    """The timed trajectories of a record (as stored, after rounding)."""
    out = []
    for car in record["cars"]:
        pose = np.asarray(car["pose"], dtype=np.float64)
        states = np.zeros((pose.shape[0], 6))
        states[:, :3] = pose
        path = Trajectory(np.asarray(car["t"], dtype=np.float64), states,
                          np.zeros(pose.shape[0]))
        knots = np.asarray(car["knots"], dtype=np.float64)
        s = np.clip(knots[:, 1], 0.0, path.length)
        t, v = knots[:, 0], knots[:, 2]
        if t.size > 1:  # rounding moves the knots a little: keep them consistent
            s = np.concatenate([[s[0]], s[0] + np.cumsum(0.5 * (v[:-1] + v[1:]) * np.diff(t))])
            s = np.minimum(s, path.length)
        out.append(TimedTrajectory(path, t, s, v, length=car["length"], width=car["width"],
                                   vehicle=car["vehicle"], parks=car["parks"]))
    return out


def load(folder: Path, category: str) -> dict[int, dict[str, Any]]:
    """The witnesses of ``category`` in ``folder`` ({} if there is no file)."""
    path = Path(folder) / f"{category}.json"
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"cannot read witnesses {path}: {exc}") from exc
    return {int(k): v for k, v in data.items()}


def save(folder: Path, category: str, witnesses: dict[int, dict[str, Any]]) -> Path:
    """Write the witnesses of ``category`` (atomically) and return the file."""
    path = Path(folder) / f"{category}.json"
    text = json.dumps({str(k): witnesses[k] for k in sorted(witnesses)},
                      separators=(",", ":"))
    write_text_atomic(path, text + "\n")
    return path
