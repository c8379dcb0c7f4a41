"""The propagator is stable at every speed and steer for every integrator (substeps from the
linear stability rule), and slow cars find collision-free paths."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from helpers.planning_worlds import exact_clearance

import dsbp_env
from dsbp_env.integrators import INTEGRATORS, integrate
from dsbp_env.vehicle.params import DEFAULT_PARAMS
from planners import (
    Budget,
    IRRTConfig,
    IRRTPlanner,
    PlannerStatus,
    PlanningProblem,
    PlanningSpace,
)
from planners.steer import propagate, stable_step, stable_substeps

# An iteration budget (not wall-clock seconds): the result does not depend on the load
# of the machine.
ITERATION_BUDGET = Budget(max_iterations=20_000, max_seconds=None)

SPEEDS = (0.3, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 4.5, 6.0, 10.0, 15.0, 20.0)  # [m/s]


@functools.cache
def _reference(v: float) -> np.ndarray:
    """rk4 at 5 ms (well inside its stability limit) every 0.1 s, five steer angles."""
    p = DEFAULT_PARAMS
    steers = np.linspace(-p.max_steer, p.max_steer, 5)
    x0 = np.tile([0.0, 0.0, 0.0, v, 0.0, 0.0], (steers.size, 1))
    return integrate("rk4", x0, steers, 0.005, 600, params=p, return_trajectory=True)[::20]


@pytest.mark.parametrize("method", INTEGRATORS)
def test_propagation_is_bounded_over_the_speed_and_steer_sweep(method: str) -> None:
    p = DEFAULT_PARAMS
    steers = np.linspace(-p.max_steer, p.max_steer, 5)
    for v in SPEEDS:
        x0 = np.tile([0.0, 0.0, 0.0, v, 0.0, 0.0], (steers.size, 1))
        n_sub = stable_substeps(method, p, v, 0.1)
        traj = propagate(x0, steers, p, 0.1, 30, method, n_sub)  # 3 s at 0.1 s spacing
        ref = _reference(v)
        assert np.all(np.isfinite(traj)), (method, v)
        # bounded: the lateral states stay within a small multiple of the reference's range
        # (a low-order method near its stability limit overshoots, but does not grow)
        lat, lat_ref = np.abs(traj[..., 4:]), np.abs(ref[..., 4:])
        assert np.all(lat.max(axis=0) <= 2.5 * lat_ref.max(axis=0) + 0.05), (method, v)
        # and the yaw rate settles on the reference's steady state (last second)
        err = np.abs(traj[-10:, :, 5] - ref[-10:, :, 5]).max()
        assert err <= 0.1 * np.abs(ref[-1, :, 5]).max() + 0.05, (method, v, err)


def test_one_substep_at_the_papers_speed_and_more_where_rk4_would_diverge() -> None:
    p = DEFAULT_PARAMS
    assert stable_substeps("rk4", p, 10.0, 0.1) == 1  # the paper's setting is unchanged
    for v in (2.0, 3.0, 4.0):
        assert stable_step("rk4", p, v) < 0.1  # one 0.1 s step diverges here (issue's table)
        assert stable_substeps("rk4", p, v, 0.1) >= 2
    assert stable_substeps("backward_euler", p, 2.0, 0.1) == 1  # A-stable
    with pytest.raises(ValueError, match="substeps"):
        IRRTConfig(substeps=0)


@pytest.mark.parametrize("speed", [2.0, 3.0])
def test_a_slow_car_finds_a_collision_free_path_on_a_builtin(speed: float) -> None:
    sc = dsbp_env.load_scenario("corridor")
    problem = PlanningProblem.from_scenario(sc, 0).at_speed(speed)
    space = PlanningSpace.from_scenario(sc, 0)
    planner = IRRTPlanner(space, seed=0)
    res = planner.solve(problem, ITERATION_BUDGET)
    assert res.status is PlannerStatus.EXACT, res.message
    tr = res.path
    assert np.allclose(tr.states[:, 3], speed) and np.all(np.abs(tr.states[:, 4:]) < 2.0)
    sub = planner.substeps_for(problem)
    fine = integrate(
        "rk4",
        tr.states[:-1],
        tr.steer[:-1],
        0.1 / (10 * sub),
        10 * sub,
        params=space.params,
        return_trajectory=True,
    )
    clr = exact_clearance(fine[..., :3].reshape(-1, 3), space.params, sc.bounds, sc.obstacles)
    assert np.min(clr) >= 0.3 - 0.02
