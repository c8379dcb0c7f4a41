"""The compiled IRRT extension kernel takes the NumPy steps' decisions, to rounding."""

from __future__ import annotations

import numpy as np
import pytest

import dsbp_env
from dsbp_env.vehicle.params import VehicleParams
from planners import PlanningSpace
from planners import distance_field as df
from planners.steer import extend_batch


def _batch(rng: np.random.Generator, r: int, side: float, reverse: bool) -> tuple:
    states = np.zeros((r, 6))
    states[:, :2] = rng.uniform(5.0, side - 5.0, (r, 2))
    states[:, 2] = rng.uniform(-np.pi, np.pi, r)
    states[:, 3] = 10.0
    states[:, 4] = rng.normal(0.0, 0.3, r)
    states[:, 5] = rng.normal(0.0, 0.2, r)
    if reverse:
        back = rng.random(r) < 0.4
        states[back, 3] = -2.0
        states[back, 4:] = 0.0
    targets = rng.uniform(0.0, side, (r, 2))
    n_limit = rng.integers(0, 40, r)
    return states, targets, n_limit


def _compare(space: PlanningSpace, method: str, reverse: bool, end_allowed=None) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(3)
    side = space.bounds[2]
    goal = np.array([0.5 * side, 0.5 * side])
    for _ in range(8):
        states, targets, n_limit = _batch(rng, 48, side, reverse)
        kw = dict(
            checker=space.checker,
            params=space.params,
            dt=0.1,
            method=method,
            lookahead=rng.uniform(2.0, 10.0, 48),
            n_interp=4,
            goal=goal,
            goal_radius=0.25 * side,
            n_sub=2,
            end_allowed=end_allowed,
        )
        fast = extend_batch(states, targets, n_limit, compiled=True, **kw)
        ref = extend_batch(states, targets, n_limit, compiled=False, **kw)
        np.testing.assert_array_equal(fast.n_used, ref.n_used)
        np.testing.assert_array_equal(fast.ok, ref.ok)
        np.testing.assert_array_equal(fast.goal_step, ref.goal_step)
        assert fast.traj.shape == ref.traj.shape
        for j in range(states.shape[0]):
            n = ref.n_used[j]
            np.testing.assert_allclose(fast.traj[: n + 1, j], ref.traj[: n + 1, j], atol=1e-9)
            np.testing.assert_allclose(fast.steer[:n, j], ref.steer[:n, j], atol=1e-12)


@pytest.mark.parametrize("method", ["rk4", "euler", "dopri5"])
def test_compiled_extension_matches_numpy_on_a_forest(method: str) -> None:
    sc = dsbp_env.procedural_scenario(4, 10, 0, 120.0)
    _compare(PlanningSpace.from_scenario(sc), method, reverse=False)


def test_compiled_extension_matches_numpy_in_reverse_with_an_end_check() -> None:
    sc = dsbp_env.procedural_scenario(4, 10, 1, 120.0)
    space = PlanningSpace.from_scenario(sc).with_vehicle(VehicleParams(max_reverse_speed=2.0))

    def right_half(x: np.ndarray) -> np.ndarray:
        return x[:, 0] > 60.0

    _compare(space, "rk4", reverse=True, end_allowed=right_half)


def test_compiled_extension_builds_tiles_lazily_on_a_large_map(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(df, "DENSE_MAX_CELLS", 0)  # the stack of tiles, not one dense array
    df._TILED_CACHE.clear()
    sc = dsbp_env.procedural_scenario(4, 10, 2, 120.0)
    space = PlanningSpace.from_scenario(sc)
    assert space.checker.tiles.tiles_built == 0
    _compare(space, "rk4", reverse=False)
    built = space.checker.tiles.tiles_built
    n_tiles = space.checker.tiles.kernel_arrays()[0].size
    assert 0 < built <= n_tiles
    df._TILED_CACHE.clear()
