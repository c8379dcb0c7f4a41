"""BenchMARL: the dsbp task, and 2,000-frame MAPPO and IPPO (the one-command runner) and MASAC
runs."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

pytest.importorskip("benchmarl")

from agents.cli import main
from agents.marl import DSBPTask, benchmarl_run, dsbp_task

FAST = [
    "--set",
    "on_policy_n_envs_per_worker=2",
    "--set",
    "on_policy_minibatch_size=250",
    "--set",
    "on_policy_n_minibatch_iters=2",
    "--set",
    "off_policy_n_envs_per_worker=2",
    "--set",
    "off_policy_n_optimizer_steps=5",
    "--set",
    "off_policy_train_batch_size=64",
    "--set",
    "evaluation_interval=1000",
    "--set",
    "evaluation_episodes=1",
    "--set",
    "render=false",
    "--set",
    "checkpoint_at_end=false",
]


def _last(folder: Path, name: str) -> float:
    files = list(folder.rglob(f"{name}.csv"))
    assert files, f"no {name}.csv under {folder}"
    rows = list(csv.reader(files[0].open()))
    return float(rows[-1][-1])


def test_task_spec_and_config_errors() -> None:
    task = DSBPTask.NARROW_PASSAGE.get_task({"max_steps": 90})
    assert task.config == {"scenario": "narrow_passage", "max_steps": 90}
    env = task.get_env_fun(1, True, 0, "cpu")()
    assert task.group_map(env) == {"car": ["car_0", "car_1"]}
    assert task.max_steps(env) == 90
    assert task.observation_spec(env)["car", "observation"].shape[0] == 2
    assert task.state_spec(env)["state"].shape[-1] > 0
    assert task.supports_continuous_actions() and not task.supports_discrete_actions()
    env.close()
    with pytest.raises(ValueError, match="gravity"):
        dsbp_task("intersection", gravity=9.8)


@pytest.mark.parametrize("algo", ["mappo", "ippo"])
def test_2000_frames_in_one_command(algo: str, tmp_path: Path, capsys) -> None:
    code = main(
        [
            "marl",
            "benchmarl",
            "--algo",
            algo,
            "--scenario",
            "intersection",
            "--frames",
            "2000",
            "--frames-per-batch",
            "1000",
            "--env",
            "max_steps=100",
            "--out",
            str(tmp_path),
            *FAST,
        ]
    )
    assert code == 0
    assert "trained 2000 frames in 2 iterations" in capsys.readouterr().out
    assert _last(tmp_path, "counters_total_frames") == 2000
    assert math.isfinite(_last(tmp_path, "train_car_loss_objective"))
    assert 0.0 <= _last(tmp_path, "dsbp_goal_rate") <= 1.0
    assert math.isfinite(_last(tmp_path, "eval_reward_episode_reward_mean"))


def test_masac_2000_frames_procedural(tmp_path: Path) -> None:
    settings = benchmarl_run.RunSettings(
        algo="masac",
        scenario="procedural",
        frames=2000,
        frames_per_batch=1000,
        out=str(tmp_path),
        env=(("max_steps", 100), ("n_vehicles", 3), ("n_obstacles", 5)),
        experiment=tuple(
            (k, v)
            for k, v in (
                ("off_policy_n_envs_per_worker", 2),
                ("off_policy_n_optimizer_steps", 5),
                ("off_policy_train_batch_size", 64),
                ("evaluation", False),
            )
        ),
    )
    exp = benchmarl_run.run(settings)
    assert exp.total_frames == 2000 and exp.n_iters_performed == 2
    assert exp.group_map == {"car": ["car_0", "car_1", "car_2"]}
    assert math.isfinite(_last(tmp_path, "train_car_loss_actor"))


def test_bad_algorithm_is_one_line(capsys) -> None:
    assert main(["marl", "benchmarl", "--algo", "qmix"]) == 2
    assert "argument --algo: invalid choice: 'qmix'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="unknown algorithm 'qmix'"):
        benchmarl_run.RunSettings(algo="qmix")
