"""NumpyActorPolicy: the shipped SB3 actors as .npz, equal to torch, driven without torch."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch

import dsbp_env
from agents.cli import main
from agents.policies import make_policy
from agents.policies.numpy_policy import NumpyActorPolicy, load_actor
from agents.policies.registry import MODELS_DIR
from agents.policies.sb3_policy import MODEL_ENV_KEYS, MissingModelError, SB3Policy
from agents.rl.export_npz import export_npz

torch.set_num_threads(1)
ZIPS = sorted(p.name for p in MODELS_DIR.glob("*.zip"))
SCENARIOS = ("narrow_passage", "obstacle_rich", "intersection")


def real_observations(policy: SB3Policy, steps: int = 60) -> np.ndarray:
    """Observations of every car along the model's own episodes and the naive policy's."""
    naive = make_policy("naive")
    rows = []
    for scenario in SCENARIOS:
        env = dsbp_env.parallel_env(scenario, **policy.env_overrides())
        for seed, driver in ((0, policy), (1, naive)):
            obs, _ = env.reset(seed=seed)
            driver.reset(env, seed)
            for _ in range(steps):
                if not env.agents:
                    break
                rows += [obs[a] for a in env.agents]
                obs, *_ = env.step(driver.act(obs, env))
    procedural = dsbp_env.parallel_env("procedural", n_vehicles=4, **policy.env_overrides())
    for seed in range(3):
        obs, _ = procedural.reset(seed=seed)
        rows += [obs[a] for a in procedural.agents]
    return np.stack(rows).astype(np.float32)


@pytest.mark.parametrize("name", ZIPS)
def test_numpy_actor_equals_the_torch_model(name: str) -> None:
    sb3 = SB3Policy(MODELS_DIR / name)
    npz = NumpyActorPolicy(MODELS_DIR / name)
    assert npz.algo == sb3.algo and npz.env_overrides() == sb3.env_overrides()
    obs = real_observations(sb3)
    assert len(obs) > 300
    expected, _ = sb3.model.predict(obs, deterministic=True)
    got = npz.actor.act(obs)
    assert got.dtype == np.float32 and got.shape == expected.shape
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5)
    assert np.abs(got).max() <= 1.0
    assert np.ptp(got, axis=0).min() > 0.1  # the observations do move the actions
    env = dsbp_env.parallel_env(
        "intersection",
        action_type="physical",
        **{k: v for k, v in sb3.env_overrides().items() if k != "action_type"},
    )
    o, _ = env.reset(seed=0)
    sb3.reset(env, 0)
    npz.reset(env, 0)
    a, b = sb3.act(o, env), npz.act(o, env)  # through the env's action type too
    for agent in env.agents:
        np.testing.assert_allclose(b[agent], a[agent], rtol=0, atol=1e-4)  # [rad], [m/s]


@pytest.mark.parametrize("name", ZIPS)
def test_committed_npz_is_the_export_of_the_zip(name: str, tmp_path: Path) -> None:
    out = export_npz(MODELS_DIR / name, tmp_path / "model.npz")
    again = export_npz(MODELS_DIR / name, tmp_path / "again.npz")
    assert out.read_bytes() == again.read_bytes()  # reproducible bytes
    committed = MODELS_DIR / name.replace(".zip", ".npz")
    with np.load(out) as new, np.load(committed) as old:  # the committed file is in sync
        assert sorted(new.files) == sorted(old.files)
        for key in new.files:
            np.testing.assert_array_equal(new[key], old[key], err_msg=key)
    header = load_actor(committed).header
    assert header["source"]["file"] == name
    assert header["observation_shape"] == [62] and header["action_shape"] == [2]
    assert header["activation"] == ("relu" if header["sb3_algo"] == "SAC" else "tanh")
    assert committed.stat().st_size < 500_000


def test_export_npz_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ppo.npz"
    assert main(["export-npz", str(MODELS_DIR / "ppo_2car.zip"), "--out", str(out)]) == 0
    with np.load(out) as new, np.load(MODELS_DIR / "ppo_2car.npz") as old:
        assert str(new["header"]) == str(old["header"])
    assert str(out) in capsys.readouterr().out
    assert main(["export-npz", str(tmp_path / "none.zip")]) == 2
    assert "none.zip" in capsys.readouterr().err
    assert (
        main(["export-npz", str(MODELS_DIR / "ppo_2car.zip"), "--out", str(tmp_path / "x.zip")])
        == 2
    )
    assert ".npz" in capsys.readouterr().err and not (tmp_path / "x.zip").exists()


@pytest.mark.parametrize("name", ZIPS)
def test_shipped_npz_loads_and_drives(name: str) -> None:
    policy = make_policy(f"sb3={MODELS_DIR / name.replace('.zip', '.npz')}")
    assert isinstance(policy, NumpyActorPolicy)
    assert set(policy.env_overrides()) == set(MODEL_ENV_KEYS)
    for scenario in SCENARIOS:
        env = dsbp_env.parallel_env(scenario, **policy.env_overrides())
        obs, _ = env.reset(seed=0)
        policy.reset(env, 0)
        for _ in range(5):
            actions = policy.act(obs, env)
            assert set(actions) == set(env.agents)
            for agent, action in actions.items():
                assert np.all(np.isfinite(action)) and env.action_space(agent).contains(action)
            obs, *_ = env.step(actions)


def test_npz_refuses_an_env_with_other_settings() -> None:
    policy = make_policy(f"ppo={MODELS_DIR / 'ppo_2car.npz'}")
    for key, value in (
        ("lidar_range", 100.0),
        ("control_period", 0.2),
        ("observations", ["goal", "ego", "lidar", "neighbors"]),
    ):
        env = dsbp_env.parallel_env("narrow_passage", **{**policy.env_overrides(), key: value})
        with pytest.raises(ValueError, match=rf"ppo_2car\.npz.*mismatching keys \['{key}'\]"):
            policy.reset(env, 0)
    env = dsbp_env.parallel_env("narrow_passage", k_nearest=1)
    with pytest.raises(ValueError, match=r"ppo_2car\.npz expects observations of shape \(62,\)"):
        policy.reset(env, 0)


def test_npz_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(MissingModelError, match=r"nope\.npz.*dsbp export-npz"):
        make_policy(f"ppo={tmp_path / 'nope.npz'}")
    with pytest.raises(ValueError, match=r"SB3 PPO model, not SAC"):
        make_policy(f"sac={MODELS_DIR / 'ppo_2car.npz'}")
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(ValueError, match=r"dir\.npz is not a regular file"):
        NumpyActorPolicy(tmp_path / "dir.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"bad\.npz is not a readable \.npz"):
        NumpyActorPolicy(bad)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match=r"other\.npz has no 'header'"):
        NumpyActorPolicy(tmp_path / "other.npz")
    with np.load(MODELS_DIR / "ppo_2car.npz") as data:
        arrays = dict(data)
    header = json.loads(str(arrays["header"]))
    del header["env_config"]["control_period"]
    np.savez(tmp_path / "old.npz", **{**arrays, "header": np.array(json.dumps(header))})
    with pytest.raises(ValueError, match=r"old\.npz.*does not record \['control_period'\]"):
        NumpyActorPolicy(tmp_path / "old.npz")
    np.savez(tmp_path / "cut.npz", **{k: v for k, v in arrays.items() if k != "w_out"})
    with pytest.raises(ValueError, match=r"cut\.npz lacks the array 'w_out'"):
        NumpyActorPolicy(tmp_path / "cut.npz")


def test_export_needs_the_recorded_env_settings(tmp_path: Path) -> None:
    shutil.copy(MODELS_DIR / "ppo_2car.zip", tmp_path / "bare.zip")  # no bare.json
    with pytest.raises(ValueError, match=r"bare\.zip has no config JSON \(bare\.json\)"):
        export_npz(tmp_path / "bare.zip")
    assert not (tmp_path / "bare.npz").exists()


def test_without_torch_a_zip_spec_needs_its_npz(tmp_path: Path, monkeypatch) -> None:
    from agents.policies import registry

    monkeypatch.setattr(registry, "rl_available", lambda: False)
    assert isinstance(make_policy("sac"), NumpyActorPolicy)
    shutil.copy(MODELS_DIR / "ppo_2car.zip", tmp_path / "alone.zip")
    with pytest.raises(MissingModelError, match=r"alone\.zip needs torch.*alone\.npz does not"):
        make_policy(f"ppo={tmp_path / 'alone.zip'}")


BLOCKED = textwrap.dedent("""
    import json, sys
    sys.modules["torch"] = None  # `import torch` raises ImportError
    sys.modules["stable_baselines3"] = None
    import dsbp_env
    from agents.policies import make_policy
    policy = make_policy(sys.argv[1])
    env = dsbp_env.parallel_env("intersection", **policy.env_overrides())
    obs, _ = env.reset(seed=0)
    policy.reset(env, 0)
    first = {a: v.tolist() for a, v in policy.act(obs, env).items()}
    steps = 0
    while env.agents:
        obs, *_ = env.step(policy.act(obs, env))
        steps += 1
    print(json.dumps({"type": type(policy).__name__, "first": first, "steps": steps,
                      "torch": sys.modules["torch"] is None}))
""")


@pytest.mark.parametrize("spec", ["ppo", "sac", "bc"])
def test_shipped_policies_drive_an_episode_with_torch_blocked(spec: str) -> None:
    run = subprocess.run(
        [sys.executable, "-c", BLOCKED, spec],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["type"] == "NumpyActorPolicy" and result["torch"] is True
    assert 0 < result["steps"] <= 500
    sb3 = make_policy(spec)  # torch is installed here: the SB3 model
    assert isinstance(sb3, SB3Policy)
    env = dsbp_env.parallel_env("intersection", **sb3.env_overrides())
    obs, _ = env.reset(seed=0)
    sb3.reset(env, 0)
    for agent, action in sb3.act(obs, env).items():
        np.testing.assert_allclose(result["first"][agent], action, rtol=0, atol=1e-5)
    assert not math.isnan(sum(sum(v) for v in result["first"].values()))


def test_evaluate_takes_an_npz_and_refuses_other_settings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    npz = MODELS_DIR / "ppo_2car.npz"
    assert (
        main(
            [
                "evaluate",
                "--scenario",
                "narrow_passage",
                "--policy",
                f"ppo={npz}",
                "--episodes",
                "1",
                "--no-progress",
                "--out",
                str(tmp_path / "ok"),
            ]
        )
        == 0
    )
    rows = json.loads((tmp_path / "ok" / "summary.json").read_text())["rows"]
    assert [(r["policy"], r["success_rate"]) for r in rows] == [("ppo:ppo_2car", 1.0)]
    capsys.readouterr()
    code = main(
        [
            "evaluate",
            "--scenario",
            "narrow_passage",
            "--policy",
            f"ppo={npz}",
            "--env",
            "control_period=0.2",
            "--no-progress",
            "--out",
            str(tmp_path / "bad"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "ppo_2car.npz" in err and "mismatching keys ['control_period']" in err
    assert not (tmp_path / "bad" / "episodes.jsonl").exists()
