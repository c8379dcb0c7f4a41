"""Fingerprints of evaluation episodes, and the check that lets a run resume an earlier one.

Every record of ``episodes.jsonl`` carries the fingerprint of what decided its episode:

* ``package``: the dsbp version;
* ``env``: the evaluation's ``EnvConfig`` overrides as given (for example ``max_steps``), and
  ``env_config``: a digest of the complete ``EnvConfig`` of the episode's env;
* ``scenario``: a digest of the scenario group's content (a procedural set: its generator
  arguments, which fix its maps for a package version);
* ``policy``: a digest of the policy's description (``policy.fingerprint()`` when it has one,
  for an SB3 model the SHA-256 of the zip and its recorded settings; else its type and config).

A resumed run keeps an earlier record only if the record belongs to the same evaluation (same
group, scenario index, policy label, episode and seed) and its fingerprint equals the one the
episode would have now; any difference raises ``ResumeMismatch`` naming what differs.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Mapping
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

from agents.evaluation.metrics import EpisodeMetrics
from agents.evaluation.scenarios import ProceduralScenarios, ScenarioGroup
from agents.policies.protocol import Policy
from dsbp_env.envs.config import EnvConfig

FINGERPRINT_KEY = "fingerprint"
_MISSING = "<not set>"


class ResumeMismatch(ValueError):
    """The records of an earlier run were made with other settings than this run's."""


def digest(value: Any) -> str:
    """A short SHA-256 of ``value``'s canonical JSON (sorted keys)."""
    text = json.dumps(value, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def package_version() -> str:
    """The installed dsbp version (``"unknown"`` when not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("dsbp")
    except PackageNotFoundError:
        return "unknown"


def scenario_digest(group: ScenarioGroup) -> str:
    """A digest of the group's scenarios (a procedural set: its generator arguments)."""
    scenarios = group.scenarios
    if isinstance(scenarios, ProceduralScenarios):
        return digest(
            {"procedural": [scenarios.count, scenarios.n_cars, scenarios.obstacles, scenarios.seed]}
        )
    return digest([s.to_dict() for s in scenarios])


def policy_description(policy: Policy) -> Any:
    """What decides the policy's actions: ``policy.fingerprint()``, else its type and config."""
    method = getattr(policy, "fingerprint", None)
    if callable(method):
        return method()
    config = getattr(policy, "config", None)
    if is_dataclass(config) and not isinstance(config, type):
        config = asdict(config)
    kind = type(policy)
    return {"type": f"{kind.__module__}.{kind.__qualname__}", "config": config}


def episode_fingerprint(
    group: ScenarioGroup, policy: Policy, env: dict[str, Any], env_kwargs: dict[str, Any]
) -> dict[str, Any]:
    """The fingerprint of an episode of ``policy`` on ``group`` (``env``: the evaluation's
    overrides; ``env_kwargs``: every key the env is built with)."""

    env = json.loads(json.dumps(env, sort_keys=True, default=repr))  # as read back from JSON
    return {
        "package": package_version(),
        "env": env,
        "env_config": digest(EnvConfig.from_dict(dict(env_kwargs)).to_dict()),
        "scenario": scenario_digest(group),
        "policy": digest(policy_description(policy)),
    }


def differences(recorded: Any, expected: dict[str, Any]) -> list[str]:
    """What differs between a record's fingerprint and this run's, in words (empty: none)."""
    if not isinstance(recorded, dict):
        return ["the records have no fingerprint (written by an older version)"]
    out = []
    if recorded.get("package") != expected["package"]:
        out.append(f"package version {recorded.get('package')} vs {expected['package']} now")
    out += _env_differences(recorded.get("env"), expected["env"])
    if not out and recorded.get("env_config") != expected["env_config"]:
        out.append("the env settings (the policy's or the defaults)")
    if recorded.get("scenario") != expected["scenario"]:
        out.append("the scenario content")
    if recorded.get("policy") != expected["policy"]:
        out.append("the policy (its model file or settings)")
    return out


def _env_differences(recorded: Any, expected: dict[str, Any]) -> list[str]:
    if not isinstance(recorded, dict):
        return ["the env settings"]
    keys = sorted(set(recorded) | set(expected))
    return [
        f"env {k}: {recorded.get(k, _MISSING)!r} in the records vs "
        f"{expected.get(k, _MISSING)!r} now"
        for k in keys
        if recorded.get(k, _MISSING) != expected.get(k, _MISSING)
    ]


def check_resumable(
    path: Any, group: str, label: str, recorded: Any, expected: dict[str, Any]
) -> None:
    """Raise ``ResumeMismatch`` if a record of (group, label) in ``path`` was made otherwise."""
    diff = differences(recorded, expected)
    if diff:
        raise ResumeMismatch(
            f"cannot resume from {path}: its episodes of policy {label!r} on {group!r} were run "
            f"with other settings ({'; '.join(diff)}); run again without resuming (it starts "
            "over) or with the earlier settings"
        )


# ---------------------------------------------------------------------------- records
def record_line(metrics: EpisodeMetrics, fingerprint: dict[str, Any]) -> str:
    """One line of ``episodes.jsonl``: the episode's metrics and its fingerprint."""
    return json.dumps({**metrics.to_dict(), FINGERPRINT_KEY: fingerprint}, allow_nan=False)


def load_records(path: str | os.PathLike[str]) -> list[tuple[EpisodeMetrics, Any]]:
    """(metrics, fingerprint or None) of every line of ``episodes.jsonl``.

    An incomplete LAST line (written when a run was cut off) is skipped; a malformed line
    elsewhere raises a ValueError naming the line.
    """
    path = Path(path)
    lines = path.read_text(encoding="utf-8").split("\n")
    out: list[tuple[EpisodeMetrics, Any]] = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            data = json.loads(line)
            fingerprint = data.pop(FINGERPRINT_KEY, None) if isinstance(data, dict) else None
            out.append((EpisodeMetrics.from_dict(data), fingerprint))
        except (json.JSONDecodeError, ValueError, TypeError, AttributeError) as exc:
            if number == len(lines):
                break
            raise ValueError(f"{path}: line {number} is not an episode record: {exc}") from None
    return out


def resumed_episodes(
    path: Path,
    wanted: Callable[[EpisodeMetrics], bool],
    expected: Mapping[tuple[str, str], dict[str, Any]],
) -> dict[tuple[str, int, str, int], EpisodeMetrics]:
    """The records in ``path`` of episodes this run ``wanted``, by key; a wanted record whose
    fingerprint differs from ``expected[(group, policy)]`` raises ``ResumeMismatch``."""
    done: dict[tuple[str, int, str, int], EpisodeMetrics] = {}
    for metrics, fingerprint in load_records(path):
        if not wanted(metrics):
            continue
        check_resumable(
            path,
            metrics.group,
            metrics.policy,
            fingerprint,
            expected[(metrics.group, metrics.policy)],
        )
        done[metrics.key] = metrics
    return done
