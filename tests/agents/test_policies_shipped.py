"""The model files shipped in agents/models/: small, documented, and usable on every scenario."""

from __future__ import annotations

import json
import math
from pathlib import Path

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


SAME_SHAPE_CHANGES = [
    ("observations", ["goal", "ego", "lidar", "neighbors"]),
    ("lidar_range", 100.0),
    ("lidar_fov", math.pi),
    ("control_period", 0.2),
]


@pytest.mark.parametrize("name", sorted(p.name for p in MODELS_DIR.glob("*.zip")))
def test_shipped_model_records_and_checks_every_setting(name: str) -> None:
    from agents.policies.sb3_policy import MODEL_ENV_KEYS

    policy = make_policy(f"sb3={MODELS_DIR / name}")
    recorded = policy.env_overrides()
    assert set(recorded) == set(MODEL_ENV_KEYS)
    assert recorded["normalize_observations"] is True and recorded["action_type"] == "normalized"
    assert recorded["observations"] == ["ego", "goal", "lidar", "neighbors"]
    assert (recorded["lidar_range"], recorded["control_period"], recorded["substep"]) == (
        50.0,
        0.1,
        0.05,
    )
    policy.check_env(dsbp_env.parallel_env("narrow_passage", **recorded))  # fits
    for key, value in SAME_SHAPE_CHANGES:  # same observation shape, other meaning
        env = dsbp_env.parallel_env("narrow_passage", **{**recorded, key: value})
        assert env.observation_space("car_0").shape == (62,)
        with pytest.raises(ValueError, match=f"mismatching keys \\['{key}'\\]"):
            policy.check_env(env)


def test_evaluate_refuses_env_settings_the_model_was_not_trained_with(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from agents.cli import main

    code = main(
        [
            "evaluate",
            "--scenario",
            "narrow_passage",
            "--policy",
            "ppo",
            "--env",
            "lidar_range=100",
            "--no-progress",
            "--out",
            str(tmp_path),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "mismatching keys ['lidar_range']" in err
    assert not (tmp_path / "episodes.jsonl").exists()


def test_trained_model_records_the_full_env_config(tmp_path: Path) -> None:
    from helpers.rl import tiny_config

    from agents.rl.train import train
    from dsbp_env.envs.config import EnvConfig

    result = train(tiny_config(), tmp_path / "tiny", progress_bar=False, write_figure=False)
    recorded = json.loads(result.config_path.read_text())["env_config"]
    assert set(recorded) == set(EnvConfig().to_dict())
    assert recorded["max_steps"] == 30 and recorded["action_type"] == "normalized"
