"""``evaluate``: the whole evaluation in one call (episodes, report files, figures)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from agents.evaluation.figures import write_figures
from agents.evaluation.report import remove_report, summarize, summary_document, write_report
from agents.evaluation.runner import (
    Backend,
    EvaluationConfig,
    EvaluationResult,
    PolicyEntry,
    prepare_policies,
    run_evaluation,
)
from agents.evaluation.scenarios import ScenarioGroup, check_unique, resolve_scenario
from dsbp_env._util.machine_info import machine_summary


@dataclass
class EvaluationReport:
    """An evaluation's episodes, its summary rows and the files written."""

    result: EvaluationResult
    rows: list[dict[str, Any]]
    files: dict[str, Path]
    document: dict[str, Any]  # the content of summary.json (what --json prints)


def _entries(policies: Sequence[str | PolicyEntry]) -> tuple[PolicyEntry, ...]:
    out = []
    for p in policies:
        if isinstance(p, PolicyEntry):
            out.append(p)
        elif isinstance(p, str):
            out.append(PolicyEntry(spec=p))
        else:
            raise TypeError(
                f"a policy must be a spec string such as 'naive' or a PolicyEntry, "
                f"got {type(p).__name__}"
            )
    return tuple(out)


def _meta(
    result: EvaluationResult, files: dict[str, Path], command: str | None = None
) -> dict[str, Any]:

    cfg = asdict(result.config)
    return {
        "command": command,
        "machine": machine_summary(),
        "scenarios": [
            {"name": g.name, "spec": g.spec, "n_scenarios": len(g.scenarios)} for g in result.groups
        ],
        "policies": list(result.labels),
        "episodes_per_scenario": cfg["episodes"],
        "seed": cfg["seed"],
        "workers": cfg["workers"],
        "env": cfg["env"],
        "files": {k: str(v) for k, v in sorted(files.items())},
    }


def evaluate(
    scenarios: Sequence[str | ScenarioGroup],
    policies: Sequence[str | PolicyEntry],
    out_dir: str | os.PathLike[str],
    *,
    episodes: int = 10,
    seed: int = 0,
    workers: int = 1,
    video: bool = False,
    figures: bool = True,
    progress: bool = True,
    resume: bool = False,
    env: dict[str, Any] | None = None,
    command: str | None = None,
    backend: Backend | None = None,
) -> EvaluationReport:
    """Evaluate every policy on every scenario and write the report to ``out_dir``.

    ``scenarios`` are ``--scenario`` strings (see ``agents.evaluation.scenarios``) or groups;
    ``policies`` are ``make_policy`` specs (``"dsbp"``, ``"ppo=agents/models/ppo_2car.zip"``,
    ``"random"`` …) or ``PolicyEntry`` objects. Files: ``episodes.jsonl`` (streamed),
    ``episodes.csv``, ``summary.csv``, ``summary.json``, ``summary.md``, the bar charts
    ``success_rate.png``, ``outcomes.png``, ``makespan.png`` (``figures``) and with ``video``
    ``videos/<scenario>__<policy>.mp4``. Bad input raises a ValueError naming it. ``backend``
    runs the episodes elsewhere, e.g. ``RayBackend("auto")`` on a Ray cluster (default:
    ``workers`` local processes).
    """
    config = EvaluationConfig(
        episodes=episodes,
        seed=seed,
        workers=workers,
        video=video,
        progress=progress,
        env=dict(env or {}),
    )
    if isinstance(scenarios, str):
        scenarios = [scenarios]
    if isinstance(policies, str):
        policies = [policies]
    groups = check_unique(
        tuple(g if isinstance(g, ScenarioGroup) else resolve_scenario(g) for g in scenarios)
    )
    names = [g.name for g in groups]
    entries = _entries(policies)
    labels = prepare_policies(entries, groups, config.env)
    if Path(out_dir).is_dir():
        remove_report(out_dir)
    result = run_evaluation(
        groups, entries, config, out_dir, resume=resume, labels=labels, backend=backend
    )
    files: dict[str, Path] = {"episodes_jsonl": result.episodes_path}
    rows = summarize(result.episodes, names, labels)
    if figures:
        files.update(write_figures(rows, out_dir))
    for (group, label), path in result.videos.items():
        files[f"video:{group}:{label}"] = path
    meta = _meta(result, files, command)
    files.update(write_report(result.episodes, out_dir, meta, names, labels))
    return EvaluationReport(result, rows, files, summary_document(rows, meta))
