"""A timed, dynamically consistent single-vehicle trajectory (states and steering inputs).

``Trajectory(t, states, steer)`` samples a motion at times ``t`` (M,) [s]: ``states[i]`` is the
full bicycle state ``(X, Y, theta, v_x, v_y, r)`` at ``t[i]`` and ``steer[i]`` [rad] is the
steering angle held constant over ``[t[i], t[i+1])`` (zero-order hold). The last input has no
interval of its own; planners repeat the previous one there. Re-integrating ``steer[:-1]`` from
``states[0]`` with the planner's integrator and time step reproduces ``states``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

STATE_DIM = 6


@dataclass(frozen=True)
class Trajectory:
    """Timed states ``(M, 6)`` and zero-order-hold steering inputs ``(M,)`` at times ``(M,)``."""

    t: NDArray[np.float64]  # sample times [s], strictly increasing
    states: NDArray[np.float64]  # (M, 6) (X [m], Y [m], theta [rad], v_x, v_y [m/s], r [rad/s])
    steer: NDArray[np.float64]  # (M,) steering angle held over [t[i], t[i+1]) [rad]

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64).reshape(-1)
        states = np.asarray(self.states, dtype=np.float64)
        steer = np.asarray(self.steer, dtype=np.float64).reshape(-1)
        if states.size == 0:
            states = states.reshape(0, STATE_DIM)
        if states.ndim != 2 or states.shape[1] != STATE_DIM:
            raise ValueError(
                f"Trajectory.states must have shape (M, {STATE_DIM}), got {states.shape}"
            )
        m = states.shape[0]
        if t.shape != (m,) or steer.shape != (m,):
            raise ValueError(
                f"Trajectory.t and .steer must have shape ({m},) like states, got t {t.shape}, "
                f"steer {steer.shape}"
            )
        if not (
            np.all(np.isfinite(t)) and np.all(np.isfinite(states)) and np.all(np.isfinite(steer))
        ):
            raise ValueError("Trajectory arrays must be finite (found NaN or inf)")
        if m > 1 and np.any(np.diff(t) <= 0.0):
            raise ValueError("Trajectory.t must be strictly increasing")
        for name, arr in (("t", t), ("states", states), ("steer", steer)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        seg = np.hypot(np.diff(states[:, 0]), np.diff(states[:, 1]))
        arc = np.concatenate([[0.0], np.cumsum(seg)]) if m else np.zeros(0)
        arc.setflags(write=False)
        object.__setattr__(self, "_arc", arc)

    @classmethod
    def empty(cls) -> Trajectory:
        """The trajectory with no samples (what a failed plan returns)."""
        return cls(np.zeros(0), np.zeros((0, STATE_DIM)), np.zeros(0))

    @property
    def is_empty(self) -> bool:
        """True when there are no samples."""
        return self.states.shape[0] == 0

    def __len__(self) -> int:
        return int(self.states.shape[0])

    @property
    def positions(self) -> NDArray[np.float64]:
        """(M, 2) positions of the centre of gravity [m]."""
        return self.states[:, :2]

    @property
    def poses(self) -> NDArray[np.float64]:
        """(M, 3) poses (x, y, theta)."""
        return self.states[:, :3]

    @property
    def arc_length(self) -> NDArray[np.float64]:
        """(M,) cumulative polyline length along the positions [m], starting at 0."""
        return self._arc  # type: ignore[attr-defined]

    @property
    def length(self) -> float:
        """Total path length [m] (0 for an empty or single-sample trajectory)."""
        arc = self.arc_length
        return float(arc[-1]) if arc.size else 0.0

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s] (0 if empty)."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def pose_at_s(self, s: ArrayLike) -> NDArray[np.float64]:
        """Poses (…, 3) at arc lengths ``s`` [m] (clipped to [0, length]), linear interpolation.

        The heading is interpolated on the unwrapped angle and wrapped back to (-pi, pi].
        """
        if self.is_empty:
            raise ValueError("pose_at_s on an empty Trajectory (the plan failed)")
        s_arr = np.asarray(s, dtype=np.float64)
        return self._interp(self.arc_length, s_arr)

    def pose_at_t(self, t: ArrayLike) -> NDArray[np.float64]:
        """Poses (…, 3) at times ``t`` [s] (clipped to [t[0], t[-1]]), linear interpolation."""
        if self.is_empty:
            raise ValueError("pose_at_t on an empty Trajectory (the plan failed)")
        return self._interp(self.t, np.asarray(t, dtype=np.float64))

    def _interp(self, grid: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
        flat = q.reshape(-1)
        if len(self) == 1:
            out = np.broadcast_to(self.poses[0], (flat.size, 3)).copy()
            return out.reshape((*q.shape, 3))
        # Repeated grid values (a zero-length segment) are handled by searchsorted's side.
        qc = np.clip(flat, grid[0], grid[-1])
        i = np.clip(np.searchsorted(grid, qc, side="right") - 1, 0, len(grid) - 2)
        span = grid[i + 1] - grid[i]
        w = np.where(span > 0.0, (qc - grid[i]) / np.where(span > 0.0, span, 1.0), 0.0)
        theta = np.unwrap(self.states[:, 2])
        out = np.empty((flat.size, 3))
        out[:, 0] = self.states[i, 0] + w * (self.states[i + 1, 0] - self.states[i, 0])
        out[:, 1] = self.states[i, 1] + w * (self.states[i + 1, 1] - self.states[i, 1])
        th = theta[i] + w * (theta[i + 1] - theta[i])
        out[:, 2] = np.arctan2(np.sin(th), np.cos(th))
        return out.reshape((*q.shape, 3))
