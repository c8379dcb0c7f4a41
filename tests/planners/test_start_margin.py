"""The planners and ``dsbp scenarios validate`` agree on starts inside the planners' margin."""

from __future__ import annotations

import dataclasses

import pytest

import dsbp_env
from dsbp_env.scenarios.validation import PLANNER_MARGIN, start_clearances, validate_scenario
from planners import DSBPConfig, DSBPPlanner, IRRTConfig, PlannerStatus


@pytest.mark.parametrize("gap", [0.05, 0.2, 0.29])
def test_a_start_inside_the_margin_is_invalid_start_at_once(gap: float) -> None:
    sc = dsbp_env.load_scenario("obstacle_rich")
    x, _, _ = sc.vehicles[1].start
    y1 = sc.bounds[3]
    near = dataclasses.replace(sc.vehicles[1], start=(x, y1 - 0.9 - gap, 0.0))
    tight = validate_scenario(dataclasses.replace(sc, vehicles=(sc.vehicles[0], near)))
    assert start_clearances(tight)[1] == pytest.approx(gap, abs=1e-9)  # valid for the env
    assert PLANNER_MARGIN == IRRTConfig().margin  # the margin validate warns about
    for mode in ("paper", "alternatives"):
        res = DSBPPlanner.for_scenario(tight, DSBPConfig(mode=mode), seed=0).solve(tight)
        assert res.status is PlannerStatus.INVALID_START and res.attempts == 0
        assert res.failures[0].vehicle == 1 and res.failures[0].stage == "setup"
        assert res.seconds < 2.0  # checked before any car is planned, not after the budget
