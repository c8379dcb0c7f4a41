"""Tiny PPO/SAC trainings: output files, config round trip, determinism, init from BC, errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers.rl import tiny_config

from agents.rl.config import TrainConfig
from agents.rl.monitor import read_monitor
from agents.rl.train import build_model, init_from_bc, make_training_env, train

torch.set_num_threads(1)


def params(model) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in model.policy.parameters()]


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo") / "tiny"
    return train(tiny_config(checkpoint_every=64), out, progress_bar=False)


def test_outputs_written_beside_the_model(ppo_run) -> None:
    r = ppo_run
    assert r.model_path.name == "tiny.zip" and r.model_path.is_file()
    assert r.config_path.name == "tiny.json" and r.figure_path.stat().st_size > 1000
    ckpts = sorted(p.name for p in (r.model_path.parent / "tiny_checkpoints").iterdir())
    assert ckpts == ["tiny_128.json", "tiny_128.zip", "tiny_64.json", "tiny_64.zip"]
    ckpt = json.loads((r.model_path.parent / "tiny_checkpoints" / "tiny_64.json").read_text())
    assert ckpt["sb3_algo"] == "PPO" and ckpt["timesteps"] == 64
    assert ckpt["env_config"]["normalize_observations"] is True
    assert not [p for p in r.model_path.parent.iterdir() if p.name.startswith(".")]  # no temps
    data = json.loads(r.config_path.read_text())
    assert data["sb3_algo"] == "PPO" and data["timesteps"] == 128
    assert data["observation_shape"] == [62] and data["action_shape"] == [2]
    assert data["env_config"]["action_type"] == "normalized"
    assert data["env_config"]["n_vehicles"] == 2
    assert TrainConfig.from_dict(data["train_config"]) == tiny_config(checkpoint_every=64)
    assert data["samples_per_second"] > 0


def test_curve_bins_the_monitor_by_rollout(ppo_run) -> None:
    from agents.rl.monitor import monitor_curve

    rows = read_monitor(ppo_run.monitor_path)
    text = ppo_run.monitor_path.with_name("tiny.curve.csv").read_text().splitlines()
    assert text[0] == "iteration,samples,wall_s,car_episodes,goal_rate,collision_rate,mean_return"
    curve = monitor_curve(ppo_run.monitor_path, 64)  # one rollout: 32 steps x 2 cars
    assert len(text) == len(curve) + 1 and sum(c["car_episodes"] for c in curve) == len(rows)
    for c in curve:
        ended = [r for r in rows if c["samples"] - 64 < r["total_steps"] <= c["samples"]]
        assert c["car_episodes"] == len(ended)
        assert c["goal_rate"] == pytest.approx(np.mean([r["success"] for r in ended]), abs=1e-4)
    with pytest.raises(ValueError, match="every must be an int >= 1"):
        monitor_curve(ppo_run.monitor_path, 0)


def test_saved_model_loads_and_matches(ppo_run) -> None:
    from stable_baselines3 import PPO

    model = PPO.load(ppo_run.model_path, device="cpu")
    env = make_training_env(tiny_config())
    obs = env.reset()
    a1, _ = model.predict(obs, deterministic=True)
    assert a1.shape == (2, 2)
    assert model.num_timesteps == 128


def test_same_seed_same_weights_other_seed_differs(tmp_path) -> None:
    runs = [
        train(tiny_config(seed=s), tmp_path / f"r{i}", progress_bar=False, write_figure=False)
        for i, s in enumerate((5, 5, 6))
    ]
    from stable_baselines3 import PPO

    w = [params(PPO.load(r.model_path, device="cpu")) for r in runs]
    for a, b in zip(w[0], w[1], strict=True):
        np.testing.assert_array_equal(a, b)
    assert any(not np.array_equal(a, c) for a, c in zip(w[0], w[2], strict=True))
    m = [runs[k].monitor_path.read_text().splitlines()[2:] for k in (0, 1)]
    strip = [[ln.split(",")[:2] + ln.split(",")[3:] for ln in rows] for rows in m]  # drop time
    assert strip[0] == strip[1] and len(strip[0]) > 0


def test_sac_tiny_run(tmp_path) -> None:
    r = train(
        tiny_config(algo="sac", timesteps=96),
        tmp_path / "sac",
        progress_bar=False,
        write_figure=False,
    )
    assert json.loads(r.config_path.read_text())["sb3_algo"] == "SAC"


def test_init_from_bc_copies_weights_and_checks_arch(ppo_run, tmp_path) -> None:
    cfg = tiny_config(seed=11)
    env = make_training_env(cfg)
    model = build_model(cfg, env)
    init_from_bc(model, ppo_run.model_path)
    from stable_baselines3 import PPO

    src = PPO.load(ppo_run.model_path, device="cpu")
    for a, b in zip(params(model), params(src), strict=True):
        np.testing.assert_array_equal(a, b)
    other = build_model(tiny_config(net_arch=[8]), env)
    with pytest.raises(ValueError, match="net_arch"):
        init_from_bc(other, ppo_run.model_path)
    with pytest.raises(FileNotFoundError, match="no BC model"):
        init_from_bc(model, tmp_path / "missing.zip")
    sac = build_model(tiny_config(algo="sac"), env)
    with pytest.raises(ValueError, match="not a SAC model"):
        init_from_bc(sac, ppo_run.model_path)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"algo": "a2c"}, "algo"),
        ({"timesteps": 0}, "timesteps"),
        ({"net_arch": []}, "net_arch"),
        ({"bogus": 1}, "unknown key"),
        ({"env": {"action_type": "physical"}}, "action_type"),
        ({"gamma": 1.5}, "gamma"),
        ({"teacher": "oracle"}, "teacher"),
    ],
)
def test_config_errors(changes: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TrainConfig.from_dict({**TrainConfig().to_dict(), **changes})


def test_cli_train_and_errors(tmp_path, capsys) -> None:
    from agents.cli import main

    out = tmp_path / "cli_ppo"
    import importlib.util

    tb = ["--tensorboard", str(tmp_path / "tb")] if importlib.util.find_spec("tensorboard") else []
    code = main(
        [
            "train",
            "--algo",
            "ppo",
            "--timesteps",
            "64",
            "--out",
            str(out),
            "--n-envs",
            "1",
            "--n-obstacles",
            "2",
            "--net-arch",
            "16",
            "--no-progress",
            "--checkpoint-every",
            "0",
            "--env",
            '{"max_steps": 50}',
            *tb,
        ]
    )
    assert code == 0
    if tb:
        assert list((tmp_path / "tb").glob("cli_ppo_1/events.out.tfevents.*"))
    text = capsys.readouterr().out
    assert "samples/s" in text and (tmp_path / "cli_ppo.zip").is_file()
    data = json.loads((tmp_path / "cli_ppo.json").read_text())
    assert data["env_config"]["max_steps"] == 50 and data["train_config"]["net_arch"] == [16]
    assert main(["train", "--algo", "bc", "--timesteps", "5", "--out", str(out)]) == 2
    assert "--timesteps" in capsys.readouterr().err
    assert main(["train", "--timesteps", "0", "--out", str(out)]) == 2
    assert "timesteps" in capsys.readouterr().err


def test_train_config_has_one_sub_config_per_algorithm_and_reads_the_flat_form() -> None:
    from agents.rl.config import LEGACY_KEYS, BCConfig, PPOConfig, SACConfig

    cfg = TrainConfig.from_dict(
        {"n_steps": 64, "sac_batch_size": 32, "bc_epochs": 7, "teacher": "dsbp", "bc_into": "sac"}
    )
    assert cfg.ppo == PPOConfig(n_steps=64) and cfg.sac == SACConfig(batch_size=32)
    assert cfg.bc == BCConfig(epochs=7, teacher="dsbp", into="sac")
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    assert set(cfg.to_dict()) >= {"ppo", "sac", "bc"} and not set(cfg.to_dict()) & set(LEGACY_KEYS)
    with pytest.raises(ValueError, match=r"PPOConfig: unknown key"):
        TrainConfig.from_dict({"ppo": {"n_stepz": 3}})
    models = Path(__file__).resolve().parents[2] / "agents" / "models"
    for path in models.glob("*.json"):  # every shipped model's config still loads
        doc = json.loads(path.read_text())
        if "train_config" in doc:
            TrainConfig.from_dict(doc["train_config"])
