"""Settings the env refuses (unstable integrators, tunnelling) and the non-physical-state check."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.env_scenarios import box, car, scenario

import dsbp_env
from dsbp_env import collision_name
from dsbp_env.core import safety, world
from dsbp_env.errors import ConfigError, NonPhysicalStateError
from dsbp_env.geometry.collision import ObstacleSet
from dsbp_env.integrators import max_stable_substep
from dsbp_env.scenarios.scenario import VehicleSpec
from dsbp_env.vehicle import VehicleParams

SMALL = VehicleParams(length=0.5, width=0.5)


def _thin_wall(params: VehicleParams = SMALL, x: float = 40.5):
    """A car at 20 m/s heading east at a 0.2 m thick wall whose face is at x = 50."""
    spec = VehicleSpec(
        start=(x, 10.0, 0.0), goal=(60.0, 10.0), goal_radius=2.0, speed=20.0, params=params
    )
    return scenario(spec, obstacles=(box(50.0, 0.5, 50.2, 19.5),), bounds=(0, 0, 100, 20))


def _drive(env) -> dict:
    env.reset(seed=0)
    info: dict = {}
    while env.agents:
        *_, infos = env.step({a: np.array([0.0, 20.0], dtype=np.float32) for a in env.agents})
        info.update(infos)
    return info["car_0"]


@pytest.mark.parametrize("name", ["ab4", "euler"])
def test_unstable_integrator_at_the_default_substep_is_refused(name: str) -> None:
    limit = max_stable_substep(name)
    with pytest.raises(ConfigError) as info:
        dsbp_env.parallel_env("intersection", integrator=name)
    msg = str(info.value)
    assert f"'{name}'" in msg and "substep 0.05 s" in msg and f"{limit:.4g} s" in msg
    ok = dsbp_env.parallel_env(
        "intersection", integrator=name, max_steps=20, substep=0.1 / np.ceil(0.1 / limit)
    )
    ok.reset(seed=0)
    while ok.agents:
        ok.step({a: ok.action_space(a).sample() for a in ok.agents})
    speeds = np.hypot(ok.world.states[:, 3], ok.world.states[:, 4])
    assert np.all(speeds <= 20.0 + 1e-9)


def test_scenario_params_decide_the_limit() -> None:
    light = VehicleParams(mass=900.0)  # rk4's limit falls to 0.042 s
    sc = scenario(VehicleSpec(start=(20.0, 50.0, 0.0), goal=(190.0, 50.0), params=light))
    with pytest.raises(ConfigError, match=r"'rk4' is unstable at substep 0.05 s.*0.04246 s"):
        dsbp_env.parallel_env(sc)
    dsbp_env.parallel_env(sc, substep=0.025)
    dsbp_env.parallel_env(sc, integrator="trapezoidal", substep=0.1, control_period=0.1)


def test_small_fast_car_would_tunnel_and_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ConfigError, match=r"vehicles\[0\] moves up to 1 m.*thinnest obstacle"):
        dsbp_env.parallel_env(_thin_wall())
    # what the rule prevents: without it the car drives through the wall to its goal
    monkeypatch.setattr(world, "check_world_settings", lambda *a: None)
    info = _drive(dsbp_env.parallel_env(_thin_wall(), action_type="physical"))
    assert info["goal_reached"] and collision_name(info["collision"]) == "none"
    monkeypatch.undo()
    # at a substep the rule allows, the crash is seen
    info = _drive(dsbp_env.parallel_env(_thin_wall(), substep=0.025, action_type="physical"))
    assert collision_name(info["collision"]) == "obstacle"


def test_default_car_with_one_substep_per_control_step_is_refused() -> None:
    sc = _thin_wall(VehicleParams(), x=30.0)
    with pytest.raises(ConfigError, match=r"'rk4' is unstable at substep 0\.25 s"):
        dsbp_env.parallel_env(sc, substep=0.25, control_period=0.25)
    with pytest.raises(ConfigError, match="could pass through the obstacle"):
        dsbp_env.parallel_env(sc, substep=0.25, control_period=0.25, integrator="trapezoidal")


def test_cars_could_pass_through_each_other() -> None:
    sc = scenario(car(20.0, 50.0, goal=(190.0, 50.0)), car(180.0, 50.0, np.pi, goal=(10.0, 50.0)))
    with pytest.raises(ConfigError, match=r"vehicles\[0\] and vehicles\[1\].*each other"):
        dsbp_env.parallel_env(sc, substep=0.1, control_period=0.1, integrator="trapezoidal")
    dsbp_env.parallel_env(sc)  # the defaults are fine


def test_builtin_scenarios_pass_at_the_defaults() -> None:
    for name in dsbp_env.BUILTIN_SCENARIOS:
        dsbp_env.parallel_env(name)


def test_thinnest_obstacle_width() -> None:
    def width(*polys) -> float:
        return safety.thinnest_obstacle_width(
            ObstacleSet([np.array(p) for p in polys], (-50, -50, 50, 50)).pieces
        )

    assert width(box(0, 0, 3, 0.2), box(5, 5, 9, 9)) == pytest.approx(0.2)
    l_shape = ((0, 0), (10, 0), (10, 0.5), (0.5, 0.5), (0.5, 10), (0, 10))  # 0.5 m thin arms
    assert width(l_shape) <= 0.5 + 1e-12
    assert width() == np.inf


@pytest.mark.parametrize("poke", [(3, 1e3), (4, np.inf), (0, np.nan)])
def test_non_physical_state_raises(poke: tuple[int, float]) -> None:
    env = dsbp_env.parallel_env("intersection")
    env.reset(seed=0)
    col, value = poke
    env.world.states[1, col] = value  # as a diverging integrator would leave it
    with pytest.raises(NonPhysicalStateError, match=r"car\(s\) \[1\]"):
        env.step({a: env.action_space(a).sample() for a in env.agents})


def test_pairs_false_skips_only_the_car_car_rule() -> None:
    """The vector env checks a new map with the cars of a checked scenario this way."""
    sc = scenario(car(20.0, 50.0, goal=(190.0, 50.0)), car(180.0, 50.0, np.pi, goal=(10.0, 50.0)))
    obstacles = ObstacleSet(sc.obstacle_arrays(), sc.bounds)
    with pytest.raises(ConfigError, match="each other"):
        safety.check_tunnelling(sc, 0.1, obstacles)
    safety.check_tunnelling(sc, 0.1, obstacles, pairs=False)
    thin = _thin_wall()
    with pytest.raises(ConfigError, match="thinnest obstacle"):
        safety.check_tunnelling(
            thin, 0.05, ObstacleSet(thin.obstacle_arrays(), thin.bounds), pairs=False
        )
