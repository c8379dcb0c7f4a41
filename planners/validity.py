"""Fast, conservative collision checking for planning: a distance field and a disc cover.

The field (``planners.distance_field``): square cells of side ``resolution`` (default 0.1 m);
``clearance(p)`` is a lower bound of the distance from ``p`` to the obstacles and the outside of
the bounds, ``D(cell(p)) - raster_error`` with ``raster_error = h sqrt(2)`` (0.141 m at the
default resolution). Queries use the lazily tiled field (built on first use, per tile, so that
set-up does not grow with the map), whose values are clipped at ``cap`` (at least 4 m, and
2.5 m more than the footprint threshold): a point farther than ``cap`` from everything reads
as ``cap``. The whole field is built only for the connectivity proof (``goal_reachable``).

Footprint. The ``length x width`` rectangle is split along its long axis into ``n_discs``
(default 5) equal sub-rectangles; each is covered by the disc through its corners, radius
``sqrt((length / (2 n))^2 + (width / 2)^2)`` (1.006 m for the default 4.5 m x 1.8 m car). A
pose is valid when every disc centre has ``clearance >= radius + margin (+ extra)``; then the
exact rectangle is at least ``margin`` (default 0.3 m) away from every obstacle and inside the
bounds shrunk by ``margin``. ``extra`` is a per-pose inflation the planner adds for the motion
between checked poses (see ``planners.steer``).

Margin. ``dsbp scenarios validate`` (and the env) accept a start whose footprint merely does not
touch an obstacle or leave the bounds (margin 0). The planners ask for ``margin`` (0.3 m) more,
so that their conservative checks have room; a start that the validator accepts but that lies
within the margin is reported as ``INVALID_START`` with that reason (lower ``margin`` to plan
from it).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import label

from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams
from planners.distance_field import (
    MAX_FIELD_CELLS,
    SECONDS_PER_CELL,
    DistanceField,
    TiledDistanceField,
    build_distance_field,
    raster_shape,
    tiled_field,
    whole_field,
    whole_field_is_cached,
)
from planners.problem import PlanningProblem, as_polygons, check_bounds

__all__ = [
    "DistanceField",
    "DistanceFieldChecker",
    "TiledDistanceField",
    "build_distance_field",
    "cached_distance_field",
    "disc_cover",
]


def cached_distance_field(world: object, resolution: float = 0.1) -> DistanceField:
    """The whole distance field of a world (see :class:`DistanceFieldChecker`), cached."""
    bounds, obstacles, _ = _world_of(world)
    return whole_field(bounds, obstacles, resolution)


def _world_of(
    world: object,
) -> tuple[tuple[float, float, float, float], tuple[NDArray[np.float64], ...], VehicleParams]:
    """(bounds, obstacles, params) of a space-like object, a Scenario or a hinted problem."""
    if isinstance(world, Scenario):
        params = world.vehicles[0].params if world.n_vehicles else DEFAULT_PARAMS
        return check_bounds(world.bounds), as_polygons(world.obstacle_arrays()), params
    if isinstance(world, PlanningProblem):
        if world.world_hint is None:
            raise TypeError(
                "DistanceFieldChecker: this PlanningProblem holds no world; pass "
                "a PlanningSpace or a Scenario"
            )
        return world.world_hint
    if hasattr(world, "bounds") and hasattr(world, "obstacles"):
        return (
            check_bounds(world.bounds),
            as_polygons(world.obstacles),  # type: ignore
            getattr(world, "params", DEFAULT_PARAMS),
        )
    raise TypeError(
        "DistanceFieldChecker needs a PlanningSpace, a Scenario or a "
        f"PlanningProblem, got {type(world).__name__}"
    )


def disc_cover(length: float, width: float, n_discs: int) -> tuple[NDArray[np.float64], float]:
    """Offsets along the long axis (n,) [m] and the common radius [m] of the covering discs."""
    seg = length / n_discs
    offsets = -length / 2 + seg * (np.arange(n_discs) + 0.5)
    return offsets, math.hypot(seg / 2, width / 2)


class DistanceFieldChecker:
    """Conservative footprint validity from a cached distance field (OMPL's validity checker).

    ``world``: anything with ``bounds`` and ``obstacles`` (a ``PlanningSpace``), a ``Scenario``,
    or a ``PlanningProblem`` built with a world (its ``world_hint``); ``params``: the car
    (default: the world's, or the scenario's first car); ``margin`` [m]: guaranteed clearance of
    the exact rectangle; ``resolution`` [m]: raster cell side; ``n_discs``: footprint discs.
    """

    def __init__(
        self,
        world: object,
        params: VehicleParams | None = None,
        margin: float = 0.3,
        resolution: float = 0.1,
        n_discs: int = 5,
    ) -> None:
        bounds, obstacles, own = _world_of(world)
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"margin must be finite and >= 0 m, got {margin!r}")
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f"resolution must be finite and > 0 m, got {resolution!r}")
        if isinstance(n_discs, bool) or not isinstance(n_discs, int) or n_discs < 1:
            raise ValueError(f"n_discs must be an int >= 1, got {n_discs!r}")
        self.bounds, self.obstacles = bounds, obstacles
        self.params = params if params is not None else own
        self.margin = float(margin)
        self.resolution = float(resolution)
        self.disc_offsets, self.disc_radius = disc_cover(
            self.params.length, self.params.width, n_discs
        )
        self.cap = max(4.0, self.threshold + 2.5)
        self.tiles: TiledDistanceField = tiled_field(bounds, obstacles, self.resolution, self.cap)
        self.raster_error = self.resolution * math.sqrt(2.0)
        self._err = self.raster_error

    @property
    def field(self) -> DistanceField:
        """The whole distance field (built on first use, cached per world; costly on big maps)."""
        return whole_field(self.bounds, self.obstacles, self.resolution)

    @property
    def n_cells(self) -> int:
        """Cells of the whole raster."""
        ny, nx = raster_shape(self.bounds, self.resolution)
        return ny * nx

    def connectivity_cost(self) -> float:
        """Rough seconds :meth:`goal_reachable` needs now (0 once the whole field is cached)."""
        if whole_field_is_cached(self.bounds, self.obstacles, self.resolution):
            return 0.0
        if self.n_cells > MAX_FIELD_CELLS:
            return math.inf
        return self.n_cells * SECONDS_PER_CELL

    @property
    def threshold(self) -> float:
        """Clearance every disc centre needs: disc radius + margin [m]."""
        return self.disc_radius + self.margin

    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Lower bound (…,) on the distance [m] from each point to obstacles and outside.

        Negative inside occupied cells; ``-inf`` off the raster; at most ``cap - raster_error``.
        """
        pts = np.asarray(points, dtype=np.float64)
        vals, inside = self.tiles.lookup(pts)
        return np.where(inside, vals - self._err, -np.inf)

    def disc_centres(self, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """(…, n_discs, 2) disc centres of poses (…, 3)."""
        c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
        off = self.disc_offsets
        out = np.empty((*poses.shape[:-1], off.size, 2))
        out[..., 0] = poses[..., 0, None] + c[..., None] * off
        out[..., 1] = poses[..., 1, None] + s[..., None] * off
        return out

    def is_valid(self, poses: ArrayLike, extra: ArrayLike = 0.0) -> NDArray[np.bool_]:
        """(…,) True where the footprint (plus ``margin`` + ``extra`` [m]) is surely free."""
        p = np.asarray(poses, dtype=np.float64)
        if p.shape[-1] < 3:
            raise ValueError(f"poses must have a last axis (x, y, theta[, ...]), got {p.shape}")
        clr = self.clearance(self.disc_centres(p[..., :3])).min(axis=-1)
        return clr >= self.threshold + np.asarray(extra, dtype=np.float64)

    def free_components(self, min_clearance: float) -> NDArray[np.int32]:
        """8-connected labels (ny, nx) of cells whose field value is >= ``min_clearance``."""
        thr = round(float(min_clearance), 9)
        field = self.field
        cache = field.labels  # shared by every checker of this world
        lab = cache.get(thr)
        if lab is None:
            lab, _ = label(field.values >= thr, structure=np.ones((3, 3), dtype=bool))
            cache[thr] = lab
        return lab

    @property
    def centre_clearance(self) -> float:
        """Field value a car centre needs when its rectangle clears everything by the margin."""
        return self.params.width / 2 + self.margin - self._err - 1e-9

    def goal_has_room(
        self, goal_xy: ArrayLike, goal_radius: float, deadline: float = math.inf
    ) -> bool:
        """False proves that no car centre in the goal disc can clear obstacles by the margin.

        Looks at the cells that meet the disc (clipped to the raster), tile by tile from the
        goal centre outward, and stops at the first roomy cell; past ``deadline``
        (``time.perf_counter`` seconds) it gives up and returns True (unknown).
        """
        g = np.asarray(goal_xy, dtype=np.float64)
        r = float(goal_radius) + self.resolution
        tiles, h, t = self.tiles, self.resolution, self.tiles.tile
        ox, oy = tiles.origin
        ny, nx = tiles.shape
        j0, j1 = (
            max(math.floor((g[1] - r - oy) / h), 0),
            min(math.floor((g[1] + r - oy) / h) + 1, ny),
        )
        i0, i1 = (
            max(math.floor((g[0] - r - ox) / h), 0),
            min(math.floor((g[0] + r - ox) / h) + 1, nx),
        )
        if i1 <= i0 or j1 <= j0:
            return False
        cy, cx = (g[1] - oy) / (h * t) - 0.5, (g[0] - ox) / (h * t) - 0.5
        ta, tb = np.meshgrid(
            np.arange(j0 // t, (j1 - 1) // t + 1),
            np.arange(i0 // t, (i1 - 1) // t + 1),
            indexing="ij",
        )
        ta, tb = ta.ravel(), tb.ravel()
        order = np.argsort((ta - cy) ** 2 + (tb - cx) ** 2, kind="stable")  # nearest first
        for a, b in zip(ta[order].tolist(), tb[order].tolist(), strict=True):
            if time.perf_counter() > deadline:
                return True
            ys = oy + (np.arange(max(a * t, j0), min((a + 1) * t, j1)) + 0.5) * h
            xs = ox + (np.arange(max(b * t, i0), min((b + 1) * t, i1)) + 0.5) * h
            mx, my = np.meshgrid(xs, ys)
            near = (mx - g[0]) ** 2 + (my - g[1]) ** 2 <= r * r
            if not near.any():
                continue
            vals, _ = tiles.lookup(np.column_stack([mx[near], my[near]]))
            if float(vals.max()) >= self.centre_clearance + self._err:
                return True
        return False

    def goal_reachable(self, start_xy: ArrayLike, goal_xy: ArrayLike, goal_radius: float) -> bool:
        """Necessary condition for a path: the start cell and the goal disc share a component.

        A pose whose exact rectangle clears obstacles by ``margin`` has its centre at least
        ``width / 2 + margin`` from them, so its cell value is at least that minus the raster
        error; the centre's continuous path stays in one 8-connected component of such cells.
        False therefore proves that no margin-respecting path exists. Builds the whole field
        (see :meth:`connectivity_cost`); the goal disc is clipped to the raster.
        """
        lab = self.free_components(self.centre_clearance)
        field = self.field
        flat, inside = field.cell_index(np.asarray(start_xy, dtype=np.float64)[None])
        if not inside[0]:
            return False
        comp = lab.ravel()[flat[0]]
        if comp == 0:
            return False
        g = np.asarray(goal_xy, dtype=np.float64)
        win = disc_window(
            field.origin, self.resolution, field.shape, g, float(goal_radius) + self.resolution
        )
        if win is None:
            return False
        rows, cols, mask = win
        return bool(np.any(lab[rows, cols][mask] == comp))


def disc_window(
    origin: tuple[float, float],
    h: float,
    shape: tuple[int, int],
    centre: NDArray[np.float64],
    r: float,
) -> tuple[slice, slice, NDArray[np.bool_]] | None:
    """Rows, columns and mask of the raster cells whose centre lies within ``r`` of ``centre``.

    Clipped to the raster (so a huge ``r`` costs at most the raster); None if no cell.
    """
    ny, nx = shape
    ox, oy = origin
    cx, cy = float(centre[0]), float(centre[1])
    i0 = max(math.floor((cx - r - ox) / h), 0)
    i1 = min(math.floor((cx + r - ox) / h) + 1, nx)
    j0 = max(math.floor((cy - r - oy) / h), 0)
    j1 = min(math.floor((cy + r - oy) / h) + 1, ny)
    if i1 <= i0 or j1 <= j0:
        return None
    xs = ox + (np.arange(i0, i1) + 0.5) * h - cx
    ys = oy + (np.arange(j0, j1) + 0.5) * h - cy
    mask = ys[:, None] ** 2 + xs[None, :] ** 2 <= r * r
    return slice(j0, j1), slice(i0, i1), mask
