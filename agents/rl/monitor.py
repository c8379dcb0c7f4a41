"""Read the monitor CSV that ``MultiCarVecEnv`` writes (one row per car episode), as SB3's
``common/monitor.py`` ``load_results`` reads its own, and bin it into a small learning curve
(``NAME.curve.csv``)."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

import numpy as np

from dsbp_env._util.atomic_io import write_text_atomic


def monitor_stats(monitor: str | os.PathLike[str], last: int = 500) -> dict[str, Any]:
    """Mean return and success rate over the last ``last`` car episodes of a monitor CSV."""
    rows = read_monitor(monitor)
    if not rows:
        return {"episodes": 0}
    tail = rows[-last:]
    return {
        "episodes": len(rows),
        "window": len(tail),
        "mean_return": round(float(np.mean([r["r"] for r in tail])), 3),
        "success_rate": round(float(np.mean([r["success"] for r in tail])), 4),
        "collision_rate": round(float(np.mean([bool(r["collision"]) for r in tail])), 4),
        "mean_length": round(float(np.mean([r["l"] for r in tail])), 1),
    }


def read_monitor(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rows of a monitor CSV written by ``MultiCarVecEnv`` (numbers converted)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no monitor CSV at {p}")
    with p.open(encoding="utf-8") as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    rows = []
    for row in csv.DictReader(lines):
        if row.get("total_steps") in (None, ""):
            continue  # a line cut off by an interrupted run
        rows.append(
            {
                "r": float(row["r"]),
                "l": int(row["l"]),
                "t": float(row["t"]),
                "success": int(row["success"]),
                "collision": row["collision"],
                "total_steps": int(row["total_steps"]),
            }
        )
    return rows


CURVE_FIELDS: tuple[str, ...] = (
    "iteration",
    "samples",
    "wall_s",
    "car_episodes",
    "goal_rate",
    "collision_rate",
    "mean_return",
)


def monitor_curve(monitor: str | os.PathLike[str], every: int) -> list[dict[str, Any]]:
    """The learning curve of a monitor CSV in bins of ``every`` samples: per bin the samples
    at its end, the seconds of its last car episode and the goal rate, collision rate and mean
    return of the car episodes that ended in it (empty bins are left out).

    It has the columns ``dsbp marl curves`` reads (``samples``, ``wall_s``, ``goal_rate``), at
    a small fraction of the monitor's size.
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"every must be an int >= 1 (samples per row), got {every!r}")
    bins: dict[int, list[dict[str, Any]]] = {}
    for row in read_monitor(monitor):
        bins.setdefault(max(row["total_steps"] - 1, 0) // every, []).append(row)
    return [
        {
            "iteration": k,
            "samples": (k + 1) * every,
            "wall_s": round(rows[-1]["t"], 2),
            "car_episodes": len(rows),
            "goal_rate": round(float(np.mean([r["success"] for r in rows])), 4),
            "collision_rate": round(float(np.mean([bool(r["collision"]) for r in rows])), 4),
            "mean_return": round(float(np.mean([r["r"] for r in rows])), 3),
        }
        for k, rows in sorted(bins.items())
    ]


def write_monitor_curve(
    monitor: str | os.PathLike[str], out: str | os.PathLike[str], every: int
) -> Path:
    """Write :func:`monitor_curve` as a CSV (atomic); returns ``out``."""
    rows = monitor_curve(monitor, every)
    lines = [",".join(CURVE_FIELDS)] + [",".join(str(r[f]) for f in CURVE_FIELDS) for r in rows]
    return write_text_atomic(out, "\n".join(lines) + "\n")
