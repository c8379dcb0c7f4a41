"""Read the monitor CSV that ``MultiCarVecEnv`` writes (one row per car episode), as SB3's
``common/monitor.py`` ``load_results`` reads its own."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

import numpy as np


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
