"""Trajectory: validation, arc length, interpolation by arc length and time."""

from __future__ import annotations

import numpy as np
import pytest

from planners.trajectory import Trajectory


def _line(n: int = 11, speed: float = 10.0, dt: float = 0.1) -> Trajectory:
    t = np.arange(n) * dt
    states = np.zeros((n, 6))
    states[:, 0] = speed * t
    states[:, 3] = speed
    return Trajectory(t, states, np.zeros(n))


def test_length_duration_and_arc_length_of_a_straight_line() -> None:
    tr = _line()
    assert tr.length == pytest.approx(10.0)
    assert tr.duration == pytest.approx(1.0)
    assert np.allclose(tr.arc_length, np.arange(11) * 1.0)
    assert tr.positions.shape == (11, 2) and len(tr) == 11


def test_pose_at_s_interpolates_and_clips() -> None:
    tr = _line()
    poses = tr.pose_at_s(np.array([[-1.0, 2.5], [7.25, 99.0]]))
    assert poses.shape == (2, 2, 3)
    assert np.allclose(poses[..., 0], [[0.0, 2.5], [7.25, 10.0]])
    assert np.allclose(poses[..., 1:], 0.0)
    assert np.allclose(tr.pose_at_t(0.55), [5.5, 0.0, 0.0])


def test_heading_interpolates_across_the_wrap() -> None:
    states = np.zeros((2, 6))
    states[1, 0] = 1.0
    states[0, 2], states[1, 2] = np.pi - 0.1, -np.pi + 0.1
    tr = Trajectory(np.array([0.0, 1.0]), states, np.zeros(2))
    th = tr.pose_at_s(0.5)[2]
    assert abs(abs(th) - np.pi) < 1e-9  # halfway is pi, not 0


def test_empty_trajectory() -> None:
    tr = Trajectory.empty()
    assert tr.is_empty and tr.length == 0.0 and tr.duration == 0.0
    with pytest.raises(ValueError, match="empty"):
        tr.pose_at_s(0.0)


def test_arrays_are_read_only() -> None:
    tr = _line()
    with pytest.raises(ValueError):
        tr.states[0, 0] = 1.0


@pytest.mark.parametrize(
    ("t", "states", "steer", "match"),
    [
        (np.zeros(2), np.zeros((2, 5)), np.zeros(2), "shape"),
        (np.zeros(3), np.zeros((2, 6)), np.zeros(2), "shape"),
        (np.array([0.0, 0.0]), np.zeros((2, 6)), np.zeros(2), "increasing"),
        (np.array([0.0, 1.0]), np.full((2, 6), np.nan), np.zeros(2), "finite"),
    ],
)
def test_bad_arrays_raise(t: np.ndarray, states: np.ndarray, steer: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Trajectory(t, states, steer)
