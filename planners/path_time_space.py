"""The path-time space of velocity tuning and its problem (the VT side of the OMPL-like split).

``PathTimeSpace(path, moving_obstacles, *, length, width, margin, dt, ds, vehicle, xobs)`` is a
car's fixed geometric path, its footprint ``length`` x ``width`` [m], the higher-priority cars
(``TimedTrajectory``) and the validity of (t, s): the X_obs grid of :mod:`planners.xobs` (rows
``dt`` [s], columns ``ds`` [m], every footprint grown by ``margin`` [m]), computed once, or
given as ``xobs``. ``TimingProblem(start_speed)`` is what VT solves in it: from (0, 0) at
``start_speed`` [m/s] (None: the path's start speed) to the line s = L.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from dsbp_env.vehicle.params import DEFAULT_PARAMS
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory
from planners.xobs import XObsGrid, compute_xobs


@dataclass(frozen=True, eq=False)
class PathTimeSpace:
    """A fixed path, its car's footprint and the moving obstacles' region X_obs in (t, s)."""

    path: Trajectory
    moving_obstacles: Sequence[TimedTrajectory] = ()
    length: float = DEFAULT_PARAMS.length  # footprint length [m]
    width: float = DEFAULT_PARAMS.width  # footprint width [m]
    margin: float = 0.25  # inflation of every footprint in X_obs [m]
    dt: float = 0.05  # X_obs row height [s]
    ds: float = 0.2  # X_obs column width [m]
    vehicle: int = -1  # index of the car (for its timing and reports)
    xobs: XObsGrid | None = field(default=None, repr=False)  # computed when None

    def __post_init__(self) -> None:
        if not isinstance(self.path, Trajectory):
            raise TypeError(f"VT path must be a Trajectory, got {type(self.path).__name__}")
        if self.path.is_empty:
            raise ValueError("VT path is empty (the path planner failed); nothing to time")
        object.__setattr__(self, "moving_obstacles", tuple(self.moving_obstacles))
        if self.xobs is None:
            object.__setattr__(
                self,
                "xobs",
                compute_xobs(
                    self.path,
                    self.moving_obstacles,
                    length=self.length,
                    width=self.width,
                    margin=self.margin,
                    dt=self.dt,
                    ds=self.ds,
                ),
            )
        elif not isinstance(self.xobs, XObsGrid):
            raise TypeError(f"xobs must be an XObsGrid, got {type(self.xobs).__name__}")


@dataclass(frozen=True)
class TimingProblem:
    """Start speed [m/s] (>= 0; None: the path's first ``v_x``) of a timing along the path."""

    start_speed: float | None = None

    def __post_init__(self) -> None:
        v = self.start_speed
        if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
            raise ValueError(f"VT start speed must be finite and >= 0, got {v!r}")
