"""The ``Scenario`` type shared by the environment and the planners.

Units: metres, radians, m/s. Polygons are sequences of ``(x, y)`` vertices (not closed: the
last vertex is not repeated). ``priority``: a lower value is planned first (0 = highest);
ties are broken by vehicle index.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

Point = tuple[float, float]
Polygon = tuple[Point, ...]


@dataclass(frozen=True)
class VehicleSpec:
    """One car's task: start pose, goal disc, nominal speed and priority."""

    start: tuple[float, float, float]  # x [m], y [m], heading [rad]
    goal: Point  # goal centre x, y [m]
    goal_radius: float = 5.0  # goal disc radius [m]
    speed: float = 10.0  # nominal speed [m/s]
    priority: int = 0  # lower = planned first (0 = highest)
    params: VehicleParams = field(default=DEFAULT_PARAMS)  # physical parameters


@dataclass(frozen=True)
class Scenario:
    """A planning/driving problem: rectangular bounds, static polygons and several cars."""

    name: str
    bounds: tuple[float, float, float, float]  # x_min, y_min, x_max, y_max [m]
    obstacles: tuple[Polygon, ...]
    vehicles: tuple[VehicleSpec, ...]
    description: str = ""

    @property
    def n_vehicles(self) -> int:
        """Number of cars."""
        return len(self.vehicles)

    def obstacle_arrays(self) -> list[NDArray[np.float64]]:
        """Obstacles as a list of ``(M_i, 2)`` float arrays."""
        return [np.asarray(p, dtype=np.float64) for p in self.obstacles]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the inverse of ``dsbp_env.scenario_from_dict``)."""
        from dsbp_env.scenarios.io import scenario_to_dict

        return scenario_to_dict(self)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Validate and write this scenario as JSON (atomically); returns the path."""
        from dsbp_env.scenarios.io import save_scenario

        return Path(save_scenario(self, path))

    def priority_order(self) -> list[int]:
        """Vehicle indices, highest priority first (stable on ties)."""
        return sorted(range(self.n_vehicles), key=lambda i: (self.vehicles[i].priority, i))
