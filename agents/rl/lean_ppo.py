"""Two per-call overheads of SB3's PPO on small batches that change no value.

* ``torch.distributions.Normal`` validates its parameters when it is made and every sample
  passed to ``log_prob`` (torch's default ``Distribution._validate_args``): about a fifth of
  the policy's forward pass in PPO's collection, where the batch is one row per car.
  :class:`UncheckedDiagGaussian` is SB3's diagonal Gaussian with the checks off.
* torch's Adam runs its single-tensor update on CPU unless told otherwise: a Python loop
  over the parameter tensors per gradient step. The multi-tensor (``foreach``) update does
  the same arithmetic in one call per operation.

The checks only read and the two Adam paths compute the same operations in the same order,
so training is bit-identical (``tests/agents/test_rl_lean_ppo.py``). What the checks would
catch still fails loudly: a policy that diverged to NaN gives NaN actions, which the env
refuses with a ``ValueError`` naming the world and car.
"""

from __future__ import annotations

import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.distributions import DiagGaussianDistribution


class UncheckedDiagGaussian(DiagGaussianDistribution):
    """``DiagGaussianDistribution`` whose ``Normal`` skips torch's argument validation."""

    def proba_distribution(
        self, mean_actions: torch.Tensor, log_std: torch.Tensor
    ) -> UncheckedDiagGaussian:
        """SB3's distribution, made with torch's default validation off (then restored); the
        ``Normal`` keeps validation off for its ``log_prob`` calls."""
        dist = torch.distributions.Distribution
        previous = dist._validate_args
        dist.set_default_validate_args(False)
        try:
            super().proba_distribution(mean_actions, log_std)
        finally:
            dist.set_default_validate_args(previous)
        self.distribution._validate_args = False
        return self


def lean_ppo(model: BaseAlgorithm) -> None:
    """Give ``model``'s policy :class:`UncheckedDiagGaussian` if it has SB3's diagonal
    Gaussian (a ``Box`` action space without gSDE; other distributions are left), and its
    optimizer the multi-tensor update if it is torch's Adam."""
    policy = model.policy
    current = getattr(policy, "action_dist", None)
    if type(current) is DiagGaussianDistribution:
        policy.action_dist = UncheckedDiagGaussian(current.action_dim)
    optimizer = getattr(policy, "optimizer", None)
    if type(optimizer) is torch.optim.Adam:
        for group in optimizer.param_groups:
            group["foreach"] = True
