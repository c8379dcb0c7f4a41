"""ExpertConfig validation, registry wiring, overlays, bad use, and DSBP's start speeds."""

from __future__ import annotations

import numpy as np
import pytest

import dsbp_env
from agents.expert import DSBPExpert, ExpertConfig
from agents.policies.registry import make_policy
from dsbp_env.envs.parallel import parallel_env
from dsbp_env.render.overlays import PathOverlay, TreeOverlay
from planners.dsbp import DSBPPlanner
from planners.result import Budget


def test_config_rejects_unknown_and_bad_values() -> None:
    with pytest.raises(ValueError, match=r"unknown key.*lookahed"):
        ExpertConfig.from_dict({"lookahed": 1.0})
    with pytest.raises(ValueError, match="steering"):
        ExpertConfig(steering="lqr")
    with pytest.raises(ValueError, match=r"VTConfig.margin"):
        ExpertConfig.from_dict({"planner": {"vt": {"margin": -0.1}}})
    with pytest.raises(ValueError, match="plan_attempts"):
        ExpertConfig(plan_attempts=0)
    with pytest.raises(TypeError, match="verify"):
        ExpertConfig(verify=1)
    cfg = ExpertConfig.from_dict(
        {"steering": "stanley", "planner": {"path_options": {"margin": 0.4}}}
    )
    assert cfg.obstacle_margin == 0.4 and cfg.vehicle_margin == 0.6
    assert cfg.replace(seed=3).seed == 3 and ExpertConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown key"):
        DSBPExpert(nonsense=1)


def test_margins_derive_from_the_planner_and_old_keys_are_deprecated() -> None:
    cfg = ExpertConfig()
    assert (cfg.obstacle_margin, cfg.vehicle_margin, cfg.path_planner) == (
        cfg.planner.path_options.margin,
        cfg.planner.vt.margin,
        cfg.planner.path_planner,
    )
    with pytest.warns(DeprecationWarning, match="obstacle_margin"):
        old = ExpertConfig.from_dict({"obstacle_margin": 0.4, "path_planner": "rrt"})
    assert old.obstacle_margin == 0.4 and old.planner.path_options.margin == 0.4
    assert old.path_planner == "rrt" and old.planner.path_options.k == 1
    assert "obstacle_margin" not in old.to_dict() and ExpertConfig.from_dict(old.to_dict()) == old
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="vehicle_margin"):
        ExpertConfig(vehicle_margin=-0.1)
    with pytest.warns(DeprecationWarning), pytest.raises(TypeError, match="path_planner"):
        ExpertConfig(path_planner=1)


def test_registry_overlays_and_act_before_reset() -> None:
    expert = make_policy("dsbp")
    assert isinstance(expert, DSBPExpert) and expert.name == "dsbp"
    env = parallel_env("narrow_passage", render_mode="rgb_array")
    observations, _ = env.reset(seed=0)
    actions = expert.act(observations, env)  # no reset: the expert plans on its own
    assert set(actions) == {"car_0", "car_1"} and expert.stats["decisions"] == 1
    observations, *_ = env.step(actions)
    observations, *_ = env.step(expert.act(observations, env))
    observations, _ = env.reset(seed=0)  # a new episode is noticed (time went back)
    expert.act(observations, env)
    assert expert.stats["decisions"] == 1
    with pytest.raises(TypeError, match="DSBPParallelEnv"):
        expert.reset(object())
    expert = DSBPExpert(draw_trees=True)
    expert.reset(env, 0)
    ovs = expert.overlays()
    paths = [o for o in ovs if isinstance(o, PathOverlay)]
    trees = [o for o in ovs if isinstance(o, TreeOverlay)]
    assert sorted(o.vehicle for o in paths) == [0, 1] and len(trees) == 2
    assert all(len(o.points) > 10 for o in paths)
    assert env.render().shape == (600, 600, 3)  # the env draws the handed overlays


def test_dsbp_start_speeds() -> None:
    scenario = dsbp_env.load_scenario("narrow_passage")
    budget = Budget(max_iterations=4000, max_seconds=20.0)
    planner = DSBPPlanner.for_scenario(scenario, seed=0)
    res = planner.solve(scenario, budget, start_speeds=[0.0, 0.0])
    assert res.success
    first, second = (res.plans[v].timing for v in res.order)
    assert first.v_knots[0] == 0.0 and first.speed_at(first.t_end) == pytest.approx(10.0)
    assert first.s_at(1.0) == pytest.approx(1.5)  # 3 m/s^2 from rest
    assert second.v_knots[0] == 0.0 and np.all(second.v_knots <= 10.0 + 1e-9)
    with pytest.raises(ValueError, match="start_speeds"):
        DSBPPlanner.for_scenario(scenario, seed=0).solve(scenario, budget, start_speeds=[1.0])
    with pytest.raises(ValueError, match="start_speeds"):
        DSBPPlanner.for_scenario(scenario, seed=0).solve(scenario, budget, start_speeds=[-1.0, 0.0])
