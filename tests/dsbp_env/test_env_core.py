"""The physics core: specialised dynamics, actuators, integrator registry and parameter groups."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from helpers.env_scenarios import car, scenario

import dsbp_env
from dsbp_env.core import World
from dsbp_env.core.group_dynamics import GroupDynamics
from dsbp_env.integrators import INTEGRATORS, get_integrator, max_stable_substep
from dsbp_env.scenarios.scenario import VehicleSpec
from dsbp_env.vehicle import VehicleParams, bicycle_dynamics


@pytest.mark.parametrize("with_hint", [False, True])
def test_group_dynamics_equals_the_vehicle_model(with_hint):
    rng = np.random.default_rng(0)
    params = VehicleParams(mass=1200.0, lf=1.0, cornering_stiffness_rear=90_000.0)
    x = rng.normal(size=(200, 6))
    x[:, 3] = rng.uniform(0.0, 25.0, 200)  # kinematic, blended and dynamic regimes
    x[:50, 3] = rng.uniform(4.0, 25.0, 50)
    steer = rng.uniform(-0.6, 0.6, 200)
    accel = rng.uniform(-6.0, 3.0, 200)
    f = GroupDynamics(params, substep=0.05)
    f.set_inputs(steer, accel, x[:, 3] if with_hint else None)
    np.testing.assert_allclose(
        f(x), bicycle_dynamics(x, steer, params, accel), rtol=1e-12, atol=1e-9
    )
    # fast path: every car above the blend band
    fast = x[:50]
    f.set_inputs(steer[:50], np.zeros(50), fast[:, 3])
    np.testing.assert_allclose(
        f(fast), bicycle_dynamics(fast, steer[:50], params), rtol=1e-12, atol=1e-9
    )


def test_world_matches_a_reference_rk4_loop():
    # steer command 0.05 rad is reached in the first substep (1 rad/s x 0.05 s), speed held.
    sc = scenario(car(20.0, 50.0, 0.3, goal=(190.0, 90.0)))
    world = World(sc, substep=0.05, integrator="rk4")
    world.set_commands(np.array([0.05]), np.array([10.0]))
    world.step(40)
    p = VehicleParams()
    x = np.array([[20.0, 50.0, 0.3, 10.0, 0.0, 0.0]])
    rk4 = get_integrator("rk4")
    for _ in range(40):
        x = rk4.step(lambda s: bicycle_dynamics(s, 0.05, p, 0.0), x, 0.05)
    np.testing.assert_allclose(world.states, x, rtol=1e-11, atol=1e-11)
    assert world.time == pytest.approx(2.0)
    assert world.steer[0] == pytest.approx(0.05)


@pytest.mark.parametrize("name", INTEGRATORS)
def test_every_integrator_drives_the_env(name):
    # at a substep within the method's speed-range stability limit (ab4, euler: below 0.05 s)
    n_sub = max(2, math.ceil(0.1 / min(max_stable_substep(name), 0.1)))
    env = dsbp_env.parallel_env("intersection", integrator=name, max_steps=30, substep=0.1 / n_sub)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    while env.agents:
        obs, *_ = env.step(
            {a: env.action_space(a).sample() * 0 + rng.uniform(0, 1, 2) for a in env.agents}
        )
        assert all(np.isfinite(o).all() for o in obs.values())


def test_integrators_agree_on_a_smooth_turn():
    sc = scenario(car(20.0, 50.0, 0.0, goal=(190.0, 90.0)))
    finals = {}
    for name in ("rk4", "rk6", "dopri5"):
        world = World(sc, integrator=name)
        world.set_commands(np.array([0.2]), np.array([12.0]))
        world.step(40)
        finals[name] = world.states[0].copy()
    np.testing.assert_allclose(finals["rk4"], finals["rk6"], atol=1e-5)
    np.testing.assert_allclose(finals["rk6"], finals["dopri5"], atol=1e-5)


def test_cars_with_different_params_are_integrated_with_their_own():
    light = dataclasses.replace(VehicleParams(), mass=1200.0, length=3.5, width=1.6)
    a = VehicleSpec(start=(20.0, 20.0, 0.0), goal=(190.0, 20.0), params=light)
    b = VehicleSpec(start=(20.0, 70.0, 0.0), goal=(190.0, 70.0))
    both = World(scenario(a, b))
    alone_a, alone_b = World(scenario(a)), World(scenario(b))
    for w in (both, alone_a, alone_b):
        w.set_commands(np.full(w.n, 0.3), np.full(w.n, 14.0))
        w.step(30)
    np.testing.assert_allclose(both.states[0], alone_a.states[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(both.states[1], alone_b.states[0], rtol=1e-12, atol=1e-12)
    assert not np.allclose(
        alone_a.states[0, 1:], alone_b.states[0, 1:] - np.array([50.0, 0, 0, 0, 0])
    )  # the light car really turned differently
    corners = both.corners
    assert np.linalg.norm(corners[0, 1] - corners[0, 0]) == pytest.approx(3.5)


def test_steer_rate_limit():
    sc = scenario(car(20.0, 50.0, goal=(190.0, 50.0)))
    world = World(sc)
    world.set_commands(np.array([0.6]), np.array([10.0]))
    steers = []
    for _ in range(14):
        world.step(1)
        steers.append(world.steer[0])
    np.testing.assert_allclose(np.diff([0.0, *steers])[:12], 0.05)  # 1 rad/s x 0.05 s
    assert steers[-1] == pytest.approx(0.6)


def test_bad_world_inputs():
    sc = scenario(car(20.0, 50.0))
    with pytest.raises(ValueError, match="wreck_policy"):
        World(sc, wreck_policy="burn")
    with pytest.raises(ValueError, match="substep"):
        World(sc, substep=0.0)
    with pytest.raises(ValueError, match="start_poses"):
        World(sc).reset(np.zeros((2, 3)))
    with pytest.raises(TypeError, match="Scenario"):
        World("intersection")


def test_snapshot_restore_replays_exactly():
    env = dsbp_env.parallel_env("intersection")
    env.reset(seed=0)
    for _ in range(5):
        env.step({})
    world = env.world
    snap = world.snapshot()
    world.step(20)
    after = world.states.copy()
    world.restore(snap)
    world.step(20)
    np.testing.assert_array_equal(world.states, after)
    copy = World(world.scenario)
    copy.restore(snap)
    copy.step(20)
    np.testing.assert_array_equal(copy.states, after)
    with pytest.raises(ValueError, match="snapshot"):
        World(scenario(car(20.0, 50.0))).restore(snap)
