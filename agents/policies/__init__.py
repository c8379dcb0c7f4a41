"""One policy interface for every driver of the env: expert, SB3 models (or their NumPy
``.npz`` export), random, naive.

``make_policy(spec)`` builds any of them from a short string (see ``registry``).
"""

from agents.policies.naive_policy import NaivePolicy
from agents.policies.numpy_policy import NumpyActorPolicy
from agents.policies.protocol import BasePolicy, Policy, policy_env_overrides, policy_overlays
from agents.policies.random_policy import RandomPolicy
from agents.policies.registry import POLICY_NAMES, make_policy
from agents.policies.sb3_policy import SB3Policy  # torch loads when a model is

__all__ = [
    "POLICY_NAMES",
    "BasePolicy",
    "NaivePolicy",
    "NumpyActorPolicy",
    "Policy",
    "RandomPolicy",
    "SB3Policy",
    "make_policy",
    "policy_env_overrides",
    "policy_overlays",
]
