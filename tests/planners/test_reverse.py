"""Reverse in the planners: backwards steering, IRRT with gears, cusp timings, wall starts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dsbp_env.integrators import integrate
from dsbp_env.vehicle.params import VehicleParams
from planners.dsbp import DSBPConfig, DSBPPlanner
from planners.experiments.benchmark_set import make_instance, verify
from planners.gears import (
    cap_violation,
    cusps,
    has_reverse,
    segment_gears,
    speed_caps,
    stop_and_go_knots,
)
from planners.problem import PlanningProblem
from planners.result import Budget, PlannerStatus
from planners.rrt import IRRTPlanner
from planners.space import PlanningSpace
from planners.steer import steering_toward
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory

REVERSE = VehicleParams(max_reverse_speed=2.0)


def _bay(seed=0, params=REVERSE):
    """Car 0 of the ``wall_reverse`` instance alone (facing its wall 3-5 m away)."""
    sc = make_instance("wall_reverse", seed)
    car = dataclasses.replace(sc.vehicles[0], params=params)
    return dataclasses.replace(sc, vehicles=(car,))


def test_backwards_pure_pursuit_reaches_a_target_behind_and_aside():
    x = np.array([[0.0, 0.0, 0.0, -2.0, 0.0, 0.0]])
    target = np.array([-6.0, 3.0])  # behind, to the left
    best = np.inf
    for _ in range(50):
        d = steering_toward(x, target, REVERSE, 2.0)
        x = integrate("rk4", x, d, 0.1, 1, params=REVERSE)
        best = min(best, float(np.hypot(*(x[0, :2] - target))))
        if best < 0.6:
            break
    assert best < 0.6  # within the 0.2 m step of the target (a wrong sign diverges)
    assert x[0, 2] < 0.0  # backing up to the left turns the nose clockwise
    forward = np.array([[0.0, 0.0, 0.0, 5.0, 0.0, 0.0]])
    assert steering_toward(forward, np.array([6.0, 3.0]), REVERSE, 5.0)[0] > 0.0


def test_irrt_backs_out_of_a_bay_only_with_reverse():
    sc = _bay()
    problem = PlanningProblem.from_scenario(sc, 0)
    planner = IRRTPlanner(PlanningSpace.from_scenario(sc, 0), {}, seed=1)
    res = planner.solve(problem, Budget(max_seconds=10.0))
    n_sub = planner.substeps_for(problem)
    assert res.status is PlannerStatus.EXACT
    path = res.path
    assert has_reverse(path) and cusps(path)[0] == 0.0  # it starts by backing out
    vx = path.states[1:, 3]
    assert set(np.unique(vx).tolist()) <= {-2.0, 5.0}  # the two gears' constant speeds
    # between cusps, re-integrating the inputs reproduces the states (a cusp resets v_y, r)
    g = segment_gears(path)
    change = np.flatnonzero(g[1:] != g[:-1]) + 1
    for a, b in zip(np.r_[0, change], np.r_[change, g.size], strict=True):
        x = path.states[a].copy()[None]
        if a > 0 or g[a] < 0:  # a cusp: the run sets off at rest in its gear
            x[0, 3:] = (-2.0 if g[a] < 0 else 5.0, 0.0, 0.0)
        for k in range(a, b):
            x = integrate("rk4", x, path.steer[k : k + 1], 0.1 / n_sub, n_sub, params=REVERSE)
        np.testing.assert_allclose(x[0], path.states[b], atol=1e-9)
    forward_only = _bay(params=VehicleParams())
    res_f = IRRTPlanner(PlanningSpace.from_scenario(forward_only, 0), {}, seed=1).solve(
        PlanningProblem.from_scenario(forward_only, 0), Budget(max_iterations=400)
    )
    assert res_f.status is not PlannerStatus.EXACT


def _two_gear_path():
    """Forward 3 m at 5 m/s, a cusp, 2 m back at 2 m/s, a cusp, 4 m forward."""
    xs, vs = [0.0], [5.0]
    for dx, v in ((0.5, 5.0),) * 6 + ((-0.2, -2.0),) * 10 + ((0.5, 5.0),) * 8:
        xs.append(xs[-1] + dx)
        vs.append(v)
    states = np.zeros((len(xs), 6))
    states[:, 0], states[:, 3] = xs, vs
    states[:, 1] = np.linspace(0.0, 1.0, len(xs))  # not a single line: arc > 0 everywhere
    return Trajectory(0.1 * np.arange(len(xs)), states, np.zeros(len(xs)))


def test_gears_cusps_caps_and_the_stop_and_go_profile():
    path = _two_gear_path()
    c = cusps(path)
    assert c.size == 2 and 0.0 < c[0] < c[1] < path.length
    caps = speed_caps(path)
    assert caps.tolist()[0][2] == pytest.approx(2.0)  # the reverse run, at its |v_x|
    assert [row[2] for row in caps.tolist()[1:]] == [0.0, 0.0]  # the cusps
    t, s, v = stop_and_go_knots(path, 0.0, 5.0, 2.0, 3.0)
    acc = np.diff(v) / np.diff(t)
    assert np.all(np.abs(acc) <= 3.0 + 1e-9) and np.all(np.diff(s) >= -1e-12)
    for sc in c:  # standstill at each cusp
        k = int(np.argmin(np.abs(s - sc)))
        assert s[k] == pytest.approx(sc) and v[k] == 0.0
    in_rev = (s[:-1] >= c[0] - 1e-9) & (s[1:] <= c[1] + 1e-9)
    assert np.all(np.maximum(v[:-1], v[1:])[in_rev] <= 2.0 + 1e-9)
    assert s[-1] == pytest.approx(path.length)
    assert cap_violation(s, v, caps, 0.0) is None
    constant = TimedTrajectory.constant_speed(path, 5.0)  # ignores the gears: refused
    why = cap_violation(constant.s_knots, constant.v_knots, caps, 0.6)
    assert why is not None and "reverse run" in why


def test_vt_and_dp_keep_the_caps_of_a_path_with_cusps():
    from planners.path_time_space import PathTimeSpace, TimingProblem
    from planners.vt import VTConfig, VTPlanner

    path = _two_gear_path()
    cfg = VTConfig(dp_fallback=True, feasibility_check_after=50, v_max=5.0)
    res = VTPlanner(PathTimeSpace(path), cfg, seed=0).solve(
        TimingProblem(0.0), Budget(max_seconds=5.0)
    )
    assert res.status is PlannerStatus.EXACT
    tt = res.timing
    lat = res.lattice
    t = np.linspace(0.0, tt.t_end, 4001)
    s, v = tt.s_at(t), tt.speed_at(t)
    c = cusps(path)
    for sc in c:  # crossed at the slowest level at most
        k = int(np.argmax(s >= sc - 1e-9))
        assert v[k] <= lat.dv + 0.01
    rev = (s > c[0] + 1e-6) & (s < c[1] - 1e-6)
    assert np.all(v[rev] <= 2.0 + 1e-9)


@pytest.mark.parametrize("policy", ["leave", "park"])
def test_dsbp_times_two_cars_backing_out_of_bays_and_exact_checks_pass(policy):
    sc = make_instance("wall_reverse", 0)
    res = DSBPPlanner.for_scenario(sc, DSBPConfig(goal_policy=policy), seed=0).solve(
        sc, Budget(max_seconds=20.0)
    )
    assert res.success, res.message
    assert all(has_reverse(p.path_result.path) for p in res.plans)
    checks = verify(sc, list(res.trajectories))
    assert checks["obstacle_clear"] and checks["cars_apart"]
    assert checks["cars_apart_parked"] or policy == "leave"
    top = res.plans[res.order[0]].timing
    for c in cusps(top.path):  # the top car stops at its cusps
        k = int(np.argmin(np.abs(top.s_knots - c)))
        assert top.v_knots[k] == 0.0


def test_a_forward_only_car_facing_a_wall_leaves_budget_for_the_cars_after_it():
    wall = make_instance("wall_start", 0)  # forward only: its path cannot be found
    other = dataclasses.replace(
        wall.vehicles[0], start=(10.0, 37.0, 0.0), goal=(50.0, 37.0), priority=1
    )
    sc = dataclasses.replace(wall, vehicles=(wall.vehicles[0], other))
    res = DSBPPlanner.for_scenario(sc, DSBPConfig(), seed=0).solve(sc, Budget(max_seconds=3.0))
    assert not res.success
    first = res.failures[0]
    assert first.vehicle == 0 and first.stage == "path"
    assert res.plans[0].path_result.stats.seconds <= 0.5 * 3.0 + 0.2  # its share, not all
    assert res.plans[1].path_result.success  # the car after it still got its path
    assert [f.stage for f in res.failures if f.vehicle == 1] == ["skipped"]
