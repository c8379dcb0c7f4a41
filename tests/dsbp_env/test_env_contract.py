"""dsbp_v1 contracts that every client library consumes: numeric infos with fixed keys and
types, ignored actions for finished cars, the max_cycles alias, pickling, the minor spaces."""

from __future__ import annotations

import copy
import pickle
import warnings

import cloudpickle
import gymnasium
import numpy as np
import pytest
from helpers.env_scenarios import wreck_scenario
from pettingzoo.test import max_cycles_test, state_test

import dsbp_env
from dsbp_env.core.world import COLLISION_NAMES
from dsbp_env.envs.infos import INFO_TYPES


def _random_episode_infos(env, seed):
    rng = np.random.default_rng(seed)
    _, infos = env.reset(seed=seed)
    seen = [infos]
    while env.agents:
        actions = {
            a: rng.uniform(env.action_space(a).low, env.action_space(a).high) for a in env.agents
        }
        seen.append(env.step(actions)[4])
    return seen


@pytest.mark.parametrize("scenario", ["intersection", "narrow_passage"])
def test_info_keys_and_types_are_identical_at_reset_and_every_step(scenario):
    env = dsbp_env.parallel_env(scenario, max_steps=80)
    steps = _random_episode_infos(env, seed=3)
    kinds = set()
    for infos in steps:
        for info in infos.values():
            assert tuple(info) == dsbp_env.INFO_KEYS
            assert {k: type(v) for k, v in info.items()} == INFO_TYPES
            assert 0 <= info["collision"] < len(dsbp_env.COLLISION_KIND_NAMES)
            assert (info["collided_with"] >= 0) == (info["collision"] == 2)
            kinds.add(info["collision"])
    assert len(kinds) > 1  # the episodes do crash: codes other than 0 were seen


def test_collision_codes_match_the_world_and_the_names():
    assert dsbp_env.COLLISION_KIND_NAMES == ("none", "obstacle", "vehicle", "boundary")
    assert dsbp_env.COLLISION_KIND_NAMES[1:] == COLLISION_NAMES[1:]
    for code, name in enumerate(dsbp_env.COLLISION_KIND_NAMES):
        assert dsbp_env.collision_name(code) == name and dsbp_env.collision_code(name) == code
    env = dsbp_env.parallel_env("intersection")
    assert env.unwrapped.collision_name(2) == "vehicle"
    assert env.agent_name(-1) is None and env.agent_name(3) == "car_3"
    for bad in (4, -2):
        with pytest.raises(ValueError, match="no agent index"):
            env.agent_name(bad)
    for bad in (4, -1, 1.5, True):
        with pytest.raises(ValueError, match="unknown collision code"):
            dsbp_env.collision_name(bad)
    with pytest.raises(ValueError, match="unknown collision kind 'wall'"):
        dsbp_env.collision_code("wall")


def _after_car_0_finished(**config):
    env = dsbp_env.parallel_env(wreck_scenario(), action_type="physical", **config)
    env.reset(seed=0)
    while "car_0" in env.agents:
        env.step({})
    assert env.agents == ["car_1"]
    return env


def test_action_for_a_finished_car_is_ignored():
    a, b = _after_car_0_finished(), _after_car_0_finished()
    cmd = {"car_1": np.array([0.1, 4.0])}
    for _ in range(5):
        out_a = a.step({"car_0": np.array([0.5, 20.0]), **cmd})
        out_b = b.step(cmd)
        np.testing.assert_array_equal(out_a[0]["car_1"], out_b[0]["car_1"])
        assert out_a[1:] == out_b[1:]
    np.testing.assert_array_equal(a.world.states, b.world.states)


def test_strict_actions_raise_for_a_finished_car():
    env = _after_car_0_finished(strict_actions=True)
    with pytest.raises(ValueError, match=r"'car_0'.*no longer alive"):
        env.step({"car_0": np.zeros(2)})
    with pytest.raises(ValueError, match=r"car_1.*not finite"):
        _after_car_0_finished().step({"car_1": np.array([np.nan, 1.0])})


def test_max_cycles_is_an_alias_of_max_steps():
    assert dsbp_env.parallel_env(max_cycles=7).config.max_steps == 7
    assert dsbp_env.parallel_env(max_cycles=7, max_steps=7).config.max_steps == 7
    assert dsbp_env.EnvConfig().replace(max_cycles=9).max_steps == 9
    with pytest.raises(ValueError, match="'max_cycles' is an alias of 'max_steps'"):
        dsbp_env.parallel_env(max_cycles=7, max_steps=8)
    max_cycles_test(dsbp_env)


def _continue(env, steps, seed=5):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        if not env.agents:
            break
        actions = {
            a: rng.uniform(env.action_space(a).low, env.action_space(a).high) for a in env.agents
        }
        obs, rew, term, trunc, infos = env.step(actions)
        out.append(({a: o.tolist() for a, o in obs.items()}, rew, term, trunc, infos))
    return out, env.state().tolist(), env.np_random.random()


COPIERS = {
    "pickle": lambda e: pickle.loads(pickle.dumps(e)),
    "cloudpickle": lambda e: cloudpickle.loads(cloudpickle.dumps(e)),
    "deepcopy": copy.deepcopy,
}


@pytest.mark.parametrize("how", sorted(COPIERS))
@pytest.mark.parametrize("scenario", ["intersection", "procedural"])
def test_parallel_env_copy_before_and_after_render_continues_identically(how, scenario):
    env = dsbp_env.parallel_env(
        scenario, render_mode="rgb_array", n_vehicles=2, n_obstacles=4, max_steps=40
    )
    env.reset(seed=1)
    before = COPIERS[how](env)
    for _ in range(3):
        env.step({a: env.action_space(a).sample() for a in env.agents})
    frame = env.render()
    after = COPIERS[how](env)
    np.testing.assert_array_equal(after.render(), frame)  # rebuilt lazily, same picture
    assert _continue(after, 20) == _continue(env, 20)
    twin = dsbp_env.parallel_env(scenario, n_vehicles=2, n_obstacles=4, max_steps=40)
    twin.reset(seed=1)
    assert _continue(before, 10) == _continue(twin, 10)
    # a pickled env resets to the same episodes as the original
    assert before.reset(seed=4)[1] == twin.reset(seed=4)[1]


@pytest.mark.parametrize("how", sorted(COPIERS))
def test_single_car_env_copies_after_render(how):
    env = gymnasium.make("dsbp_env/SingleCar-v0", scenario="slalom", render_mode="rgb_array")
    env.reset(seed=2)
    env.step(env.action_space.sample())
    frame = env.render()
    twin = COPIERS[how](env)
    np.testing.assert_array_equal(twin.render(), frame)
    action = np.array([0.1, 8.0], dtype=np.float32)
    for _ in range(10):
        a, b = env.step(action), twin.step(action)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]


def test_space_dicts_and_finite_state_bounds():
    env = dsbp_env.parallel_env("intersection")
    for a in env.possible_agents:
        assert env.observation_spaces[a] is env.observation_space(a)
        assert env.action_spaces[a] is env.action_space(a)
    assert np.isfinite(env.state_space.low).all() and np.isfinite(env.state_space.high).all()
    env.reset(seed=0)
    for _ in range(30):
        assert env.state_space.contains(env.state())
        env.step({a: env.action_space(a).sample() for a in env.agents})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        state_test(dsbp_env.env("intersection"), dsbp_env.parallel_env("intersection"))


def test_single_car_spec_has_max_episode_steps():
    spec = gymnasium.spec("dsbp_env/SingleCar-v0")
    assert spec.max_episode_steps == dsbp_env.EnvConfig().max_steps == 500


def test_record_video_writes_a_video_of_single_car(tmp_path):
    env = gymnasium.make(
        "dsbp_env/SingleCar-v0",
        scenario="slalom",
        render_mode="rgb_array",
        max_steps=15,
        max_episode_steps=15,
    )
    env = gymnasium.wrappers.RecordVideo(
        env, str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True
    )
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_default_single_car_passes_both_checkers_without_warnings():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. SB3's "use a symmetric normalized action space"
        check_env(gymnasium.make("dsbp_env/SingleCar-v0", scenario="slalom").unwrapped)
        sb3_check_env(gymnasium.make("dsbp_env/SingleCar-v0", scenario="slalom"))
