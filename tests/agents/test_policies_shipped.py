"""The model files shipped in agents/models/: small, documented, and usable on every scenario."""

from __future__ import annotations

import json

import pytest
import torch

import dsbp_env
from agents.policies import make_policy
from agents.policies.registry import MODELS_DIR, SHIPPED_MODELS

torch.set_num_threads(1)


def test_registry_defaults_are_shipped() -> None:
    for name in SHIPPED_MODELS.values():
        assert (MODELS_DIR / name).is_file(), name


@pytest.mark.parametrize("name", sorted(p.name for p in MODELS_DIR.glob("*.zip")))
def test_shipped_model_loads_and_drives_the_builtin_scenarios(name: str) -> None:
    path = MODELS_DIR / name
    assert path.stat().st_size < 5_000_000
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["observation_shape"] == [62] and meta["train_config"]["n_cars"] >= 1
    assert "evaluation" in meta
    policy = make_policy(f"sb3={path}")
    for scenario in ("narrow_passage", "obstacle_rich", "intersection"):
        env = dsbp_env.parallel_env(scenario, **policy.env_overrides())
        obs, _ = env.reset(seed=0)
        policy.reset(env, 0)  # checks the spaces and observation settings
        actions = policy.act(obs, env)
        assert all(env.action_space(a).contains(actions[a]) for a in env.agents)
