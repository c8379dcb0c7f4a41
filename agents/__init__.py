"""agents: the DSBP expert, RL baselines and the planner-vs-RL evaluation.

``import agents`` needs no optional extra: torch and stable-baselines3 load when an SB3 model
is used or trained, and ``agents.marl``'s libraries when its names are first used.
"""

from __future__ import annotations

from agents.evaluation import evaluate
from agents.expert import DSBPExpert, ExpertConfig
from agents.policies import BasePolicy, NaivePolicy, Policy, RandomPolicy, make_policy

__all__ = [
    "BasePolicy",
    "DSBPExpert",
    "ExpertConfig",
    "NaivePolicy",
    "Policy",
    "RandomPolicy",
    "evaluate",
    "make_policy",
]
