"""One policy interface for every driver of the env: expert, SB3 models (or their NumPy
``.npz`` export), random, naive.

``make_policy(spec)`` builds any of them from a short string (see ``registry``).
"""

from agents.policies.naive_policy import NaivePolicy
from agents.policies.numpy_policy import NumpyActorPolicy
from agents.policies.protocol import BasePolicy, Policy, policy_env_overrides, policy_overlays
from agents.policies.random_policy import RandomPolicy
from agents.policies.registry import POLICY_NAMES, make_policy

__all__ = [
    "POLICY_NAMES",
    "BasePolicy",
    "NaivePolicy",
    "NumpyActorPolicy",
    "Policy",
    "RandomPolicy",
    "make_policy",
    "policy_env_overrides",
    "policy_overlays",
]


def __getattr__(name: str) -> object:
    if name == "SB3Policy":  # needs the rl extra (stable-baselines3, torch)
        from agents.policies.sb3_policy import SB3Policy

        return SB3Policy
    raise AttributeError(f"module 'agents.policies' has no attribute {name!r}")
