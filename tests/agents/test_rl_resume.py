"""``dsbp train --resume``: a run cut after a checkpoint continues from the newest checkpoint
of the same config, and its monitor covers the whole run."""

from __future__ import annotations

import json

import pytest
import torch
from helpers.rl import tiny_config

import agents.rl.train as rl_train
from agents.rl.monitor import read_monitor
from dsbp_env.errors import ConfigError

torch.set_num_threads(1)

CONFIG = tiny_config(timesteps=384, checkpoint_every=64)


def _cut_after(monkeypatch: pytest.MonkeyPatch, steps: int) -> None:
    """Make the run stop (KeyboardInterrupt) right after its checkpoint at ``steps``."""
    real = rl_train.write_json_atomic

    def write(data, path):
        out = real(data, path)
        if data.get("checkpoint") and data["timesteps"] >= steps:
            raise KeyboardInterrupt
        return out

    monkeypatch.setattr(rl_train, "write_json_atomic", write)


@pytest.fixture(scope="module")
def uncut_monitor(tmp_path_factory):
    out = tmp_path_factory.mktemp("uncut") / "run"
    return read_monitor(rl_train.train(CONFIG, out, progress_bar=False).monitor_path)


def test_a_cut_run_resumes_from_its_newest_checkpoint(tmp_path, monkeypatch, uncut_monitor):
    out = tmp_path / "run"
    with monkeypatch.context() as m:
        _cut_after(m, 192)
        with pytest.raises(KeyboardInterrupt):
            rl_train.train(CONFIG, out, progress_bar=False, write_figure=False)
    folder = tmp_path / "run_checkpoints"
    assert not (tmp_path / "run.zip").exists()
    # the newest checkpoint is lost as well: the run resumes from 128 and drops the monitor
    # rows after it
    for suffix in (".zip", ".json"):
        (folder / f"run_192{suffix}").unlink()
    before = read_monitor(tmp_path / "run.monitor.csv")
    assert before[-1]["total_steps"] > 128
    result = rl_train.train(CONFIG, out, progress_bar=False, write_figure=False, resume=True)

    assert result.summary["timesteps"] == 384
    from stable_baselines3 import PPO

    assert PPO.load(result.model_path, device="cpu").num_timesteps == 384
    rows = read_monitor(result.monitor_path)
    kept = [r for r in before if r["total_steps"] <= 128]
    assert rows[: len(kept)] == kept  # the first part's episodes up to the checkpoint
    # the uncut run's episodes up to the checkpoint are the same (same seed)
    same = [r for r in uncut_monitor if r["total_steps"] <= 128]
    assert [(r["r"], r["l"]) for r in kept] == [(r["r"], r["l"]) for r in same]
    tail = rows[len(kept) :]
    assert tail and all(r["total_steps"] > 128 for r in tail)
    steps = [r["total_steps"] for r in rows]
    seconds = [r["t"] for r in rows]
    assert steps == sorted(steps) and steps[-1] <= 384 and seconds == sorted(seconds)
    assert not (tmp_path / "run.monitor.part.csv").exists()
    ckpts = {
        int(p.stem.rsplit("_", 1)[1]): json.loads(p.read_text()) for p in folder.glob("*.json")
    }
    assert sorted(ckpts) == [64, 128, 192, 256, 320, 384]
    walls = [ckpts[s]["wall_seconds"] for s in sorted(ckpts)]
    assert walls == sorted(walls) and result.summary["wall_seconds"] >= walls[-1] - 0.01


def test_resume_refuses_another_config_and_a_run_without_checkpoints(tmp_path):
    out = tmp_path / "run"
    rl_train.train(CONFIG, out, progress_bar=False, write_figure=False)
    other = CONFIG.replace(learning_rate=1e-3)
    with pytest.raises(ConfigError, match=r"learning_rate: 0\.0003 in the checkpoint vs 0\.001"):
        rl_train.train(other, out, progress_bar=False, write_figure=False, resume=True)
    with pytest.raises(ConfigError, match="no checkpoint of fresh"):
        rl_train.train(CONFIG, tmp_path / "fresh", progress_bar=False, resume=True)
    # a finished run resumed again does no more samples and keeps its monitor
    rows = read_monitor(tmp_path / "run.monitor.csv")
    again = rl_train.train(CONFIG, out, progress_bar=False, write_figure=False, resume=True)
    assert again.summary["timesteps"] == 384 and read_monitor(again.monitor_path) == rows
