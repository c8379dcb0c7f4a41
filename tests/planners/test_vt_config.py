"""VT and TimedTrajectory: bad input gets a clear error; timing queries behave."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.vt_synthetic import straight_path

from planners.result import PlannerStatus
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory
from planners.vt import VTConfig, VTPlanner

# the (t, s) planner through its deprecated form (no PathTimeSpace): kept working as a shim
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"k": 0}, "k"),
        ({"a_max": 0.0}, "a_max"),
        ({"a_max": -1.0}, "a_max"),
        ({"v_max": 0.0}, "v_max"),
        ({"v_min": -1.0}, "v_min"),
        ({"time_step": 0.0}, "time_step"),
        ({"v_min": 5.0, "v_max": 4.0}, "v_max"),
        ({"max_edge_time": -1.0}, "max_edge_time"),
        ({"xobs_ds": 0.0}, "xobs_ds"),
        ({"margin": -0.1}, "margin"),
        ({"line_sample_speed": "fast"}, "line_sample_speed"),
    ],
)
def test_vt_config_rejects_bad_limits(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        VTConfig(**kwargs)


def test_vt_config_from_dict_and_types() -> None:
    assert VTConfig.from_dict({"k": 4}).k == 4
    with pytest.raises(ValueError, match="unknown key"):
        VTConfig.from_dict({"kk": 4})
    with pytest.raises(TypeError, match="k"):
        VTConfig(k=2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown option"):
        VTPlanner(speed=3)


def test_vt_solve_rejects_bad_paths_and_speeds() -> None:
    path = straight_path((0.0, 0.0), 0.0, 20.0)
    with pytest.raises(ValueError, match="empty"):
        VTPlanner().solve(Trajectory.empty(), [])
    with pytest.raises(TypeError, match="Trajectory"):
        VTPlanner().solve(np.zeros((3, 6)), [])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="start speed"):
        VTPlanner(v_max=5.0).solve(path, [], start_speed=8.0)
    with pytest.raises(ValueError, match="time step"):
        VTPlanner(time_step=0.23).solve(path, [])


def test_vt_waits_from_rest_with_v_max_set() -> None:
    path = straight_path((0.0, 0.0), 0.0, 20.0)
    res = VTPlanner(v_max=8.0, seed=1).solve(path, [], start_speed=0.0)
    assert res.status is PlannerStatus.EXACT
    tt = res.timing
    assert tt is not None and tt.speed_at(0.0) == 0.0
    assert np.all(np.abs(np.diff(tt.v_knots) / np.diff(tt.t_knots)) <= 3.0 + 1e-9)


def test_timed_trajectory_queries_and_presence() -> None:
    path = straight_path((0.0, 0.0), 0.0, 20.0)
    tt = TimedTrajectory.constant_speed(path, 10.0, vehicle=2)
    assert tt.t_end == pytest.approx(2.0)
    np.testing.assert_allclose(tt.pose_at(np.array([0.0, 1.0])), [[0, 0, 0], [10, 0, 0]], atol=1e-9)
    assert tt.pose_at(np.zeros((2, 3))).shape == (2, 3, 3)
    assert list(tt.is_present(np.array([-0.1, 0.0, 2.0, 2.1]))) == [False, True, True, False]
    rows = tt.sample(0.3)
    assert rows.shape[1] == 5 and rows[-1, 0] == pytest.approx(2.0) and rows[0, 0] == 0.0
    np.testing.assert_allclose(rows[:, 4], 10.0)
    with pytest.raises(ValueError, match="dt"):
        tt.sample(0.0)
    with pytest.raises(ValueError, match="inconsistent"):
        TimedTrajectory(path, np.array([0.0, 1.0]), np.array([0.0, 5.0]), np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match="monotone"):
        TimedTrajectory(path, np.array([0.0, 1.0]), np.array([5.0, 0.0]), np.array([0, -10.0]))
    with pytest.raises(ValueError, match="non-empty"):
        TimedTrajectory.constant_speed(Trajectory.empty(), 1.0)


@pytest.mark.parametrize("start_speed", [1e-9, 1e-4, 0.2])
def test_near_rest_start_speed_keeps_the_lattice_small(start_speed: float) -> None:
    """A car creeping at a tiny speed is timed from rest instead of on a huge lattice."""
    path = straight_path((0.0, 0.0), 0.0, 40.0)
    config = VTConfig(v_max=10.0)
    result = VTPlanner(config, seed=0).solve(path, (), start_speed=start_speed)
    assert result.status is PlannerStatus.EXACT
    assert result.lattice.c0 == 0
    assert result.lattice.c_max <= 10.0 / (0.5 * config.a_max * config.time_step) + 1
    assert result.timing.t_end < 40.0 / 10.0 + 10.0 / config.a_max + 1.0
