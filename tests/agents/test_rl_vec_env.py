"""MultiCarVecEnv: shapes, black-death padding when a car dies mid-episode, seeding, monitor."""

from __future__ import annotations

import numpy as np
import pytest
from rl_helpers import crash_scenario

import dsbp_env
from agents.rl.train import read_monitor
from agents.rl.vec_env import MultiCarVecEnv


def test_shapes_and_spaces() -> None:
    vec = MultiCarVecEnv("procedural", n_envs=3, env_config={"n_vehicles": 2, "n_obstacles": 2})
    obs = vec.reset()
    assert vec.num_envs == 6
    assert obs.shape == (6, *vec.observation_space.shape)
    assert obs.dtype == np.float32
    assert vec.action_space.shape == (2,)
    assert np.all(vec.action_space.low == -1) and np.all(vec.action_space.high == 1)
    obs, rew, done, infos = vec.step(np.zeros((6, 2), dtype=np.float32))
    assert obs.shape == (6, 62) and rew.shape == (6,) and done.shape == (6,) and len(infos) == 6
    vec.close()


def test_black_death_when_one_car_dies_mid_episode() -> None:
    scenario = crash_scenario()
    vec = MultiCarVecEnv(scenario, env_config={"max_steps": 200})
    vec.reset()
    act = np.zeros((2, 2), dtype=np.float32)  # straight ahead at 10 m/s
    history = []
    while True:
        obs, rew, done, infos = vec.step(act)
        history.append((obs, rew, done, infos))
        if done[1]:
            break
    t0 = next(t for t, h in enumerate(history) if h[2][0])
    t1 = len(history) - 1
    assert 2 < t0 < t1 - 5  # car_0 crashed early, car_1 drove on
    crash = history[t0][3][0]
    assert crash["collision"] == "boundary" and crash["is_success"] is False
    assert crash["TimeLimit.truncated"] is False and crash["episode"]["l"] == t0 + 1
    # the terminal observation is the env's real final observation of car_0
    ref = dsbp_env.parallel_env(scenario, action_type="normalized", max_steps=200)
    ref_obs, _ = ref.reset()
    for _ in range(t0 + 1):
        ref_obs, *_ = ref.step({a: np.zeros(2, np.float32) for a in ref.agents})
    np.testing.assert_array_equal(crash["terminal_observation"], ref_obs["car_0"])
    # padding: zero observations, zero rewards, not done, flagged, until car_1 finishes
    for obs, rew, done, infos in history[t0 + 1:t1]:
        assert np.all(obs[0] == 0) and rew[0] == 0 and not done[0] and infos[0]["padding"]
        assert np.any(obs[1] != 0) and not done[1] and "padding" not in infos[1]
    # car_1 reaches its goal; the padded slot closes with a zero terminal observation
    obs, rew, done, infos = history[t1]
    assert infos[1]["is_success"] is True and "episode" in infos[1]
    assert done[0] and infos[0]["padding"] and "episode" not in infos[0]
    assert np.all(infos[0]["terminal_observation"] == 0)
    assert infos[0]["TimeLimit.truncated"] is False
    # ... and both slots already hold the first observation of the next episode
    np.testing.assert_array_equal(obs, vec.reset())
    assert vec.alive.all()


def test_truncation_is_flagged_for_bootstrapping() -> None:
    vec = MultiCarVecEnv(crash_scenario(), env_config={"max_steps": 3})
    vec.reset()
    for _ in range(3):
        _, _, done, infos = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert done[1] and infos[1]["TimeLimit.truncated"] is True
    assert infos[1]["episode"]["l"] == 3


def test_seeding_makes_rollouts_identical_and_seeds_differ() -> None:
    def rollout(seed: int) -> np.ndarray:
        vec = MultiCarVecEnv("procedural", n_envs=2,
                             env_config={"n_vehicles": 2, "n_obstacles": 3})
        vec.seed(seed)
        frames = [vec.reset()]
        rng = np.random.default_rng(0)
        for _ in range(40):
            frames.append(vec.step(rng.uniform(-1, 1, (4, 2)).astype(np.float32))[0])
        return np.stack(frames)

    a, b, c = rollout(7), rollout(7), rollout(8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[0, :2], a[0, 2:])  # the two copies draw different scenarios


def test_monitor_csv_has_one_row_per_car_episode(tmp_path) -> None:
    path = tmp_path / "run.monitor.csv"
    vec = MultiCarVecEnv(crash_scenario(), env_config={"max_steps": 200}, monitor_path=path)
    vec.reset()
    returns = []
    while len(returns) < 2:
        _, _, _, infos = vec.step(np.zeros((2, 2), dtype=np.float32))
        returns += [i["episode"]["r"] for i in infos if "episode" in i]
    vec.close()
    rows = read_monitor(path)
    assert [r["r"] for r in rows] == pytest.approx(returns)
    assert sorted(r["success"] for r in rows) == [0, 1]
    assert path.read_text().startswith("#{")


def test_reward_scale_scales_learner_rewards_not_reported_returns() -> None:
    out = {}
    for scale in (1.0, 0.1):
        vec = MultiCarVecEnv(crash_scenario(), env_config={"max_steps": 200},
                             reward_scale=scale)
        vec.reset()
        total, ep = 0.0, None
        while ep is None:
            _, rew, _, infos = vec.step(np.zeros((2, 2), dtype=np.float32))
            total += float(rew[0])
            ep = infos[0].get("episode")
        out[scale] = (total, ep["r"])
    assert out[0.1][0] == pytest.approx(0.1 * out[1.0][0], rel=1e-5)
    assert out[0.1][1] == pytest.approx(out[1.0][1])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"n_envs": 0}, "n_envs"), ({"reward_scale": 0.0}, "reward_scale"),
     ({"env_config": {"action_type": "physical"}}, "normalized")],
)
def test_bad_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        MultiCarVecEnv("narrow_passage", **kwargs)


def test_bad_action_shape() -> None:
    vec = MultiCarVecEnv("narrow_passage")
    vec.reset()
    with pytest.raises(ValueError, match=r"\(2, 2\)"):
        vec.step(np.zeros((3, 2), dtype=np.float32))
