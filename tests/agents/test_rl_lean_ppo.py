"""PPO without torch's distribution checks and with Adam's foreach update: the same
training, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers.rl import tiny_config
from stable_baselines3.common.distributions import DiagGaussianDistribution

from agents.rl.builders import build_model, make_training_env
from agents.rl.lean_ppo import UncheckedDiagGaussian, lean_ppo

torch.set_num_threads(1)


def _trained(lean: bool) -> tuple[list[np.ndarray], list[float]]:
    config = tiny_config(n_envs=2, timesteps=192)
    env = make_training_env(config)
    model = build_model(config, env)
    if not lean:  # back to SB3's own distribution (torch validates) and torch's default Adam
        model.policy.action_dist = DiagGaussianDistribution(2)
        for group in model.policy.optimizer.param_groups:
            group["foreach"] = None
    assert isinstance(model.policy.action_dist, UncheckedDiagGaussian) == lean
    model.learn(config.timesteps)
    env.close()
    weights = [p.detach().numpy().copy() for p in model.policy.parameters()]
    return weights, [float(x) for x in model.rollout_buffer.log_probs.ravel()]


def test_training_is_bit_identical() -> None:
    default, lean = _trained(False), _trained(True)
    for a, b in zip(default[0], lean[0], strict=True):
        np.testing.assert_array_equal(a, b)
    assert default[1] == lean[1]


def test_checks_are_off_for_the_policy_only() -> None:
    dist = torch.distributions.Distribution
    assert dist._validate_args  # torch's default
    gauss = UncheckedDiagGaussian(2)
    gauss.proba_distribution(torch.zeros(3, 2), torch.zeros(2))
    assert dist._validate_args  # restored
    # A sample outside the support would raise with validation; here it is only computed.
    assert torch.isnan(gauss.distribution.log_prob(torch.full((3, 2), float("nan")))).all()
    with pytest.raises(ValueError, match="loc"):
        torch.distributions.Normal(torch.full((1,), float("nan")), torch.ones(1))


def test_nan_policy_is_still_refused_by_the_env() -> None:
    """What torch's check would catch (a diverged policy) still fails with a domain error."""
    config = tiny_config()
    env = make_training_env(config)
    model = build_model(config, env)
    with torch.no_grad():
        for p in model.policy.action_net.parameters():
            p.fill_(float("nan"))
    with pytest.raises(ValueError, match="not finite"):
        model.learn(64)
    env.close()


def test_sac_is_left_alone() -> None:
    config = tiny_config(algo="sac")
    env = make_training_env(config)
    model = build_model(config, env)
    dist = type(model.policy.actor.action_dist)
    foreach = [g.get("foreach") for g in model.policy.actor.optimizer.param_groups]
    lean_ppo(model)
    assert type(model.policy.actor.action_dist) is dist
    assert [g.get("foreach") for g in model.policy.actor.optimizer.param_groups] == foreach
    env.close()
