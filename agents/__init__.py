"""agents: the DSBP expert, RL baselines and the planner-vs-RL evaluation.

Public names are resolved lazily (``import agents`` imports neither torch nor the planners).
"""

from __future__ import annotations

from dsbp_env.lazy_names import lazy_attributes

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


__getattr__, __dir__ = lazy_attributes("agents", _LAZY, globals())
