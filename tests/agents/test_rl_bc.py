"""Behaviour cloning with a scripted teacher: demonstrations, loss decrease, action agreement."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from helpers.rl import tiny_config

from agents.policies import NaivePolicy, RandomPolicy
from agents.rl.bc import (
    action_correlation,
    collect_demonstrations,
    discounted_returns,
    fit_actor_critic,
    fit_sac_actor,
    imitation_loss,
    train_bc,
)
from agents.rl.train import build_model, init_from_bc, make_training_env

torch.set_num_threads(1)
# Heading jitter makes the naive teacher steer (else it drives straight: steer ~ 0 always).
DEMO_ENV = {
    "normalize_observations": True,
    "max_steps": 150,
    "start_jitter_heading": 0.6,
    "n_vehicles": 2,
    "n_obstacles": 3,
}


@pytest.fixture(scope="module")
def demos():
    return collect_demonstrations(NaivePolicy(), 12, env_config=DEMO_ENV, seed=0)


def test_demonstrations_record_live_cars_in_normalized_actions(demos) -> None:
    assert demos.observations.shape == (len(demos), 62)
    assert demos.actions.shape == (len(demos), 2)
    assert np.all(np.abs(demos.actions) <= 1.0)
    assert set(np.unique(demos.episode)) == set(range(12))
    assert demos.actions[:, 0].std() > 0.1  # the teacher steers
    again = collect_demonstrations(NaivePolicy(), 12, env_config=DEMO_ENV, seed=0)
    np.testing.assert_array_equal(again.actions, demos.actions)
    train, held = demos.split(0.25)
    assert len(train) + len(held) == len(demos) and held.n_episodes == 3
    assert set(np.unique(held.episode)) == {9, 10, 11}


def test_discounted_returns() -> None:
    np.testing.assert_allclose(discounted_returns(np.array([1.0, 0.0, 2.0]), 0.5), [1.5, 1.0, 2.0])


def test_bc_reduces_the_imitation_loss_and_copies_the_teacher(demos) -> None:
    cfg = tiny_config(net_arch=[64, 64])
    model = build_model(cfg, make_training_env(cfg))
    train, held = demos.split(0.25)
    before = imitation_loss(model.policy, held)
    corr_before = action_correlation(model.policy, held)
    history = fit_actor_critic(model.policy, train, epochs=60, batch_size=128, seed=0)
    after = imitation_loss(model.policy, held)
    assert history[-1] < history[0] - 1.0
    assert after < before - 1.0
    steer_corr = action_correlation(model.policy, held)[0]
    assert steer_corr > 0.9 > abs(corr_before[0])
    assert float(model.policy.log_std.detach().min()) >= -1.5 - 1e-6  # floored for PPO exploration


def test_sac_actor_fit_reduces_mse(demos) -> None:
    cfg = tiny_config(algo="sac", net_arch=[64, 64])
    model = build_model(cfg, make_training_env(cfg))
    train, held = demos.split(0.25)
    before = imitation_loss(model.policy, held)
    fit_sac_actor(model.policy, train, epochs=40, batch_size=128, seed=0)
    assert imitation_loss(model.policy, held) < 0.5 * before
    assert action_correlation(model.policy, held)[0] > 0.9


def test_train_bc_writes_a_model_that_initialises_ppo(tmp_path) -> None:
    cfg = tiny_config(
        algo="bc",
        teacher="naive",
        demo_episodes=6,
        bc_epochs=20,
        dagger_rounds=1,
        dagger_episodes=2,
        env={"normalize_observations": True, "max_steps": 60, "start_jitter_heading": 0.5},
    )
    res = train_bc(cfg, tmp_path / "bc", progress_bar=False)
    data = json.loads(res.config_path.read_text())
    bc = data["bc"]
    assert data["sb3_algo"] == "PPO" and bc["teacher"] == "naive" and bc["demo_samples"] > 100
    assert bc["heldout_loss_after"] < bc["heldout_loss_before"]
    assert res.figure_path.is_file() and res.monitor_path is None
    assert bc["dagger"][0]["round"] == 1 and bc["dagger"][0]["samples"] > 0
    ppo_cfg = tiny_config()
    model = build_model(ppo_cfg, make_training_env(ppo_cfg))
    init_from_bc(model, res.model_path)  # same net_arch: PPO initialised from BC


def test_dagger_labels_learner_states_with_the_teacher() -> None:
    env_config = {**DEMO_ENV, "max_steps": 40}
    plain = collect_demonstrations(NaivePolicy(), 2, env_config=env_config, seed=1)
    same = collect_demonstrations(
        NaivePolicy(), 2, env_config=env_config, seed=1, learner=RandomPolicy(0), beta=1.0
    )
    np.testing.assert_array_equal(plain.observations, same.observations)
    mixed = collect_demonstrations(
        NaivePolicy(), 2, env_config=env_config, seed=1, learner=RandomPolicy(0), beta=0.0
    )
    assert mixed.observations.shape != plain.observations.shape or not np.array_equal(
        mixed.observations, plain.observations
    )
    # labels are the teacher's: nominal speed 8-10 m/s -> normalized in [-0.2, 0]
    assert np.all((mixed.actions[:, 1] >= -0.2 - 1e-6) & (mixed.actions[:, 1] <= 1e-6))
    merged = plain.merged(mixed)
    assert len(merged) == len(plain) + len(mixed) and merged.n_episodes == 4
    assert set(np.unique(merged.episode)) == {0, 1, 2, 3}
    with pytest.raises(ValueError, match="beta"):
        collect_demonstrations(NaivePolicy(), 1, learner=RandomPolicy(0), beta=2.0)


class FlakyTeacher(NaivePolicy):
    """Fails at the 5th step of odd episodes."""

    def reset(self, env, seed=None) -> None:
        self.steps, self.odd = 0, bool(seed % 2)

    def act(self, observations, env):
        self.steps += 1
        if self.odd and self.steps == 5:
            raise RuntimeError("planner failure")
        return super().act(observations, env)


def test_dagger_drops_episodes_where_the_teacher_fails() -> None:
    env_config = {**DEMO_ENV, "max_steps": 20}
    with pytest.warns(RuntimeWarning, match="planner failure"):
        d = collect_demonstrations(
            FlakyTeacher(), 4, env_config=env_config, seed=0, learner=RandomPolicy(0), beta=0.5
        )
    assert d.teacher_errors == 2 and set(np.unique(d.episode)) == {0, 2}
    with pytest.raises(RuntimeError, match="planner failure"):
        collect_demonstrations(FlakyTeacher(), 2, env_config=env_config, seed=0)


def test_any_policy_can_teach() -> None:
    d = collect_demonstrations(RandomPolicy(0), 2, env_config={**DEMO_ENV, "max_steps": 20})
    assert len(d) > 0 and d.actions.std() > 0.3
    with pytest.raises(ValueError, match="n_episodes"):
        collect_demonstrations(RandomPolicy(0), 0)


def test_cli_bc(tmp_path, capsys) -> None:
    from agents.cli import main

    code = main(
        [
            "train",
            "--algo",
            "bc",
            "--teacher",
            "naive",
            "--demo-episodes",
            "3",
            "--bc-epochs",
            "3",
            "--out",
            str(tmp_path / "bc_cli"),
            "--no-progress",
            "--n-envs",
            "1",
            "--net-arch",
            "16",
            "--env",
            '{"max_steps": 40}',
        ]
    )
    assert code == 0
    assert "bc: " in capsys.readouterr().out and (tmp_path / "bc_cli.zip").is_file()
