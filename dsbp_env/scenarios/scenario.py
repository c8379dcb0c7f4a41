"""The ``Scenario`` type shared by the environment and the planners.

Units: metres, radians, m/s. Polygons are sequences of ``(x, y)`` vertices (not closed: the
last vertex is not repeated). ``priority``: a lower value is planned first (0 = highest);
ties are broken by vehicle index.

``Scenario`` is plain data: parsing, validation and writing live in
:mod:`dsbp_env.scenarios.io`, which imports this module. ``Scenario.to_dict`` and
``Scenario.save`` are kept as thin delegates of ``io``'s functions, which ``io`` hands to this
module through :func:`register_writers` when it is imported (the ``dsbp_env.scenarios``
package imports it, so it always is before a ``Scenario`` exists).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

Point = tuple[float, float]
Polygon = tuple[Point, ...]

# the writers of dsbp_env.scenarios.io ("to_dict", "save"), set by register_writers
_WRITERS: dict[str, Callable[..., Any]] = {}


def register_writers(
    *,
    to_dict: Callable[[Scenario], dict[str, Any]],
    save: Callable[[Scenario, str | os.PathLike[str]], Path],
) -> None:
    """Give ``Scenario.to_dict`` / ``Scenario.save`` the functions they delegate to."""
    _WRITERS.update(to_dict=to_dict, save=save)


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
        """JSON-ready dict: ``dsbp_env.scenario_to_dict(self)`` (``scenario_from_dict`` inverts
        it)."""
        return _WRITERS["to_dict"](self)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Validate and write this scenario as JSON (atomically); returns the path:
        ``dsbp_env.save_scenario(self, path)``."""
        return Path(_WRITERS["save"](self, path))

    def priority_order(self) -> list[int]:
        """Vehicle indices, highest priority first (stable on ties)."""
        return sorted(range(self.n_vehicles), key=lambda i: (self.vehicles[i].priority, i))
