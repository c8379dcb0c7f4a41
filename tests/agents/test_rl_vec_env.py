"""MultiCarVecEnv: shapes, black-death padding when a car dies mid-episode, seeding, monitor."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from helpers.rl import crash_scenario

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
    for obs, rew, done, infos in history[t0 + 1 : t1]:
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
        vec = MultiCarVecEnv("procedural", n_envs=2, env_config={"n_vehicles": 2, "n_obstacles": 3})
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
        vec = MultiCarVecEnv(crash_scenario(), env_config={"max_steps": 200}, reward_scale=scale)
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
    [
        ({"n_envs": 0}, "n_envs"),
        ({"reward_scale": 0.0}, "reward_scale"),
        ({"env_config": {"action_type": "physical"}}, "normalized"),
    ],
)
def test_bad_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        MultiCarVecEnv("narrow_passage", **kwargs)


def test_bad_action_shape() -> None:
    vec = MultiCarVecEnv("narrow_passage")
    vec.reset()
    with pytest.raises(ValueError, match=r"\(2, 2\)"):
        vec.step(np.zeros((3, 2), dtype=np.float32))


def _reference_rollout(scenario, n_worlds: int, cfg: dict, seed: int, actions: np.ndarray):
    """Oracle: per-slot outputs built from one ``parallel_env`` per world, world k seeded with
    ``seed + k * n`` and reset (without a seed) when its last car is done, with the black-death
    rules of the module docstring."""
    envs = [
        dsbp_env.parallel_env(scenario, action_type="normalized", **cfg) for _ in range(n_worlds)
    ]
    names = envs[0].possible_agents
    n = len(names)
    first = [envs[k].reset(seed=seed + k * n)[0] for k in range(n_worlds)]
    out = []
    ret, length = np.zeros(n_worlds * n), np.zeros(n_worlds * n, np.int64)
    for act in actions:
        obs = np.zeros((n_worlds * n, 62), np.float32)
        rew, done = np.zeros(n_worlds * n), np.zeros(n_worlds * n, bool)
        term_obs, truncated, episode = {}, {}, {}
        for k, env in enumerate(envs):
            o, r, te, tr, inf = env.step(
                {a: act[k * n + i] for i, a in enumerate(names) if a in env.agents}
            )
            for a, ob in o.items():
                j = k * n + names.index(a)
                rew[j] = r[a]
                ret[j] += r[a]
                length[j] += 1
                if te[a] or tr[a]:
                    done[j], term_obs[j], truncated[j] = True, ob, bool(tr[a] and not te[a])
                    code = inf[a]["collision"]
                    episode[j] = (
                        round(float(ret[j]), 6),
                        int(length[j]),
                        bool(inf[a]["goal_reached"]),
                        None if code == 0 else dsbp_env.collision_name(code),
                    )
                else:
                    obs[j] = ob
            if not env.agents:
                for i in range(n):
                    j = k * n + i
                    if not done[j]:
                        done[j], term_obs[j], truncated[j] = True, np.zeros(62, np.float32), False
                o, _ = env.reset()
                ret[k * n : (k + 1) * n], length[k * n : (k + 1) * n] = 0.0, 0
                for a, ob in o.items():
                    obs[k * n + names.index(a)] = ob
        out.append((obs, rew, done, term_obs, truncated, episode))
    return np.stack([f[a] for f in first for a in names]), out


@pytest.mark.parametrize("scenario", ["procedural", "narrow_passage"])
def test_matches_one_parallel_env_per_world(scenario: str) -> None:
    """Every slot's observation, reward, done, terminal observation, truncation flag and
    episode infos (return, length, success, collision) equal the per-world parallel envs'
    over several episodes (procedural worlds draw new maps)."""
    cfg = {"n_vehicles": 2, "n_obstacles": 4, "max_steps": 25}
    if scenario != "procedural":
        cfg = {"max_steps": 25, "start_jitter_xy": 1.0}
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (80, 6, 2)).astype(np.float32)
    actions[:, :, 1] = np.abs(actions[:, :, 1])  # mostly forward: some cars arrive or crash
    first, expected = _reference_rollout(scenario, 3, cfg, 7, actions)
    vec = MultiCarVecEnv(scenario, n_envs=3, env_config=cfg, reward_scale=0.5)
    vec.seed(7)
    np.testing.assert_array_equal(vec.reset(), first)
    n_done = 0
    for act, (obs, rew, done, term_obs, truncated, episode) in zip(actions, expected, strict=True):
        got_obs, got_rew, got_done, infos = vec.step(act)
        np.testing.assert_array_equal(got_obs, obs)
        np.testing.assert_array_equal(got_rew, (rew * 0.5).astype(np.float32))
        np.testing.assert_array_equal(got_done, done)
        assert got_obs.dtype == np.float32 and got_obs.flags.c_contiguous
        for j in np.flatnonzero(done):
            np.testing.assert_array_equal(infos[j]["terminal_observation"], term_obs[j])
            assert infos[j]["TimeLimit.truncated"] is truncated[j]
        for j in range(vec.num_envs):
            if j in episode:
                ep, info = episode[j], infos[j]
                assert (info["episode"]["r"], info["episode"]["l"]) == ep[:2]
                assert info["is_success"] is ep[2] and info["collision"] == ep[3]
            else:
                assert "episode" not in infos[j]
        for j in np.flatnonzero(~vec.alive & ~done):
            assert infos[j]["padding"] and np.all(got_obs[j] == 0) and got_rew[j] == 0
        n_done += int(done.sum())
    assert n_done >= 12  # several episodes per world, so autoresets were exercised


def test_sb3_conventions() -> None:
    """reset returns observations only; step_async / step_wait; attribute access."""
    from stable_baselines3.common.vec_env import VecNormalize

    vec = MultiCarVecEnv("narrow_passage", n_envs=2)
    assert isinstance(vec.reset(), np.ndarray)
    vec.step_async(np.zeros((4, 2), np.float32))
    obs, rew, done, infos = vec.step_wait()
    assert len(infos) == 4
    assert obs.shape == (4, 62) and rew.dtype == np.float32 and done.dtype == bool
    assert vec.get_attr("num_envs") == [2, 2, 2, 2]
    assert vec.get_attr("n_agents", indices=[0, 3]) == [2, 2]
    assert vec.env_method("observation_table", indices=1)[0].startswith("|")
    assert vec.env_is_wrapped(gym.Wrapper) == [False] * 4
    norm = VecNormalize(vec)  # SB3 wrappers accept it
    assert norm.reset().shape == (4, 62)
    vec.close()


def test_dsbp_train_uses_the_batched_vec_env() -> None:
    from helpers.rl import tiny_config

    from agents.rl.train import make_training_env
    from dsbp_env.envs.vector import DSBPVectorEnv

    config = tiny_config(n_envs=3)
    env = make_training_env(config)
    assert isinstance(env, MultiCarVecEnv) and isinstance(env.vec, DSBPVectorEnv)
    assert env.vec.num_envs == 3 and env.num_envs == 3 * config.n_cars
    assert env.vec.metadata["autoreset_mode"].name == "SAME_STEP"
    env.close()


def test_infos_are_one_dict_per_slot_and_alive_is_a_copy() -> None:
    """SB3's VecMonitor / VecNormalize edit the info dicts: every slot needs its own."""
    from stable_baselines3.common.vec_env import VecMonitor

    vec = MultiCarVecEnv("narrow_passage", n_envs=2)
    mon = VecMonitor(vec)
    mon.reset()
    zeros = np.zeros((4, 2), np.float32)
    for _ in range(3):
        mon.step_async(zeros)
        *_, infos = mon.step_wait()
        assert len({id(i) for i in infos}) == 4
        infos[0]["edited"] = True
        assert not any("edited" in i for i in infos[1:])
    alive = vec.alive
    assert alive.shape == (4,) and alive.all()
    alive[:] = False
    assert vec.alive.all()
    np.testing.assert_array_equal(vec.alive, vec.vec.alive.reshape(4))
    mon.close()
