"""agents: the DSBP expert, RL baselines and the planner-vs-RL evaluation.

Public names are resolved lazily (``import agents`` imports neither torch nor the planners).
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY: dict[str, str] = {
    "DSBPExpert": "agents.expert",
    "ExpertConfig": "agents.expert",
    "Policy": "agents.policies",
    "BasePolicy": "agents.policies",
    "NaivePolicy": "agents.policies",
    "RandomPolicy": "agents.policies",
    "make_policy": "agents.policies",
    "evaluate": "agents.evaluation",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'agents' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
