"""Aggregate per-episode metrics into one row per (scenario group, policy): CSV, JSON, Markdown.

Row fields (rates in [0, 1]; ``None`` where undefined):

* ``success_rate`` (episodes with every car at its goal) and its 95 % Wilson interval;
* ``car_success_rate``: fraction of all cars (pooled over episodes) that reached their goal;
* ``crash_obstacle_rate``, ``crash_vehicle_rate``, ``crash_boundary_rate``, ``timeout_rate``:
  fractions of all cars with that outcome (with ``car_success_rate`` they sum to 1);
  ``collision_episode_rate``: episodes with at least one collision of any kind;
* ``makespan_s``: mean (and std) over the SUCCESSFUL episodes of the time the last car arrived;
* ``path_length_m``: mean distance driven by the cars that reached their goal;
* ``min_separation_m``: mean over episodes of the per-episode least footprint distance, and
  ``min_separation_min_m`` the least over all episodes;
* ``return_mean`` / ``return_std``: episode return (sum over cars);
* ``compute_ms_per_decision``: total ``policy.act`` time / total ``act`` calls [ms];
  ``reset_ms``: mean ``policy.reset`` time (the expert's planning) [ms].
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.evaluation.metrics import EpisodeMetrics
from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env.errors import one_line

SUMMARY_FIELDS: tuple[str, ...] = (
    "scenario",
    "policy",
    "episodes",
    "n_scenarios",
    "cars",
    "success_rate",
    "success_ci95_low",
    "success_ci95_high",
    "car_success_rate",
    "crash_obstacle_rate",
    "crash_vehicle_rate",
    "crash_boundary_rate",
    "timeout_rate",
    "collision_episode_rate",
    "makespan_s",
    "makespan_std_s",
    "path_length_m",
    "min_separation_m",
    "min_separation_min_m",
    "return_mean",
    "return_std",
    "compute_ms_per_decision",
    "reset_ms",
    "steps_mean",
)
# Files derived from episodes.jsonl (removed before a run, so none is older than the records).
REPORT_FILES: tuple[str, ...] = (
    "summary.csv",
    "summary.json",
    "summary.md",
    "episodes.csv",
    "success_rate.png",
    "outcomes.png",
    "makespan.png",
)
EPISODE_CSV_FIELDS: tuple[str, ...] = (
    "group",
    "scenario",
    "scenario_index",
    "policy",
    "episode",
    "seed",
    "n_cars",
    "success",
    "per_car_success",
    "outcomes",
    "collisions_obstacle",
    "collisions_vehicle",
    "collisions_boundary",
    "timeouts",
    "makespan_s",
    "mean_path_length_m",
    "min_separation_m",
    "episode_return",
    "steps",
    "sim_time_s",
    "decisions",
    "compute_ms_per_decision",
    "reset_ms",
    "wall_s",
)


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95 % Wilson score interval of a binomial rate."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _std(values: Sequence[float]) -> float | None:
    return float(np.std(values)) if len(values) else None


def summarize_group(episodes: Sequence[EpisodeMetrics]) -> dict[str, Any]:
    """One summary row of the episodes of one (scenario group, policy)."""
    if not episodes:
        raise ValueError("summarize_group needs at least one episode")
    first = episodes[0]
    n = len(episodes)
    cars = sum(m.n_cars for m in episodes)
    succ = sum(m.success for m in episodes)
    low, high = wilson_interval(succ, n)
    outcomes = [o for m in episodes for o in m.outcomes]
    makespans = [m.makespan_s for m in episodes if m.makespan_s is not None]
    lengths = [
        length
        for m in episodes
        for length, ok in zip(m.path_length_m, m.per_car_success, strict=True)
        if ok
    ]
    seps = [m.min_separation_m for m in episodes if m.min_separation_m is not None]
    returns = [m.episode_return for m in episodes]
    decisions = sum(m.decisions for m in episodes)
    act_ms = sum(m.compute_ms_per_decision * m.decisions for m in episodes)
    n_cars = sorted({m.n_cars for m in episodes})
    return {
        "scenario": first.group,
        "policy": first.policy,
        "episodes": n,
        "n_scenarios": len({m.scenario_index for m in episodes}),
        "cars": str(n_cars[0]) if len(n_cars) == 1 else f"{n_cars[0]}-{n_cars[-1]}",
        "success_rate": succ / n,
        "success_ci95_low": low,
        "success_ci95_high": high,
        "car_success_rate": outcomes.count("goal") / cars,
        "crash_obstacle_rate": outcomes.count("obstacle") / cars,
        "crash_vehicle_rate": outcomes.count("vehicle") / cars,
        "crash_boundary_rate": outcomes.count("boundary") / cars,
        "timeout_rate": outcomes.count("timeout") / cars,
        "collision_episode_rate": sum(
            (m.collisions_obstacle + m.collisions_vehicle + m.collisions_boundary) > 0
            for m in episodes
        )
        / n,
        "makespan_s": _mean(makespans),
        "makespan_std_s": _std(makespans),
        "path_length_m": _mean(lengths),
        "min_separation_m": _mean(seps),
        "min_separation_min_m": float(min(seps)) if seps else None,
        "return_mean": _mean(returns),
        "return_std": _std(returns),
        "compute_ms_per_decision": act_ms / decisions if decisions else None,
        "reset_ms": _mean([m.reset_ms for m in episodes]),
        "steps_mean": _mean([float(m.steps) for m in episodes]),
    }


def summarize(
    episodes: Sequence[EpisodeMetrics],
    groups: Sequence[str] | None = None,
    policies: Sequence[str] | None = None,
) -> list[dict[str, Any]]:
    """Summary rows in (group, policy) order (the given orders, else first appearance)."""
    by_key: dict[tuple[str, str], list[EpisodeMetrics]] = {}
    for m in episodes:
        by_key.setdefault((m.group, m.policy), []).append(m)
    g_order = list(groups) if groups is not None else list(dict.fromkeys(m.group for m in episodes))
    p_order = (
        list(policies) if policies is not None else list(dict.fromkeys(m.policy for m in episodes))
    )
    return [summarize_group(by_key[(g, p)]) for g in g_order for p in p_order if (g, p) in by_key]


# ---------------------------------------------------------------------------- formats
def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list | tuple):
        return ";".join(str(_cell(v)) for v in value)
    return value


def rows_to_csv(rows: Sequence[dict[str, Any]], fields: Sequence[str]) -> str:
    """CSV text with the header ``fields`` (None as an empty cell, lists ``;``-joined)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(fields)
    for row in rows:
        writer.writerow([_cell(row.get(f)) for f in fields])
    return buf.getvalue()


def md_cell(text: object, limit: int = 200) -> str:
    """``text`` as one Markdown table cell: ``|`` escaped, line breaks as spaces, cut to
    ``limit`` characters."""
    s = " ".join(str(text).split())
    if len(s) > limit:
        s = s[: limit - 1] + "…"
    return s.replace("\\", "\\\\").replace("|", "\\|")


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f} %"


def _num(x: float | None, digits: int = 1) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary as a Markdown table (per-car crash rates: obstacle / vehicle / boundary)."""
    head = (
        "| scenario | policy | episodes | success | car success | crash obst. / veh. / bound."
        " | timeout | makespan [s] | path [m] | min sep. [m] | return | ms / decision "
        "| reset [ms] |"
    )
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        crash = " / ".join(
            _pct(r[k]) for k in ("crash_obstacle_rate", "crash_vehicle_rate", "crash_boundary_rate")
        )
        lines.append(
            f"| {md_cell(r['scenario'])} | {md_cell(r['policy'])} | {r['episodes']} "
            f"| {_pct(r['success_rate'])} "
            f"| {_pct(r['car_success_rate'])} | {crash} | {_pct(r['timeout_rate'])} "
            f"| {_num(r['makespan_s'])} | {_num(r['path_length_m'])} "
            f"| {_num(r['min_separation_m'], 2)} | {_num(r['return_mean'])} "
            f"| {_num(r['compute_ms_per_decision'], 2)} | {_num(r['reset_ms'], 0)} |"
        )
    return "\n".join(lines) + "\n"


def summary_document(rows: Sequence[dict[str, Any]], meta: dict[str, Any]) -> dict[str, Any]:
    """The JSON document of an evaluation: ``meta`` (settings, files) and the ``rows``."""
    return {"meta": dict(meta), "rows": [dict(r) for r in rows]}


def remove_report(out_dir: str | os.PathLike[str]) -> None:
    """Delete the ``REPORT_FILES`` of an earlier run in ``out_dir`` (before the records change,
    so that a failed run never leaves a summary of other records)."""
    for name in REPORT_FILES:
        (Path(out_dir) / name).unlink(missing_ok=True)


def write_report(
    episodes: Sequence[EpisodeMetrics],
    out_dir: str | os.PathLike[str],
    meta: dict[str, Any] | None = None,
    groups: Sequence[str] | None = None,
    policies: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Write ``summary.csv``, ``summary.json``, ``summary.md`` and ``episodes.csv`` (atomic).

    Returns the paths by kind (``csv``, ``json``, ``markdown``, ``episodes_csv``).
    """
    out = Path(out_dir)
    rows = summarize(episodes, groups, policies)
    doc = summary_document(rows, meta or {})
    title = "# Evaluation\n\n"
    if meta and meta.get("command"):
        title += f"    {one_line(meta['command'])}\n\n"
    if meta and meta.get("machine"):
        title += f"Machine: {meta['machine']}.\n\n"
    return {
        "csv": write_text_atomic(out / "summary.csv", rows_to_csv(rows, SUMMARY_FIELDS)),
        "json": write_text_atomic(
            out / "summary.json", json.dumps(doc, indent=2, allow_nan=False) + "\n"
        ),
        "markdown": write_text_atomic(out / "summary.md", title + markdown_table(rows)),
        "episodes_csv": write_text_atomic(
            out / "episodes.csv", rows_to_csv([m.to_dict() for m in episodes], EPISODE_CSV_FIELDS)
        ),
    }
