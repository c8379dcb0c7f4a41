"""Pluggable observation parts (highway-env style), computed for all observed cars at once.

Every part is in the ego frame of the observing car (x forward, y to the left) and has fixed,
documented bounds and units. ``EnvConfig.observations`` picks the parts and their order;
``ObservationBuilder`` concatenates them into one float32 vector per car.

| part      | size | entries (units)                                               | bounds      |
|-----------|------|---------------------------------------------------------------|-------------|
| ego       | 6    | v_x, v_y [m/s]; yaw rate r [rad/s]; cos θ, sin θ; steer [rad] | ±2 V; ±10;  |
|           |      |                                                               | ±1; ±π/2    |
| goal      | 3    | distance to the goal centre [m]; cos, sin of its bearing      | [0, D]; ±1  |
| lidar     | B    | distance along beam k [m] (beam 0 on the heading, CCW)        | [0, range]  |
| neighbors | 7 k  | per nearest other car: dx, dy [m]; cos, sin of the relative   | ±D; ±1;     |
|           |      | heading; relative velocity dv_x, dv_y [m/s]; present flag     | ±4 V; {0,1} |

V is the largest ``max_speed`` of the scenario's cars and D the diagonal of its bounds (of the
template scenario for drawn scenarios); values are clipped to the bounds. ``neighbors`` lists
the ``k`` nearest OTHER cars that are present (driving, or wrecks when
``wreck_policy="remain"``), nearest first; empty slots are all zero (present = 0). With
``normalize_observations=True`` each entry is divided by its ``scale`` (speeds by V, distances
by ``lidar_range``), and the Box bounds are scaled the same way.
"""

from __future__ import annotations

import itertools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from dsbp_env.core.world import World
from dsbp_env.envs.config import EnvConfig

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
INF = math.inf
YAW_RATE_BOUND = 10.0  # |r| bound of the observation [rad/s]


@dataclass(frozen=True)
class Entry:
    """One observation entry: name, unit, bounds and normalisation scale."""

    name: str
    unit: str
    low: float
    high: float
    scale: float = 1.0


class EgoView:
    """Per-step quantities shared by the parts (computed once per step, lazily).

    Planar quantities are complex numbers ``x + i y``: a car's heading is ``u = exp(i theta)``
    and a world vector ``w`` seen in the ego frame of car ``i`` is ``w * conj(u_i)``.
    """

    def __init__(self, world: World, indices: IntArray) -> None:
        self.world = world
        self.indices = indices  # observed cars (rows of the output)
        self.states = world.states[indices]  # (n, 6)
        self.heading = np.exp(1j * world.states[:, 2])  # (N,) u = cos + i sin, all cars
        self.ego_heading = self.heading[indices]  # (n,)
        self.to_ego = np.conj(self.ego_heading)  # (n,) rotation world -> ego frame
        self.cos = self.ego_heading.real
        self.sin = self.ego_heading.imag


@dataclass(frozen=True)
class Limits:
    """Scenario-derived scales of the bounds: the fastest car and the longest distance."""

    speed: float  # largest max_speed of the cars [m/s]
    distance: float  # longest distance inside the bounds (their diagonal) [m]

    @property
    def speed_bound(self) -> float:
        """Bound of |v_x|, |v_y| [m/s]: twice the fastest speed command."""
        return 2.0 * self.speed


class ObservationPart(ABC):
    """A block of the observation vector; ``compute`` fills its columns for all cars."""

    name: ClassVar[str]

    def __init__(self, config: EnvConfig, limits: Limits) -> None:
        self.config = config
        self.entries: tuple[Entry, ...] = tuple(self._entries(config, limits))

    @property
    def dim(self) -> int:
        """Number of entries."""
        return len(self.entries)

    @abstractmethod
    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        """The entries of this part for ``config``."""

    @abstractmethod
    def compute(self, view: EgoView, out: NDArray[np.float32]) -> None:
        """Write this part's ``(n, dim)`` values into ``out`` (a column slice)."""


class EgoPart(ObservationPart):
    """Ego motion: body velocities, yaw rate, heading (cos, sin) and the steer actuator angle."""

    name = "ego"

    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        v = limits.speed_bound
        return [
            Entry("v_x", "m/s", -v, v, limits.speed),
            Entry("v_y", "m/s", -v, v, limits.speed),
            Entry("yaw_rate", "rad/s", -YAW_RATE_BOUND, YAW_RATE_BOUND),
            Entry("cos_heading", "-", -1.0, 1.0),
            Entry("sin_heading", "-", -1.0, 1.0),
            Entry("steer", "rad", -0.5 * math.pi, 0.5 * math.pi),
        ]

    def compute(self, view: EgoView, out: NDArray[np.float32]) -> None:
        out[:, 0:3] = view.states[:, 3:6]
        out[:, 3] = view.cos
        out[:, 4] = view.sin
        out[:, 5] = view.world.steer[view.indices]


class GoalPart(ObservationPart):
    """Distance [m] to the goal centre and the cos / sin of its bearing in the ego frame."""

    name = "goal"

    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        return [
            Entry("goal_distance", "m", 0.0, limits.distance, config.lidar_range),
            Entry("goal_cos_bearing", "-", -1.0, 1.0),
            Entry("goal_sin_bearing", "-", -1.0, 1.0),
        ]

    def compute(self, view: EgoView, out: NDArray[np.float32]) -> None:
        world = view.world
        g = world.goal_complex[view.indices] - world.position_complex(view.indices)
        dist = np.abs(g)
        out[:, 0] = dist
        bearing = g * view.to_ego / np.where(dist > 0.0, dist, 1.0)
        bearing[dist == 0.0] = 1.0
        out[:, 1:3] = bearing.view(np.float64).reshape(-1, 2)


class LidarPart(ObservationPart):
    """``lidar_beams`` distances [m] in ``[0, lidar_range]`` (obstacles, bounds, other cars)."""

    name = "lidar"

    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        r = config.lidar_range
        return [Entry(f"lidar_{k}", "m", 0.0, r, r) for k in range(config.lidar_beams)]

    def compute(self, view: EgoView, out: NDArray[np.float32]) -> None:
        cfg = self.config
        scan = view.world.lidar(view.indices, cfg.lidar_beams, cfg.lidar_range, cfg.lidar_fov)
        self.last_scan = scan
        out[:] = scan

    last_scan: FloatArray | None = None


class NeighborsPart(ObservationPart):
    """The ``k_nearest`` nearest other present cars: relative pose and velocity, ego frame."""

    name = "neighbors"
    FIELDS: ClassVar[tuple[str, ...]] = ("dx", "dy", "cos_dtheta", "sin_dtheta", "dv_x", "dv_y",
                                         "present")

    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        r, d, v = config.lidar_range, limits.distance, 2.0 * limits.speed_bound
        out: list[Entry] = []
        for j in range(config.k_nearest):
            out += [
                Entry(f"car{j}_dx", "m", -d, d, r),
                Entry(f"car{j}_dy", "m", -d, d, r),
                Entry(f"car{j}_cos_dtheta", "-", -1.0, 1.0),
                Entry(f"car{j}_sin_dtheta", "-", -1.0, 1.0),
                Entry(f"car{j}_dv_x", "m/s", -v, v, limits.speed),
                Entry(f"car{j}_dv_y", "m/s", -v, v, limits.speed),
                Entry(f"car{j}_present", "-", 0.0, 1.0),
            ]
        return out

    def compute(self, view: EgoView, out: NDArray[np.float32]) -> None:
        k = self.config.k_nearest
        world = view.world
        n_obs, n_all = len(view.indices), world.n
        if k == 0:
            return
        if n_all < 2:
            out[:] = 0.0
            return
        st = world.states
        u = view.heading  # (N,)
        p = st[:, 0:2].view(np.complex128)[:, 0]  # positions x + i y (N,)
        v = st[:, 3:5].view(np.complex128)[:, 0] * u  # world-frame velocities (N,)
        idx = view.indices
        rot = view.to_ego[:, None]  # (n, 1)
        # (n, N, 3): relative position, relative heading, relative velocity, in the ego frame.
        rel = np.empty((n_obs, n_all, 3), dtype=np.complex128)
        np.multiply(p[None, :] - p[idx, None], rot, out=rel[..., 0])
        np.multiply(u[None, :], rot, out=rel[..., 1])
        np.multiply(v[None, :] - v[idx, None], rot, out=rel[..., 2])
        d = np.abs(rel[..., 0])
        visible = world.present[None, :] & self._not_self(n_all)[idx]
        d = np.where(visible, d, INF)
        m = min(k, n_all - 1)
        order = np.argsort(d, axis=1, kind="stable")[:, :m]  # (n, m) nearest first
        rows = np.arange(n_obs)[:, None]
        present = np.isfinite(d[rows, order])
        block = np.zeros((n_obs, k, 7))
        block[:, :m, :6] = rel[rows, order].view(np.float64)
        block[:, :m, 6] = 1.0
        block[:, :m] *= present[..., None]
        out[:] = block.reshape(n_obs, 7 * k)

    _mask: NDArray[np.bool_] | None = None

    def _not_self(self, n: int) -> NDArray[np.bool_]:
        if self._mask is None or self._mask.shape[0] != n:
            self._mask = ~np.eye(n, dtype=bool)
        return self._mask


OBSERVATION_PARTS: dict[str, type[ObservationPart]] = {
    cls.name: cls for cls in (EgoPart, GoalPart, LidarPart, NeighborsPart)
}


class ObservationBuilder:
    """Concatenates the configured parts into one float32 ``Box`` observation per car.

    Values are clipped to the Box bounds (which only matters for round-off and for extreme
    states beyond the documented physical range).

    Args:
        config: the environment configuration (parts, lidar, k_nearest, normalisation).
        limits: the scenario's speed and distance scales.
    """

    def __init__(self, config: EnvConfig, limits: Limits) -> None:
        self.config = config
        self.parts: tuple[ObservationPart, ...] = tuple(
            OBSERVATION_PARTS[name](config, limits) for name in config.observations
        )
        self.entries: tuple[Entry, ...] = tuple(e for p in self.parts for e in p.entries)
        self.dim = len(self.entries)
        offsets = np.cumsum([0] + [p.dim for p in self.parts])
        self._slices = [slice(int(a), int(b)) for a, b in itertools.pairwise(offsets)]
        scale = np.array([e.scale for e in self.entries], dtype=np.float64)
        self._inv_scale: NDArray[np.float32] | None = (
            (1.0 / scale).astype(np.float32) if config.normalize_observations else None
        )
        div = scale if config.normalize_observations else np.ones(self.dim)
        self.low = (np.array([e.low for e in self.entries]) / div).astype(np.float32)
        self.high = (np.array([e.high for e in self.entries]) / div).astype(np.float32)

    def space(self) -> spaces.Box:
        """A new ``Box`` of this layout (the env builds one per agent)."""
        return spaces.Box(self.low, self.high, shape=(self.dim,), dtype=np.float32)

    @property
    def lidar(self) -> LidarPart | None:
        """The lidar part, if configured."""
        for p in self.parts:
            if isinstance(p, LidarPart):
                return p
        return None

    def compute(self, world: World, indices: IntArray) -> NDArray[np.float32]:
        """Observations ``(len(indices), dim)`` float32 of cars ``indices`` (a fresh array)."""
        view = EgoView(world, indices)
        out = np.empty((len(indices), self.dim), dtype=np.float32)
        for part, sl in zip(self.parts, self._slices, strict=True):
            part.compute(view, out[:, sl])
        if self._inv_scale is not None:
            out *= self._inv_scale
        np.minimum(np.maximum(out, self.low, out=out), self.high, out=out)
        return out

    def table(self) -> str:
        """The observation layout as a Markdown table (index, entry, unit, low, high)."""
        rows = ["| index | entry | unit | low | high |", "| --- | --- | --- | --- | --- |"]
        for i, e in enumerate(self.entries):
            rows.append(f"| {i} | {e.name} | {e.unit} | {self.low[i]:g} | {self.high[i]:g} |")
        return "\n".join(rows)
