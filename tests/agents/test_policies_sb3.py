"""SB3Policy and make_policy: loading, acting in both action types, and every bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

import dsbp_env
from agents.policies import POLICY_NAMES, Policy, make_policy
from agents.policies.sb3_policy import MissingModelError, SB3Policy

torch.set_num_threads(1)


@pytest.fixture
def model_zip(tiny_model_zip: Path) -> Path:
    """The shared tiny PPO model (``tests/conftest.py``)."""
    return tiny_model_zip


def matching_env(policy: SB3Policy, scenario: str = "intersection", **kw):
    return dsbp_env.parallel_env(scenario, **{**policy.env_overrides(), **kw})


@pytest.mark.parametrize("action_type", ["physical", "normalized"])
def test_acts_in_the_env_action_space_like_the_model(model_zip, action_type: str) -> None:
    pol = make_policy(f"ppo={model_zip}")
    assert isinstance(pol, Policy) and pol.name == "ppo:tiny"
    assert pol.env_overrides()["normalize_observations"] is True
    env = matching_env(pol, action_type=action_type)  # 4 cars: the shared policy generalises
    obs, _ = env.reset(seed=0)
    pol.reset(env, 0)
    actions = pol.act(obs, env)
    assert set(actions) == set(env.agents)
    raw, _ = pol.model.predict(np.stack([obs[a] for a in env.agents]), deterministic=True)
    for j, a in enumerate(env.agents):
        assert env.action_space(a).contains(actions[a])
        if action_type == "normalized":
            np.testing.assert_allclose(actions[a], np.clip(raw[j], -1, 1), atol=1e-6)
        else:
            u = np.clip(raw[j], -1, 1)
            np.testing.assert_allclose(actions[a], [0.6 * u[0], 10.0 * (u[1] + 1)], atol=1e-5)
    np.testing.assert_array_equal(pol.act(obs, env)["car_0"], actions["car_0"])  # deterministic
    while env.agents:  # a whole episode runs
        obs, *_ = env.step(pol.act(obs, env))


def test_algorithm_from_config_json_and_sb3_spec(model_zip) -> None:
    assert make_policy(f"sb3={model_zip}").algo == "PPO"
    assert make_policy(f"bc={model_zip.with_suffix('')}").algo == "PPO"  # .zip optional


def test_missing_model_file(tmp_path) -> None:
    with pytest.raises(MissingModelError, match=r"nope\.zip") as info:
        make_policy(f"ppo={tmp_path / 'nope.zip'}")
    assert isinstance(info.value, FileNotFoundError) and isinstance(info.value, ValueError)


def test_model_without_config_needs_the_algorithm(model_zip, tmp_path) -> None:
    bare = tmp_path / "bare.zip"
    shutil.copy(model_zip, bare)
    with pytest.raises(ValueError, match="SB3 algorithm"):
        make_policy(f"sb3={bare}")
    assert make_policy(f"ppo={bare}").algo == "PPO"
    with pytest.raises(ValueError, match=r"cannot load .* as an SB3 SAC"):
        make_policy(f"sac={bare}")


def test_observation_shape_mismatch_names_both_shapes(model_zip) -> None:
    pol = make_policy(f"ppo={model_zip}")
    env = matching_env(pol, "narrow_passage", lidar_beams=16)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(62,\).*'narrow_passage'.*\(46,\)"):
        pol.reset(env, 0)


def test_observation_settings_mismatch_names_the_key(model_zip) -> None:
    pol = make_policy(f"ppo={model_zip}")
    env = dsbp_env.parallel_env("narrow_passage")  # raw observations, same shape
    env.reset(seed=0)
    with pytest.raises(ValueError, match="normalize_observations: model True vs env False"):
        pol.reset(env, 0)


def test_action_shape_mismatch(model_zip, monkeypatch) -> None:
    pol = make_policy(f"ppo={model_zip}")
    env = matching_env(pol, "narrow_passage")
    env.reset(seed=0)
    from gymnasium import spaces

    monkeypatch.setattr(pol.model, "action_space", spaces.Box(-1, 1, (3,)))
    with pytest.raises(ValueError, match=r"\(3,\).*\(2,\)"):
        pol.check_env(env)


@pytest.mark.parametrize(
    ("spec", "exc", "match"),
    [
        ("ppx", ValueError, "unknown policy 'ppx'.*random, naive, dsbp, ppo, sac"),
        ("random=3", ValueError, "takes no argument"),
        ("ppo=", ValueError, "empty path"),
        ("sb3", ValueError, "needs a path"),
        (3, TypeError, "must be a str"),
    ],
)
def test_registry_errors(spec, exc, match: str) -> None:
    with pytest.raises(exc, match=match):
        make_policy(spec)


def test_registry_builds_baselines() -> None:
    assert set(POLICY_NAMES) >= {"random", "naive", "dsbp", "ppo", "sac"}
    assert make_policy("random", seed=1).name == "random"
    assert make_policy(" Naive ").name == "naive"


def test_dsbp_spec_imports_the_expert_lazily() -> None:
    try:
        import agents.expert  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError):
            make_policy("dsbp")
        return
    assert isinstance(make_policy("dsbp"), Policy)
