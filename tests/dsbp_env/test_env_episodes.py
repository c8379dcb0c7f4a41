"""Episode semantics of DSBPParallelEnv: goals, collisions, wrecks, truncation, actions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.env_scenarios import (
    box,
    car,
    head_on_scenario,
    scenario,
    wall_scenario,
    wreck_scenario,
)

import dsbp_env
from dsbp_env.envs.infos import REWARD_KEYS, collision_code

OBSTACLE, VEHICLE, BOUNDARY = (collision_code(k) for k in ("obstacle", "vehicle", "boundary"))

STRAIGHT = np.array([0.0, 10.0], dtype=np.float32)


def run_until_done(env, actions_fn, max_steps: int = 1000):
    """Step until no agent is left; returns {agent: (step, info, reward, terminated)}."""
    ends = {}
    step = 0
    while env.agents and step < max_steps:
        step += 1
        _, rew, term, trunc, infos = env.step(actions_fn(env))
        for a in term:
            if term[a] or trunc[a]:
                ends[a] = (step, infos[a], rew[a], term[a])
    return ends


def hold(env):
    return {}


def test_wall_crash_at_the_exact_substep():
    # Front bumper at 12.25 m, wall face at 20 m: contact after 7.75 m at 10 m/s = 0.775 s,
    # first seen at the substep ending at 0.80 s = control step 8.
    env = dsbp_env.parallel_env(wall_scenario(), action_type="physical")
    env.reset(seed=0)
    ends = run_until_done(env, lambda e: {"car_0": STRAIGHT})
    step, info, reward, terminated = ends["car_0"]
    assert step == 8 and terminated
    assert info["collision"] == OBSTACLE and info["collided_with"] == -1
    assert not info["goal_reached"]
    assert env.world.event_time[0] == pytest.approx(0.8)
    assert env.world.states[0, 0] == pytest.approx(10.0 + 8.0)  # frozen at the crash substep
    assert info["reward_collision"] == -50.0
    assert reward == pytest.approx(sum(info[k] for k in REWARD_KEYS))


def test_grazing_corner_is_exact_not_conservative():
    # The car (half width 0.9 m) drives along y=50 past a block whose corner is at y=48.9+-eps.
    for gap, crashed in ((0.01, False), (-0.01, True)):
        top = 50.0 - 0.9 - gap
        sc = scenario(
            car(10.0, 50.0, goal=(100.0, 50.0), radius=2.0), obstacles=(box(30.0, 40.0, 34.0, top),)
        )
        env = dsbp_env.parallel_env(sc)
        env.reset(seed=0)
        ends = run_until_done(env, hold)
        info = ends["car_0"][1]
        assert (info["collision"] == OBSTACLE) is crashed
        assert info["goal_reached"] is (not crashed)


def test_non_convex_obstacle_notch_is_free_space():
    # A U-shaped obstacle opening toward the car: the car drives into the notch and stops
    # there without touching (its convex hull or bounding box would collide).
    u = (
        (40.0, 44.0),
        (56.0, 44.0),
        (56.0, 56.0),
        (40.0, 56.0),
        (40.0, 53.0),
        (52.0, 53.0),
        (52.0, 47.0),
        (40.0, 47.0),
    )
    sc = scenario(car(20.0, 50.0, goal=(190.0, 90.0)), obstacles=(u,))
    env = dsbp_env.parallel_env(sc, max_steps=60, action_type="physical")
    env.reset(seed=0)
    # Braking from 10 m/s at 6 m/s^2 takes 8.33 m: brake when the front bumper is at 40.5 m.
    for _ in range(60):
        x = env.world.states[0, 0]
        cmd = 10.0 if x + 2.25 + 8.4 < 50.0 else 0.0
        _, _, term, trunc, infos = env.step({"car_0": np.array([0.0, cmd])})
        if term["car_0"] or trunc["car_0"]:
            break
    assert infos["car_0"]["collision"] == 0
    assert trunc["car_0"]
    x = env.world.states[0, 0]
    assert 42.0 < x and x + 2.25 < 52.0  # inside the notch, short of its back wall
    assert env.world.states[0, 3] == pytest.approx(0.0, abs=1e-9)


def test_boundary_collision():
    sc = scenario(car(10.0, 50.0, math.pi / 2, goal=(190.0, 50.0)))
    env = dsbp_env.parallel_env(sc)
    env.reset(seed=0)
    info = run_until_done(env, hold)["car_0"][1]
    assert info["collision"] == BOUNDARY


def test_head_on_collision_names_the_other_car():
    env = dsbp_env.parallel_env(head_on_scenario())
    env.reset(seed=0)
    ends = run_until_done(env, hold)
    # Bumpers 35.5 m apart closing at 20 m/s: contact at 1.775 s, seen at 1.80 s (step 18).
    assert ends["car_0"][0] == ends["car_1"][0] == 18
    assert ends["car_0"][1]["collision"] == VEHICLE
    assert ends["car_0"][1]["collided_with"] == 1 and env.agent_name(1) == "car_1"
    assert ends["car_1"][1]["collided_with"] == 0


@pytest.mark.parametrize("policy", ["remain", "remove"])
def test_wreck_policy(policy):
    env = dsbp_env.parallel_env(wreck_scenario(), wreck_policy=policy)
    obs, _ = env.reset(seed=0)
    lidar0 = 9  # first lidar entry (after ego 6 + goal 3)
    ends = {}
    step = 0
    while env.agents:
        step += 1
        obs, _, term, trunc, infos = env.step({})
        for a in term:
            if term[a] or trunc[a]:
                ends[a] = (step, infos[a])
        if "car_0" in ends and "car_1" in obs and "car_1" not in ends:
            x1 = env.world.states[1, 0]
            ahead = obs["car_1"][lidar0]
            expected = (38.0 - 2.25 if policy == "remain" else 40.0) - x1
            if expected < 50.0:
                assert ahead == pytest.approx(expected, abs=1e-3)
    # car_0 hits the block at 1.8 s (front bumper 22.25 -> 40 m) and stops at x = 38 m.
    assert ends["car_0"][1]["collision"] == OBSTACLE
    assert env.world.states[0, 0] == pytest.approx(38.0)
    info1 = ends["car_1"][1]
    if policy == "remain":
        assert info1["collision"] == VEHICLE and info1["collided_with"] == 0
        assert env.world.states[1, 0] + 2.25 == pytest.approx(35.75, abs=0.26)
    else:
        assert info1["collision"] == OBSTACLE and info1["collided_with"] == -1
        assert env.world.states[1, 0] + 2.25 == pytest.approx(40.0, abs=0.26)


def test_goal_termination_and_the_car_leaves_the_world():
    # car_0 reaches its goal (x >= 55) at 3.5 s; car_1 then drives through that spot.
    sc = scenario(
        car(20.0, 50.0, goal=(60.0, 50.0), radius=5.0),
        car(2.5, 50.0, goal=(190.0, 50.0)),
        bounds=(0.0, 0.0, 200.0, 100.0),
    )
    env = dsbp_env.parallel_env(sc, max_steps=300)
    env.reset(seed=0)
    ends = run_until_done(env, hold)
    step, info, _reward, terminated = ends["car_0"]
    assert step == 35 and terminated and info["goal_reached"] and info["collision"] == 0
    assert info["reward_goal"] == 50.0
    assert ends["car_1"][1]["goal_reached"] and ends["car_1"][1]["collision"] == 0
    assert env.world.finished.all()


def test_progress_reward_sums_to_distance_gained():
    sc = scenario(car(20.0, 50.0, goal=(60.0, 50.0), radius=5.0))
    env = dsbp_env.parallel_env(sc, reward_time=0.0, reward_goal=0.0)
    _, infos = env.reset(seed=0)
    d0 = infos["car_0"]["distance_to_goal"]
    total = 0.0
    while env.agents:
        _, rew, _, _, infos = env.step({})
        total += rew["car_0"]
    assert total == pytest.approx(d0 - infos["car_0"]["distance_to_goal"])
    assert 0.0 < infos["car_0"]["distance_to_goal"] <= 5.0


def test_truncation_hits_every_remaining_car():
    env = dsbp_env.parallel_env("intersection", max_steps=5)
    env.reset(seed=0)
    for _ in range(4):
        _, _, term, trunc, _ = env.step({})
        assert not any(trunc.values())
    _, _, term, trunc, _ = env.step({})
    assert all(trunc.values()) and not any(term.values())
    assert set(trunc) == set(env.possible_agents)
    assert env.agents == []
    assert env.step({}) == ({}, {}, {}, {}, {})  # over: empty dicts until reset
    with pytest.raises(RuntimeError, match="reset"):
        dsbp_env.parallel_env("intersection").step({})


def test_actions_are_clipped_and_missing_actions_hold_the_command():
    env = dsbp_env.parallel_env(wall_scenario(), action_type="physical")
    env.reset(seed=0)
    env.step({"car_0": np.array([5.0, 99.0])})
    world = env.world
    assert world.steer_command[0] == pytest.approx(0.6)  # max_steer
    assert world.speed_command[0] == pytest.approx(20.0)  # max_speed
    assert world.steer[0] == pytest.approx(0.1)  # 2 substeps x 1 rad/s x 0.05 s
    assert world.states[0, 3] == pytest.approx(10.0 + 0.3)  # 3 m/s^2 for 0.1 s
    env.step({})  # hold
    assert world.steer[0] == pytest.approx(0.2)
    assert world.states[0, 3] == pytest.approx(10.6)
    env.step({"car_0": None})  # None also holds
    assert world.steer[0] == pytest.approx(0.3)


def test_normalized_actions_are_the_default_and_map_onto_the_physical_ranges():
    assert dsbp_env.EnvConfig().action_type == "normalized"
    env = dsbp_env.parallel_env(wall_scenario())
    env.reset(seed=0)
    space = env.action_space("car_0")
    assert np.all(space.low == -1.0) and np.all(space.high == 1.0)
    env.step({"car_0": np.array([-1.0, 0.0])})
    assert env.world.steer_command[0] == pytest.approx(-0.6)
    assert env.world.speed_command[0] == pytest.approx(10.0)
    env.step({"car_0": np.array([3.0, -7.0])})  # clipped to [-1, 1] first
    assert env.world.steer_command[0] == pytest.approx(0.6)
    assert env.world.speed_command[0] == pytest.approx(0.0)


def test_start_speed_zero_and_speed_control_never_overshoots():
    env = dsbp_env.parallel_env(wall_scenario(), start_speed="zero", action_type="physical")
    env.reset(seed=0)
    assert env.world.states[0, 3] == 0.0
    speeds = []
    for _ in range(6):
        env.step({"car_0": np.array([0.0, 1.0])})
        speeds.append(env.world.states[0, 3])
    assert speeds[0] == pytest.approx(0.3)  # max_accel 3 m/s^2 for 0.1 s
    assert max(speeds) <= 1.0 + 1e-12 and speeds[-1] == pytest.approx(1.0)


def test_start_jitter_comes_from_np_random():
    sc = dsbp_env.load_scenario("intersection")
    env = dsbp_env.parallel_env(sc, start_jitter_xy=1.0, start_jitter_heading=0.1)
    env.reset(seed=3)
    a = env.world.states.copy()
    env.reset(seed=3)
    b = env.world.states.copy()
    env.reset(seed=4)
    c = env.world.states.copy()
    starts = np.array([v.start for v in sc.vehicles])
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.all(np.abs(a[:, :2] - starts[:, :2]) <= 1.0)
    assert np.all(np.abs(a[:, 2] - starts[:, 2]) <= 0.1) and not np.allclose(a[:, :3], starts)


def test_procedural_scenarios_change_per_reset_with_fixed_agents():
    env = dsbp_env.parallel_env("procedural", n_vehicles=3, n_obstacles=5)
    assert env.possible_agents == ["car_0", "car_1", "car_2"]
    env.reset(seed=1)
    first = env.scenario
    env.reset()
    second = env.scenario
    env.reset(seed=1)
    again = env.scenario
    assert first != second and first == again
    assert env.possible_agents == ["car_0", "car_1", "car_2"]


def test_callable_scenario_factory_gets_the_env_rng():
    seen = []

    def factory(rng):
        seen.append(rng)
        x = float(rng.uniform(10.0, 20.0))
        return scenario(car(x, 50.0), name="factory")

    env = dsbp_env.parallel_env(factory)
    env.reset(seed=5)
    assert seen[-1] is env.np_random
    x = env.world.states[0, 0]
    env.reset(seed=5)
    assert env.world.states[0, 0] == x


def test_set_overlays_and_rgb_frames():
    from dsbp_env.render.overlays import PathOverlay

    env = dsbp_env.parallel_env("obstacle_rich", render_mode="rgb_array", render_lidar=True)
    env.reset(seed=0)
    plain = env.render()
    env.set_overlays(
        [PathOverlay(np.array([[5.0, 5.0], [60.0, 60.0]]), color=(255, 0, 0), width=3, vehicle=0)]
    )
    with_path = env.render()
    assert plain.shape == (600, 600, 3) and plain.dtype == np.uint8
    assert not np.array_equal(plain, with_path)
    with pytest.raises(TypeError, match="PathOverlay"):
        env.set_overlays(["not an overlay"])
    env.reset(seed=0)
    assert np.array_equal(env.render(), plain)  # reset clears the overlays
    env.close()


def test_render_without_mode_warns_and_returns_none():
    env = dsbp_env.parallel_env("obstacle_rich")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_state_matches_state_space():
    env = dsbp_env.parallel_env("intersection")
    env.reset(seed=0)
    s = env.state()
    assert s.shape == env.state_space.shape == (13 * 4 + 1,)
    assert env.state_space.contains(s)
    world = env.world
    assert s[0] == pytest.approx(world.states[0, 0]) and s[13] == pytest.approx(world.states[1, 0])
    assert s[10] == 1.0  # car_0 alive
