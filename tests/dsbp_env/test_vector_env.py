"""dsbp_env.vector_env: world b is bit-identical to parallel_env(seed + b), same actions."""

from __future__ import annotations

import numpy as np
import pytest

import dsbp_env
from dsbp_env.scenarios.io import save_scenario
from dsbp_env.scenarios.procedural import procedural_scenario


def _info_row(info: dict) -> dict:
    """A parallel-env info (numeric, ``dsbp_env.INFO_KEYS``) as the vector env's row."""
    assert tuple(info) == dsbp_env.INFO_KEYS
    return info


def _assert_world_matches(b, obs, out, par_obs, par_out, agents):
    """Row b of the vector outputs equals the parallel env's dicts (bit for bit)."""
    vec_rew, vec_term, vec_trunc, vec_infos = out
    par_rew, par_term, par_trunc, par_infos = par_out
    active = vec_infos["active"][b]
    assert [a for i, a in enumerate(agents) if active[i]] == sorted(par_obs, key=agents.index)
    for i, a in enumerate(agents):
        if a not in par_obs:
            assert not obs[b, i].any() and vec_rew[b, i] == 0.0
            assert not vec_term[b, i] and not vec_trunc[b, i]
            continue
        assert obs[b, i].tobytes() == par_obs[a].tobytes(), (b, a)
        if par_rew is None:  # a reset
            continue
        assert vec_rew[b, i] == par_rew[a]
        assert vec_term[b, i] == par_term[a] and vec_trunc[b, i] == par_trunc[a]
        for k, v in _info_row(par_infos[a]).items():
            assert vec_infos[k][b, i] == v, (b, a, k)


def _run_equivalence(scenario, n_worlds, n_steps, seed=11, **config):
    venv = dsbp_env.vector_env(scenario, num_envs=n_worlds, **config)
    penvs = [dsbp_env.parallel_env(scenario, **config) for _ in range(n_worlds)]
    agents = venv.possible_agents
    obs, infos = venv.reset(seed=seed)
    for b, penv in enumerate(penvs):
        p_obs, _ = penv.reset(seed=seed + b)
        _assert_world_matches(b, obs, (None, None, None, infos), p_obs, (None,) * 4, agents)
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(n_steps):
        actions = rng.uniform(-1.0, 1.0, size=(n_worlds, len(agents), 2))
        actions[rng.uniform(size=actions.shape[:2]) < 0.05] = np.nan  # ignored where not alive
        actions[venv.alive] = rng.uniform(-1.0, 1.0, size=(int(venv.alive.sum()), 2))
        obs, rew, term, trunc, infos = venv.step(actions)
        for b, penv in enumerate(penvs):
            if infos["reset"][b]:
                p_obs, _ = penv.reset()
                episodes += 1
                _assert_world_matches(b, obs, (rew, term, trunc, infos), p_obs, (None,) * 4, agents)
                assert not rew[b].any() and not term[b].any()
                continue
            acts = {a: actions[b, agents.index(a)] for a in penv.agents}
            p_out = penv.step(acts)
            _assert_world_matches(b, obs, (rew, term, trunc, infos), p_out[0], p_out[1:], agents)
            assert [agents[i] for i in np.flatnonzero(infos["alive"][b])] == penv.agents
    return episodes


def test_builtin_scenario_worlds_equal_seeded_parallel_envs():
    episodes = _run_equivalence(
        "intersection",
        3,
        160,
        action_type="normalized",
        max_steps=40,
        start_jitter_xy=0.5,
        start_jitter_heading=0.05,
    )
    assert episodes >= 3  # full episodes and autoresets were compared


@pytest.mark.parametrize(
    ("integrator", "substep"), [("ab4", 0.005), ("trapezoidal", 0.05), ("euler", 0.025)]
)
def test_every_kind_of_integrator_gives_the_same_worlds(integrator, substep):
    # ab4 keeps a per-world history; the implicit methods run their Newton loop per world
    # (substeps within each method's stability limit, which the env enforces)
    episodes = _run_equivalence(
        "intersection",
        2,
        40,
        action_type="normalized",
        max_steps=15,
        integrator=integrator,
        substep=substep,
    )
    assert episodes >= 2


def test_json_file_scenario_worlds_equal_seeded_parallel_envs(tmp_path):
    path = tmp_path / "map.json"
    save_scenario(procedural_scenario(3, 6, seed=4), path)
    episodes = _run_equivalence(
        str(path), 2, 120, action_type="normalized", max_steps=30, wreck_policy="remove"
    )
    assert episodes >= 2


def test_procedural_worlds_equal_seeded_parallel_envs():
    episodes = _run_equivalence(
        "procedural", 2, 100, action_type="normalized", max_steps=30, n_vehicles=3, n_obstacles=6
    )
    assert episodes >= 2


def test_same_step_autoreset_puts_the_final_observation_in_infos():
    venv = dsbp_env.vector_env("intersection", num_envs=2, autoreset_mode="same_step", max_steps=5)
    ref = dsbp_env.vector_env("intersection", num_envs=2, max_steps=5)
    obs, _ = venv.reset(seed=3)
    ref.reset(seed=3)
    actions = np.zeros((2, venv.n_agents, 2))
    actions[..., 1] = 5.0
    for _ in range(5):
        obs, _, _, trunc, infos = venv.step(actions)
        r_obs, *_ = ref.step(actions)
    assert trunc.all() and infos["_final_obs"].all()
    assert infos["final_obs"].tobytes() == r_obs.tobytes()
    assert infos["alive"].all() and infos["reset"].all()
    r_obs, _, _, _, r_inf = ref.step(actions)  # next_step mode resets now
    assert r_inf["reset"].all() and obs.tobytes() == r_obs.tobytes()


def test_seeds_arrays_spaces_and_errors():
    venv = dsbp_env.vector_env("intersection", num_envs=4)
    obs, infos = venv.reset(seed=[5, 6, 7, 8])
    obs2, _ = dsbp_env.vector_env("intersection", num_envs=4).reset(seed=5)
    assert obs.tobytes() == obs2.tobytes()
    assert obs.dtype == np.float32 and obs.shape == (4, venv.n_agents, venv.obs_dim)
    assert venv.observation_space.contains(obs)
    assert infos["alive"].all() and venv.state().shape == (4, 13 * venv.n_agents + 1)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, venv.n_agents, 2)))
    bad = np.zeros((4, venv.n_agents, 2))
    bad[2, 1, 0] = np.inf
    with pytest.raises(ValueError, match="world 2, car 'car_1'"):
        venv.step(bad)
    with pytest.raises(ValueError, match="num_envs"):
        dsbp_env.vector_env("intersection", num_envs=0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        dsbp_env.vector_env("intersection", autoreset_mode="sometimes")


def test_render_a_chosen_world():
    venv = dsbp_env.vector_env(
        "procedural", num_envs=2, render_mode="rgb_array", n_vehicles=2, n_obstacles=3
    )
    venv.reset(seed=0)
    f0, f1 = venv.render(world=0), venv.render(world=1)
    assert f0.shape == f1.shape and f0.dtype == np.uint8 and (f0 != f1).any()
    with pytest.raises(ValueError, match="world"):
        venv.render(world=2)


def test_rendered_world_is_the_parallel_envs_frame_with_trails_and_lidar():
    """render(world=b) draws exactly what parallel_env(seed + b) draws after the same actions
    (trails wrapped around a short trail_length, lidar rays, finished cars), also after an
    autoreset."""
    cfg = {"render_lidar": True, "trail_length": 5, "max_steps": 12, "action_type": "normalized"}
    venv = dsbp_env.vector_env("intersection", num_envs=2, render_mode="rgb_array", **cfg)
    penv = dsbp_env.parallel_env("intersection", render_mode="rgb_array", **cfg)
    venv.reset(seed=3)
    penv.reset(seed=4)
    rng = np.random.default_rng(1)
    frames = 0
    for _ in range(30):
        actions = rng.uniform(-1.0, 1.0, size=(2, venv.n_agents, 2))
        _, _, _, _, infos = venv.step(actions)
        if infos["reset"][1]:
            penv.reset()
        else:
            penv.step({a: actions[1, venv.possible_agents.index(a)] for a in penv.agents})
        assert np.array_equal(venv.render(world=1), penv.render())
        frames += 1
    assert frames == 30 and len(venv.trails(1)[0]) == 5


def test_vector_env_pickles_mid_episode_and_continues_identically():
    import pickle

    venv = dsbp_env.vector_env("procedural", num_envs=3, n_vehicles=2, n_obstacles=4)
    venv.reset(seed=1)
    actions = np.zeros((3, 2, 2))
    venv.step(actions)
    copy = pickle.loads(pickle.dumps(venv))
    for _ in range(5):
        a, b = venv.step(actions), copy.step(actions)
        assert a[0].tobytes() == b[0].tobytes() and (a[1] == b[1]).all()
    assert sorted(a[4]) == sorted(dsbp_env.envs.vector.VECTOR_INFO_KEYS)


def test_a_diverged_world_is_truncated_and_flagged_while_the_others_go_on():
    venv = dsbp_env.vector_env("intersection", num_envs=3)
    ref = dsbp_env.vector_env("intersection", num_envs=3)
    venv.reset(seed=0)
    ref.reset(seed=0)
    venv.core.states[1, 2, 3] = 1e3  # as a diverging integrator would leave it
    zeros = np.zeros((3, venv.n_agents, 2))
    obs, rew, term, trunc, info = venv.step(zeros)
    obs_r, rew_r, term_r, trunc_r, _ = ref.step(zeros)
    assert info["nonphysical"].tolist() == [False, True, False]
    assert trunc[1].all() and not term[1].any() and (rew[1] == 0).all() and (obs[1] == 0).all()
    assert not info["alive"][1].any() and np.isfinite(obs).all()
    for w in (0, 2):  # the other worlds are exactly as without the diverged one
        assert obs[w].tobytes() == obs_r[w].tobytes() and (rew[w] == rew_r[w]).all()
        assert (trunc[w] == trunc_r[w]).all() and (term[w] == term_r[w]).all()
    obs, *_, info = venv.step(zeros)  # next_step autoreset: the world starts afresh
    assert info["reset"][1] and not info["nonphysical"].any() and info["alive"][1].all()


def test_reset_worlds_gives_the_autoreset_observations_of_those_worlds():
    a = dsbp_env.vector_env("obstacle_rich", num_envs=3, max_steps=4)
    b = dsbp_env.vector_env("obstacle_rich", num_envs=3, max_steps=4)
    zeros = np.zeros((3, a.n_agents, 2))
    assert not b.started
    a.reset(seed=5)
    obs_b, _ = b.reset(seed=5)
    while not a.needs_reset.any():
        a.step(zeros)
        obs_b, *_ = b.step(zeros)
    ended = a.needs_reset
    assert (ended == b.needs_reset).all() and b.started
    obs_a, *_ = a.step(zeros)  # next_step autoreset of the ended worlds
    fresh = b.reset_worlds(ended, obs_b)
    assert fresh[ended].tobytes() == obs_a[ended].tobytes()
    assert fresh[~ended].tobytes() == obs_b[~ended].tobytes()
    assert not b.needs_reset.any() and b.alive[ended].all()


def test_every_drawn_scenario_is_checked_for_stability_and_tunnelling():
    """A factory's scenarios are checked at every draw: a thin wall that the same cars could
    tunnel through, or cars of other parameters that are unstable at the substep, are refused
    (the stability rule is re-run whenever the cars change)."""
    from dsbp_env.errors import ConfigError
    from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
    from dsbp_env.vehicle import VehicleParams

    def one_car(params: VehicleParams, wall: bool) -> Scenario:
        spec = VehicleSpec(
            start=(20.0, 10.0, 0.0), goal=(90.0, 10.0), goal_radius=2.0, speed=20.0, params=params
        )
        walls = (((50.0, 0.5), (50.2, 0.5), (50.2, 19.5), (50.0, 19.5)),) if wall else ()
        return Scenario("drawn", (0.0, 0.0, 100.0, 20.0), walls, (spec,))

    small, light = VehicleParams(length=0.5, width=0.5), VehicleParams(mass=900.0)
    draws = iter(
        [
            one_car(small, False),  # the template
            one_car(small, False),
            one_car(small, True),
            one_car(small, False),
            one_car(light, False),
            one_car(small, False),
        ]
    )
    venv = dsbp_env.vector_env(lambda rng: next(draws), num_envs=1)
    venv.reset(seed=0)
    with pytest.raises(ConfigError, match="could pass through the obstacle"):
        venv.reset(seed=1)
    venv.reset(seed=2)
    with pytest.raises(ConfigError, match=r"'rk4' is unstable at substep 0\.05 s"):
        venv.reset(seed=3)
    venv.reset(seed=4)


def test_step_arrays_is_step_with_fewer_infos():
    """``step_arrays`` (the SB3 VecEnv's step) gives the same arrays as ``step`` over
    episodes that end and autoreset, and its infos agree with ``step``'s."""
    kw = {"num_envs": 3, "autoreset_mode": "same_step", "max_steps": 40}
    full, lean = (dsbp_env.vector_env("procedural", **kw) for _ in range(2))
    full.reset(seed=5)
    lean.reset(seed=5)
    rng = np.random.default_rng(0)
    ended = done_steps = 0
    for _ in range(120):
        act = rng.uniform(-1.0, 1.0, size=(3, full.n_agents, 2))
        a = full.step(act)
        b = lean.step_arrays(act)
        for x, y in zip(a[:4], b[:4], strict=True):
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes()
        fi, li = a[4], b[4]
        np.testing.assert_array_equal(li["done"], a[2] | a[3])
        for key in ("active", "alive"):
            np.testing.assert_array_equal(li[key], fi[key])
        if li["done"].any():
            done_steps += 1
            for key in ("collision", "goal_reached"):
                np.testing.assert_array_equal(li[key], fi[key])
        else:
            assert "collision" not in li
        if fi["_final_obs"].any():
            ended += 1
            for key in ("final_obs", "_final_obs", "reset"):
                np.testing.assert_array_equal(li[key], fi[key])
        else:
            assert "final_obs" not in li and not fi["reset"].any()
    assert ended >= 3 and done_steps >= 3


def test_goal_distance_of_one_world_is_its_row() -> None:
    from dsbp_env.envs.transition import goal_distance

    env = dsbp_env.vector_env("procedural", num_envs=3, n_vehicles=2, n_obstacles=2)
    env.reset(seed=4)
    env.step(np.zeros((3, 2, 2)))
    full = goal_distance(env.core)
    assert full.shape == (3, 2)
    for w in range(3):
        np.testing.assert_array_equal(goal_distance(env.core, w), full[w])
