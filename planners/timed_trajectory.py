"""``TimedTrajectory``: a geometric path plus a timing ``s(t)``, i.e. the paper's φ = τ ∘ σ.

The path is a :class:`planners.trajectory.Trajectory` used only through its arc length
(``pose_at_s``). The timing is given by knots ``(t_k, s_k, v_k)`` with constant acceleration
between knots, so ``s(t)`` [m] is piecewise quadratic and ``v(t)`` [m/s] is piecewise linear and
continuous. Time starts at 0 (every car starts at its start pose at t = 0) and ends at ``t_end``,
when the car reaches the end of its path.

Presence follows the goal policy. ``parks=False`` (goal policy ``"leave"``, the env's default):
a car that reaches its goal is removed from the world, so for ``t > t_end`` it is *not present*
(:meth:`TimedTrajectory.is_present` is False); ``pose_at`` and ``speed_at`` then return the last
pose and speed (clipped time), which callers must mask with ``is_present``. ``parks=True``
(``"park"``): the car stays at its last pose, at rest, from ``t_end`` on, and is present for
every ``t >= 0``. For ``0 <= t <= t_end`` the car is present, including while it waits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.vehicle.params import DEFAULT_PARAMS
from planners.trajectory import Trajectory

_TOL = 1e-6


@dataclass(frozen=True)
class TimedTrajectory:
    """A car's path with timing knots; ``pose_at(t)`` and ``speed_at(t)`` are vectorized."""

    path: Trajectory  # geometric path (arc-length parametrized through pose_at_s)
    t_knots: NDArray[np.float64]  # (K,) knot times [s], t_knots[0] = 0, strictly increasing
    s_knots: NDArray[np.float64]  # (K,) arc length at the knots [m], non-decreasing
    v_knots: NDArray[np.float64]  # (K,) speed at the knots [m/s], >= 0
    length: float = DEFAULT_PARAMS.length  # footprint length [m]
    width: float = DEFAULT_PARAMS.width  # footprint width [m]
    vehicle: int = -1  # index of the car in its scenario (-1 if none)
    parks: bool = False  # True: stays at its last pose from t_end on (goal policy "park")

    def __post_init__(self) -> None:
        if self.path.is_empty:
            raise ValueError("TimedTrajectory needs a non-empty path")
        t = np.asarray(self.t_knots, dtype=np.float64).reshape(-1)
        s = np.asarray(self.s_knots, dtype=np.float64).reshape(-1)
        v = np.asarray(self.v_knots, dtype=np.float64).reshape(-1)
        if not (t.shape == s.shape == v.shape) or t.size < 1:
            raise ValueError(
                f"TimedTrajectory knots must be 1-D of equal length >= 1, got t {t.shape}, "
                f"s {s.shape}, v {v.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(s)) and np.all(np.isfinite(v))):
            raise ValueError("TimedTrajectory knots must be finite")
        if abs(t[0]) > _TOL:
            raise ValueError(f"TimedTrajectory.t_knots must start at 0, got {t[0]}")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError("TimedTrajectory.t_knots must be strictly increasing")
        if np.any(np.diff(s) < -_TOL) or np.any(v < -_TOL):
            raise ValueError("TimedTrajectory timing must be monotone: s non-decreasing, v >= 0")
        if s[0] < -_TOL or s[-1] > self.path.length + 1e-3:
            raise ValueError(
                f"TimedTrajectory.s_knots must lie in [0, path length {self.path.length:.3f}], "
                f"got [{s[0]:.3f}, {s[-1]:.3f}]"
            )
        if t.size > 1:
            implied = s[:-1] + 0.5 * (v[:-1] + v[1:]) * np.diff(t)
            if np.max(np.abs(implied - s[1:])) > 1e-3:
                raise ValueError(
                    "TimedTrajectory knots are inconsistent: s_{k+1} must equal "
                    "s_k + (v_k + v_{k+1}) / 2 * (t_{k+1} - t_k) (constant acceleration)"
                )
        if not (self.length > 0.0 and self.width > 0.0):
            raise ValueError(
                f"TimedTrajectory footprint must be positive, got {self.length} x {self.width}"
            )
        for name, arr in (("t_knots", t), ("s_knots", s), ("v_knots", np.maximum(v, 0.0))):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def constant_speed(
        cls,
        path: Trajectory,
        speed: float | None = None,
        *,
        length: float = DEFAULT_PARAMS.length,
        width: float = DEFAULT_PARAMS.width,
        vehicle: int = -1,
        parks: bool = False,
    ) -> TimedTrajectory:
        """The whole path at one constant speed [m/s] (default: ``path.length / duration``)."""
        if path.is_empty:
            raise ValueError("TimedTrajectory.constant_speed needs a non-empty path")
        if speed is None:
            speed = path.length / path.duration if path.duration > 0.0 else 0.0
        if not np.isfinite(speed) or speed <= 0.0:
            raise ValueError(f"constant speed must be finite and > 0, got {speed}")
        big_l = path.length
        t_end = big_l / speed if big_l > 0.0 else 1e-6
        return cls(
            path,
            np.array([0.0, t_end]),
            np.array([0.0, big_l]),
            np.array([speed, speed]),
            length=length,
            width=width,
            vehicle=vehicle,
            parks=parks,
        )

    # ------------------------------------------------------------------ queries
    @property
    def t_end(self) -> float:
        """Time at which the car reaches the end of its path and leaves the world [s]."""
        return float(self.t_knots[-1])

    @property
    def path_length(self) -> float:
        """Length of the geometric path [m]."""
        return self.path.length

    def _segment(self, t: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        tc = np.clip(t, 0.0, self.t_end)
        if self.t_knots.size == 1:
            return np.zeros(tc.shape, dtype=np.int64), np.zeros(tc.shape)
        k = np.clip(np.searchsorted(self.t_knots, tc, side="right") - 1, 0, self.t_knots.size - 2)
        return k, tc - self.t_knots[k]

    def s_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Arc length s(t) [m] (same shape as ``t``; time clipped to [0, t_end])."""
        t_arr = np.asarray(t, dtype=np.float64)
        if self.t_knots.size == 1:
            return np.full(t_arr.shape, self.s_knots[0])
        k, tau = self._segment(t_arr)
        dt = self.t_knots[k + 1] - self.t_knots[k]
        acc = (self.v_knots[k + 1] - self.v_knots[k]) / dt
        s = self.s_knots[k] + self.v_knots[k] * tau + 0.5 * acc * tau * tau
        return np.clip(s, 0.0, self.path.length)

    def speed_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Speed v(t) = ds/dt [m/s] along the path (time clipped to [0, t_end])."""
        t_arr = np.asarray(t, dtype=np.float64)
        if self.t_knots.size == 1:
            return np.full(t_arr.shape, self.v_knots[0])
        k, tau = self._segment(t_arr)
        dt = self.t_knots[k + 1] - self.t_knots[k]
        return self.v_knots[k] + (self.v_knots[k + 1] - self.v_knots[k]) * tau / dt

    def pose_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Poses (…, 3) (x, y, theta) at times ``t`` [s]; mask with :meth:`is_present`."""
        return self.path.pose_at_s(self.s_at(t))

    def is_present(self, t: ArrayLike) -> NDArray[np.bool_]:
        """True while the car is in the world: ``0 <= t <= t_end``, or ``t >= 0`` if it parks."""
        t_arr = np.asarray(t, dtype=np.float64)
        return (t_arr >= 0.0) & ((t_arr <= self.t_end + 1e-9) | self.parks)

    def sample(self, dt: float) -> NDArray[np.float64]:
        """Rows ``[t, x, y, theta, v]`` (M, 5) every ``dt`` [s] from 0; the last row is at t_end."""
        if not np.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"sample(dt): dt must be finite and > 0, got {dt}")
        n = int(np.floor(self.t_end / dt + 1e-9))
        t = np.arange(n + 1) * dt
        if self.t_end - t[-1] > 1e-3 * dt:
            t = np.append(t, self.t_end)
        else:  # the last sample falls (almost) on t_end: end exactly there
            t[-1] = self.t_end
        pose = self.pose_at(t)
        return np.column_stack([t, pose, self.speed_at(t)])
