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

Optional parts (never in the default observation; add them to ``EnvConfig.observations``):

| part           | size | entries per nearest other car (order of ``neighbors``)  | bounds       |
|----------------|------|---------------------------------------------------------|--------------|
| neighbor_ttca  | 2 k  | time to the closest approach at constant velocities [s];| [0, 10];     |
|                |      | distance at that time [m] (empty slot: 10 s, D)         | [0, D]       |
| neighbor_goals | 3 k  | cos, sin of the bearing from the car to ITS goal, ego   | ±1;          |
|                |      | frame; its distance to its goal [m] (empty slot: 0)     | [0, D]       |

V is the largest ``max_speed`` of the scenario's cars and D the diagonal of its bounds (of the
template scenario for drawn scenarios); values are clipped to the bounds. ``neighbors`` lists
the ``k`` nearest OTHER cars that are present (driving, wrecks when
``wreck_policy="remain"``, parked cars, at rest, when ``goal_policy="park"``), nearest
first; empty slots are all zero (present = 0). With
``normalize_observations=True`` each entry is divided by its ``scale`` (speeds by V, distances
by ``lidar_range``), and the Box bounds are scaled the same way.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from dsbp_env._util.types import FloatArray, IntArray
from dsbp_env.core.batch import BatchWorld
from dsbp_env.core.observe import PART_EGO, PART_GOAL, PART_LIDAR, PART_NEIGHBORS, observe_worlds
from dsbp_env.core.observe_extra import neighbor_extras
from dsbp_env.core.world import World
from dsbp_env.envs.config import EnvConfig
from dsbp_env.geometry.lidar import beam_angles

INF = math.inf
YAW_RATE_BOUND = 10.0  # |r| bound of the observation [rad/s]
TTCA_HORIZON = 10.0  # bound of the time to the closest approach [s]


@dataclass(frozen=True)
class Entry:
    """One observation entry: name, unit, bounds and normalisation scale."""

    name: str
    unit: str
    low: float
    high: float
    scale: float = 1.0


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
    """A block of the observation vector: its entries (names, units, bounds, scales)."""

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


class GoalPart(ObservationPart):
    """Distance [m] to the goal centre and the cos / sin of its bearing in the ego frame."""

    name = "goal"

    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        return [
            Entry("goal_distance", "m", 0.0, limits.distance, config.lidar_range),
            Entry("goal_cos_bearing", "-", -1.0, 1.0),
            Entry("goal_sin_bearing", "-", -1.0, 1.0),
        ]


class LidarPart(ObservationPart):
    """``lidar_beams`` distances [m] in ``[0, lidar_range]`` (obstacles, bounds, other cars)."""

    name = "lidar"

    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        r = config.lidar_range
        return [Entry(f"lidar_{k}", "m", 0.0, r, r) for k in range(config.lidar_beams)]


class NeighborsPart(ObservationPart):
    """The ``k_nearest`` nearest other present cars: relative pose and velocity, ego frame."""

    name = "neighbors"
    FIELDS: ClassVar[tuple[str, ...]] = (
        "dx",
        "dy",
        "cos_dtheta",
        "sin_dtheta",
        "dv_x",
        "dv_y",
        "present",
    )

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


class NeighborTTCAPart(ObservationPart):
    """Per nearest other car: time [s] to the closest approach and the distance [m] then."""

    name = "neighbor_ttca"

    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        out: list[Entry] = []
        for j in range(config.k_nearest):
            out += [
                Entry(f"car{j}_ttca", "s", 0.0, TTCA_HORIZON, TTCA_HORIZON),
                Entry(f"car{j}_dcpa", "m", 0.0, limits.distance, config.lidar_range),
            ]
        return out


class NeighborGoalsPart(ObservationPart):
    """Per nearest other car: cos, sin (ego frame) of its bearing to its goal; its distance."""

    name = "neighbor_goals"

    def _entries(self, config: EnvConfig, limits: Limits) -> list[Entry]:
        out: list[Entry] = []
        for j in range(config.k_nearest):
            out += [
                Entry(f"car{j}_goal_cos", "-", -1.0, 1.0),
                Entry(f"car{j}_goal_sin", "-", -1.0, 1.0),
                Entry(f"car{j}_goal_distance", "m", 0.0, limits.distance, config.lidar_range),
            ]
        return out


OBSERVATION_PARTS: dict[str, type[ObservationPart]] = {
    cls.name: cls
    for cls in (EgoPart, GoalPart, LidarPart, NeighborsPart, NeighborTTCAPart, NeighborGoalsPart)
}
EXTRA_PARTS: tuple[str, ...] = ("neighbor_ttca", "neighbor_goals")  # not in the core kernel


class ObservationBuilder:
    """Concatenates the configured parts into one float32 ``Box`` observation per car.

    The values are computed by the compiled kernel ``dsbp_env.core.observe.observe_worlds``
    for any number of worlds at once. Values are clipped to the Box bounds (which only
    matters for round-off and for extreme states beyond the documented physical range).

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
        scale = np.array([e.scale for e in self.entries], dtype=np.float64)
        self._normalize = config.normalize_observations
        self._inv_scale = (1.0 / scale).astype(np.float32)
        div = scale if config.normalize_observations else np.ones(self.dim)
        self.low = (np.array([e.low for e in self.entries]) / div).astype(np.float32)
        self.high = (np.array([e.high for e in self.entries]) / div).astype(np.float32)
        core = [p.name not in EXTRA_PARTS for p in self.parts for _ in p.entries]
        self._core_cols = np.flatnonzero(core)  # columns the core kernel computes
        self._extra = len(self._core_cols) < self.dim
        self._codes = np.array(
            [_PART_CODES[p.name] for p in self.parts if p.name not in EXTRA_PARTS], dtype=np.int64
        )
        self._limits = limits
        offsets = beam_angles(config.lidar_beams, config.lidar_fov)
        self._cos_k, self._sin_k = np.cos(offsets), np.sin(offsets)
        self.has_lidar = "lidar" in config.observations
        self.last_scan: FloatArray | None = None  # (B, N, beams) raw lidar of the last call

    def space(self) -> spaces.Box:
        """A new ``Box`` of this layout (the env builds one per agent)."""
        return spaces.Box(self.low, self.high, shape=(self.dim,), dtype=np.float32)

    def compute_batch(
        self, core: BatchWorld, observe: NDArray[np.bool_], out: NDArray[np.float32] | None = None
    ) -> NDArray[np.float32]:
        """Observations ``(B, N, dim)`` float32 of the ``observe (B, N)`` cars of ``core``
        (rows of other cars are zero, or left as they are in ``out``)."""
        cfg = self.config
        if out is None:
            out = np.zeros((core.n_worlds, core.n, self.dim), dtype=np.float32)
        if self.last_scan is None or self.last_scan.shape[:2] != (core.n_worlds, core.n):
            self.last_scan = np.zeros((core.n_worlds, core.n, cfg.lidar_beams))
        observe = np.ascontiguousarray(observe, dtype=np.bool_)
        if self._extra:
            return self._compute_with_extras(core, observe, out)
        observe_worlds(
            self._codes,
            cfg.lidar_range,
            self._cos_k,
            self._sin_k,
            cfg.k_nearest,
            self._inv_scale,
            self._normalize,
            self.low,
            self.high,
            observe,
            core.present(),
            core.car,
            core.states,
            core.steer,
            core.seg,
            core.ns,
            out,
            self.last_scan,
        )
        return out

    def _compute_with_extras(
        self, core: BatchWorld, observe: NDArray[np.bool_], out: NDArray[np.float32]
    ) -> NDArray[np.float32]:
        """The core parts by the core kernel into their columns, the optional neighbour parts
        (``dsbp_env.core.observe_extra``) into theirs, each normalized and clipped."""
        cfg, cols = self.config, self._core_cols
        b, n = observe.shape
        if cols.size:
            tmp = np.zeros((b, n, cols.size), dtype=np.float32)
            observe_worlds(
                self._codes,
                cfg.lidar_range,
                self._cos_k,
                self._sin_k,
                cfg.k_nearest,
                np.ascontiguousarray(self._inv_scale[cols]),
                self._normalize,
                np.ascontiguousarray(self.low[cols]),
                np.ascontiguousarray(self.high[cols]),
                observe,
                core.present(),
                core.car,
                core.states,
                core.steer,
                core.seg,
                core.ns,
                tmp,
                self.last_scan,
            )
        k = cfg.k_nearest
        ttca, goals = np.zeros((b, n, 2 * k)), np.zeros((b, n, 3 * k))
        neighbor_extras(
            k,
            TTCA_HORIZON,
            self._limits.distance,
            observe,
            core.present(),
            core.car,
            core.states,
            ttca,
            goals,
        )
        o = 0
        rows = np.nonzero(observe)
        for part in self.parts:
            width = part.dim
            if part.name in EXTRA_PARTS:
                raw = (ttca if part.name == "neighbor_ttca" else goals).astype(np.float32)
                block = raw[rows]
                if self._normalize:
                    block = block * self._inv_scale[o : o + width]
                out[rows[0], rows[1], o : o + width] = np.clip(
                    block, self.low[o : o + width], self.high[o : o + width]
                )
            o += width
        if cols.size:
            sub = out[rows]  # (M, D): the observed rows
            sub[:, cols] = tmp[rows]
            out[rows] = sub
        return out

    def compute(self, world: World, indices: IntArray) -> NDArray[np.float32]:
        """Observations ``(len(indices), dim)`` float32 of cars ``indices`` (a fresh array)."""
        observe = np.zeros((1, world.n), dtype=bool)
        observe[0, indices] = True
        return self.compute_batch(world._core, observe)[0, indices]

    def table(self) -> str:
        """The observation layout as a Markdown table (index, entry, unit, low, high)."""
        rows = ["| index | entry | unit | low | high |", "| --- | --- | --- | --- | --- |"]
        for i, e in enumerate(self.entries):
            rows.append(f"| {i} | {e.name} | {e.unit} | {self.low[i]:g} | {self.high[i]:g} |")
        return "\n".join(rows)


_PART_CODES = {"ego": PART_EGO, "goal": PART_GOAL, "lidar": PART_LIDAR, "neighbors": PART_NEIGHBORS}
