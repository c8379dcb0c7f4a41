"""The DSBP expert replans when a car is pushed off its plan, and still brings it home."""

from __future__ import annotations

import numpy as np

from agents.expert import DSBPExpert
from dsbp_env.envs.parallel import parallel_env


def _run_with_push(expert: DSBPExpert, push_step: int, dy: float, dtheta: float) -> None:
    env = parallel_env("narrow_passage")
    observations, _ = env.reset(seed=1)
    expert.reset(env, 1)
    step = 0
    while env.agents:
        if step == push_step:
            env.world.states[1, 1] += dy  # a gust: car_1 shifted sideways and turned
            env.world.states[1, 2] += dtheta
        actions = expert.act(observations, env)
        observations, *_ = env.step(actions)
        step += 1
    return env


def test_push_triggers_replan_and_cars_still_arrive() -> None:
    expert = DSBPExpert()
    env = _run_with_push(expert, push_step=15, dy=0.8, dtheta=0.1)
    assert expert.stats["replans"] >= 1
    first = expert.replan_log[0]
    assert first["car"] == 1 and first["why"] in ("cross_track", "timing", "heading")
    assert abs(first["time"] - 1.5) < 1e-9  # at the first decision after the push
    assert env.world.finished.all() and not env.world.crashed.any()


def test_no_push_no_replan_and_plan_relative_trigger() -> None:
    expert = DSBPExpert()
    _run_with_push(expert, push_step=-1, dy=0.0, dtheta=0.0)
    assert expert.stats["replans"] == 0
    # without the verified prediction the trigger is the error from the plan itself
    blind = DSBPExpert(verify=False, replan_cooldown=0.5)
    env = _run_with_push(blind, push_step=10, dy=1.5, dtheta=0.0)
    assert blind.stats["replans"] >= 1
    assert blind.replan_log[0]["car"] == 1
    assert np.isfinite(env.world.states).all()
