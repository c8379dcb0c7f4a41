"""Every shipped ``.npz`` model (SB3 exports and BenchMARL actors) loads and drives, in NumPy."""

from __future__ import annotations

import pytest

import dsbp_env
from agents.evaluation.heldout import load_heldout
from agents.policies import make_policy
from agents.policies.numpy_policy import NumpyActorPolicy
from agents.policies.registry import MARL_MODELS, MODELS_DIR

NPZ_MODELS = sorted(p.name for p in MODELS_DIR.glob("*.npz"))


def test_the_marl_models_are_shipped() -> None:
    for name in MARL_MODELS.values():
        assert name in NPZ_MODELS, name


@pytest.mark.parametrize("name", NPZ_MODELS)
def test_shipped_npz_loads_and_drives(name: str) -> None:
    path = MODELS_DIR / name
    assert path.stat().st_size < 2_000_000
    policy = NumpyActorPolicy(path)
    assert policy.actor.header["trained_on"]
    for scenario in ("intersection", "obstacle_rich", load_heldout("heldout4")[0]):
        env = dsbp_env.parallel_env(scenario, **{**policy.env_overrides(), "max_steps": 30})
        obs, _ = env.reset(seed=0)
        policy.reset(env, 0)  # checks the spaces and observation settings
        for _ in range(30):
            if not env.agents:
                break
            actions = policy.act(obs, env)
            assert set(actions) == set(env.agents)
            assert all(env.action_space(a).contains(actions[a]) for a in env.agents)
            obs, *_ = env.step(actions)


@pytest.mark.parametrize("kind", sorted(MARL_MODELS))
def test_marl_policy_specs(kind: str) -> None:
    policy = make_policy(kind)
    assert isinstance(policy, NumpyActorPolicy) and policy.algo == kind.upper()
    assert policy.actor.header["library"] == "benchmarl"
    assert policy.env_overrides()["normalize_observations"] is True
    with pytest.raises(ValueError, match="not MAPPO"):
        make_policy(f"mappo={MODELS_DIR / MARL_MODELS['ippo']}")
