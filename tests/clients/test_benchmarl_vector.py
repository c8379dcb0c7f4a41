"""BenchMARL on the vector env: the task's specs, the masked PPO loss, a short MAPPO / IPPO
run with a checkpoint, resuming (``dsbp marl train --resume``), and the .npz export driving
the parallel env."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("benchmarl")

import dsbp_env  # noqa: E402
from agents.cli import main  # noqa: E402
from agents.marl import train_vector  # noqa: E402
from agents.marl.benchmarl_vector import (  # noqa: E402
    GROUP,
    MaskedClipPPOLoss,
    dsbp_vector_task,
    masked_algorithm_config,
)
from agents.marl.train_vector import VectorRunConfig  # noqa: E402

ENV = {"n_vehicles": 3, "n_obstacles": 4, "max_steps": 40, "normalize_observations": True}
TINY = {
    "algo": "mappo",
    "scenario": "procedural",
    "env": ENV,
    "num_envs": 8,
    "frames": 640,
    "frames_per_batch": 320,
    "minibatch_size": 160,
    "minibatch_iters": 1,
    "num_cells": [16, 16],
    "checkpoint_every": 320,
    "evaluation_every": 320,
    "evaluation_worlds": 2,
}


def test_task_specs_and_config_errors() -> None:
    task = dsbp_vector_task("intersection", max_steps=50, reward_scale=0.1)
    env = task.get_env_fun(4, True, 0, "cpu")()
    assert env.batch_size == torch.Size([4])
    assert task.group_map(env) == {GROUP: ["car_0", "car_1", "car_2", "car_3"]}
    assert task.observation_spec(env)[GROUP, "observation"].shape == (4, env.vector_env.obs_dim)
    assert task.state_spec(env)["state"].shape == (13 * 4 + 1,)
    assert task.max_steps(env) == 50
    with pytest.raises(ValueError, match="gravity"):
        dsbp_vector_task("intersection", gravity=9.8)
    with pytest.raises(ValueError, match="reward_scale"):
        dsbp_vector_task("intersection", reward_scale=0)
    with pytest.raises(ValueError, match="unknown key"):
        VectorRunConfig.from_dict({**TINY, "learning_rate": 1.0})
    with pytest.raises(ValueError, match="multiple of frames_per_batch"):
        VectorRunConfig.from_dict({**TINY, "checkpoint_every": 100})
    with pytest.raises(ValueError, match="not a mappo setting"):
        masked_algorithm_config("mappo", lr=1.0)


def test_state_is_normalized_for_the_critic() -> None:
    task = dsbp_vector_task("intersection", max_steps=50)
    env = task.get_env_fun(2, True, 0, "cpu")()
    norm = task.get_env_transforms(env)[0]
    state = env.reset()["state"]
    mapped = norm(env.reset().clone())["state"]
    assert mapped.abs().max() <= 1.0 + 1e-5 and not torch.equal(mapped, state)


def test_critic_state_holds_every_cars_observation() -> None:
    from torchrl.envs import Compose, TransformedEnv

    task = dsbp_vector_task("intersection", max_steps=50, critic_observations=True)
    env = task.get_env_fun(2, True, 0, "cpu")()
    n, d = env.vector_env.n_agents, env.vector_env.obs_dim
    wrapped = TransformedEnv(env, task.get_env_transforms(env)[0])  # the state's norm only
    both = TransformedEnv(env, Compose(*[t.clone() for t in task.get_env_transforms(env)]))
    assert task.state_spec(both)["state"].shape == (13 * n + 1 + n * d,)
    for td in (both.reset(), both.rand_step(both.reset())["next"]):
        state, obs = td["state"], td[GROUP, "observation"]
        assert state.shape == (2, 13 * n + 1 + n * d)
        assert torch.equal(state[:, 13 * n + 1 :], obs.flatten(-2))
    head = wrapped.reset()["state"]
    assert torch.equal(both.reset()["state"][:, : 13 * n + 1], head)
    with pytest.raises(ValueError, match="critic_observations"):
        dsbp_vector_task("intersection", critic_observations="yes")
    with pytest.raises(ValueError, match="mappo setting"):
        VectorRunConfig.from_dict({**TINY, "algo": "ippo", "critic_observations": True})


def test_mappo_critic_reads_state_and_observations(tmp_path: Path) -> None:
    cars = ENV["n_vehicles"]
    widths = {}
    for flag in (False, True):
        cfg = VectorRunConfig.from_dict({**TINY, "critic_observations": flag})
        experiment = train_vector.build_experiment(cfg, tmp_path / str(flag), seed=0)
        critic = experiment.losses[GROUP].critic_network
        first = next(m for m in critic.modules() if isinstance(m, torch.nn.Linear))
        widths[flag] = first.in_features
    obs_dim = dsbp_env.vector_env("procedural", num_envs=1, **ENV).obs_dim
    assert widths == {False: 13 * cars + 1, True: 13 * cars + 1 + cars * obs_dim}


def _run(tmp_path: Path, algo: str, **changes) -> tuple[VectorRunConfig, Path]:
    cfg = VectorRunConfig.from_dict({**TINY, "algo": algo, **changes})
    out = tmp_path / algo
    train_vector.train(cfg, out, seed=1)
    return cfg, out


def test_masked_loss_ignores_dead_cars(tmp_path: Path) -> None:
    _cfg, out = _run(tmp_path, "mappo")
    exp = train_vector.reload(train_vector.newest_checkpoint(out))
    loss = exp.losses[GROUP]
    assert isinstance(loss, MaskedClipPPOLoss)
    batch = exp.replay_buffers[GROUP].sample()
    mask = batch[GROUP, "mask"]
    assert 0 < mask.float().mean() < 1  # cars die within 40 steps
    before = loss(batch.clone())
    changed = batch.clone()  # what dead entries hold must not matter
    changed[GROUP, "advantage"][~mask] = 1e6
    changed[GROUP, "value_target"][~mask] = -1e6
    after = loss(changed)
    for key in ("loss_objective", "loss_critic", "loss_entropy"):
        assert torch.allclose(before[key], after[key]), key
    from torchrl.objectives import ClipPPOLoss

    raw = ClipPPOLoss.forward(loss, batch.clone())  # reduction "none": per (step, car)
    m = mask.float()
    expected = (raw["loss_critic"].reshape(m.shape) * m).sum() / m.sum()
    assert torch.allclose(before["loss_critic"], expected)


@pytest.mark.parametrize("algo", ["mappo", "ippo"])
def test_run_checkpoints_resumes_and_exports(tmp_path: Path, algo: str, capsys) -> None:
    cfg, out = _run(tmp_path, algo)
    frames = sorted(int(p.stem.split("_")[1]) for p in train_vector.checkpoints(out))
    assert frames == [320, 640]
    with pytest.raises(train_vector.RunFolderError, match="already holds a run; resume it"):
        train_vector.train(cfg, out, seed=1)
    config = tmp_path / "config.json"
    config.write_text(json.dumps(cfg.to_dict()))
    command = ["marl", "train", "--config", str(config), "--out", str(out)]
    assert main(command) == 2  # the command names its flags
    assert "(--resume continues a run; --out names another folder)" in capsys.readouterr().err
    import os

    assert not (out / train_vector.LOCK_FILE).exists()
    (out / train_vector.LOCK_FILE).write_text(str(os.getppid()))  # a live other trainer
    with pytest.raises(ValueError, match="is being trained by process"):
        train_vector.train(cfg, out, seed=1, resume=True)
    (out / train_vector.LOCK_FILE).write_text("999999999")  # a trainer that has ended
    bigger = VectorRunConfig.from_dict({**cfg.to_dict(), "frames": 960})
    exp = train_vector.train(bigger, out, seed=1, resume=True)
    assert exp.total_frames == 960
    curve = (out / "curve.csv").read_text().splitlines()
    assert curve[0].startswith("iteration,frames,samples,wall_s")
    assert [int(r.split(",")[2]) for r in curve[1:]] == [320 * 3, 640 * 3, 960 * 3]
    npz = tmp_path / f"{algo}.npz"
    assert main([*command, "--export", str(npz)]) == 0
    assert capsys.readouterr().out.endswith(f"\nwrote {npz}\n")
    _check_export(exp, npz, algo)


def _check_export(exp, npz: Path, algo: str) -> None:
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from agents.policies import make_policy
    from agents.policies.numpy_policy import load_actor

    actor = load_actor(npz)
    td = exp.test_env.reset()
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = exp.policy(td)
    obs = td[GROUP, "observation"].numpy().reshape(-1, actor.observation_shape[0])
    expected = td[GROUP, "action"].numpy().reshape(-1, 2)
    assert np.abs(actor.act(obs) - expected).max() < 1e-5
    header = actor.header
    assert header["sb3_algo"] == algo.upper() and header["trained_on"]["frames"] == 960
    policy = make_policy(f"{algo}={npz}")
    env = dsbp_env.parallel_env("procedural:3:4:7", **policy.env_overrides())
    obs, _ = env.reset(seed=0)
    policy.reset(env, 0)
    for _ in range(10):
        if not env.agents:
            break
        actions = policy.act(obs, env)
        assert all(env.action_space(a).contains(actions[a]) for a in env.agents)
        obs, *_ = env.step(actions)
    assert json.loads(json.dumps(header))["run_config"]["algo"] == algo


def test_separation_term_penalises_close_pairs_of_live_cars() -> None:
    from agents.marl.shaping import STATE_FIELDS, separation_term

    state = torch.zeros(1, 3 * STATE_FIELDS + 1)
    for i, (x, alive) in enumerate([(10.0, 1.0), (14.0, 1.0), (60.0, 1.0)]):
        state[0, i * STATE_FIELDS] = x
        state[0, i * STATE_FIELDS + 10] = alive
    acted = torch.tensor([[True, True, True]])
    term = separation_term(state, acted, penalty=2.0, distance=8.0)
    assert torch.allclose(term, torch.tensor([[-1.0, -1.0, 0.0]]))  # 4 m of 8: half of 2
    state[0, STATE_FIELDS + 10] = 0.0  # car 1 ended before this step: it did not act
    term = separation_term(state, torch.tensor([[True, False, True]]), 2.0, 8.0)
    assert torch.allclose(term, torch.tensor([[0.0, 0.0, 0.0]]))


def test_study_options_train(tmp_path: Path) -> None:
    """The curriculum scenario and the separation shaping in a one-iteration run."""
    cfg, out = _run(
        tmp_path,
        "ippo",
        scenario="curriculum:crossing,narrow",
        frames=320,
        separation_penalty=0.5,
        separation_distance=6.0,
    )
    exp = train_vector.reload(train_vector.newest_checkpoint(out))
    names = [type(t).__name__ for t in exp.test_env.transform]
    assert names[0] == "SeparationShaping" and exp.total_frames == 320
    assert cfg.n_cars == 3
    with pytest.raises(ValueError, match=r"kinds must be"):
        dsbp_vector_task("curriculum:roundabout", n_vehicles=3)
