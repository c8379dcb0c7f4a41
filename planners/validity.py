"""Fast, conservative collision checking for planning: a distance field and a disc cover.

Construction (built once per world and cached, keyed by bounds + obstacles + resolution):

1. Raster. Square cells of side ``h = resolution`` (default 0.1 m) cover the bounds plus a
   one-cell border. A cell is *occupied* if its square may touch an obstacle or the outside of
   the bounds: its centre lies in the obstacle polygon buffered by ``1.01 * h * sqrt(2) / 2``
   (the 1 % covers the polygonal approximation of the round buffer), or the square is not fully
   inside the bounds.
2. Field. ``scipy.ndimage.distance_transform_edt`` gives, for each free cell centre, the
   distance ``D`` to the nearest occupied cell centre.
3. Error bound. Every obstacle point lies in an occupied cell, within ``h sqrt(2)/2`` of its
   centre, and a query point is snapped to its cell centre, again within ``h sqrt(2)/2``. So the
   true distance from a point ``p`` to the obstacles and the outside satisfies
   ``d(p) >= D(cell(p)) - h sqrt(2)``. ``clearance(p)`` returns that lower bound (``raster_error
   = h sqrt(2)``, one cell diagonal, 0.141 m at the default resolution).

Footprint. The ``length x width`` rectangle is split along its long axis into ``n_discs``
(default 5) equal sub-rectangles; each is covered by the disc through its corners, radius
``sqrt((length / (2 n))^2 + (width / 2)^2)`` (1.006 m for the default 4.5 m x 1.8 m car). A
pose is valid when every disc centre has ``clearance >= radius + margin (+ extra)``; then the
exact rectangle is at least ``margin`` (default 0.3 m) away from every obstacle and inside the
bounds shrunk by ``margin``. ``extra`` is a per-pose inflation the planner adds for the motion
between checked poses (see ``planners.steer``).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt, label

from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.vehicle.params import VehicleParams
from planners.problem import PlanningProblem

_BUFFER_SLACK = 1.01  # covers the chord error of shapely's round buffer (quad_segs=8: 0.5 %)
_CACHE_SIZE = 8


@dataclass(frozen=True)
class DistanceField:
    """Raster distance field ``D`` [m] of one world: free cell centre to nearest occupied one."""

    values: NDArray[np.float64]  # (ny, nx) distance of each cell centre, 0 if occupied [m]
    origin: tuple[float, float]  # lower-left corner of cell (0, 0) [m]
    resolution: float  # cell side h [m]
    labels: dict[float, NDArray[np.int32]] = field(  # free-space components by threshold
        default_factory=dict, compare=False, repr=False)

    @property
    def raster_error(self) -> float:
        """Bound on ``D(cell(p)) - d(p)``: one cell diagonal ``h sqrt(2)`` [m]."""
        return self.resolution * math.sqrt(2.0)

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return self.values.shape  # type: ignore[return-value]

    def cell_index(self, points: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
        """Flat cell index of each point and whether it lies on the raster."""
        ny, nx = self.values.shape
        ix = np.floor((points[..., 0] - self.origin[0]) / self.resolution)
        iy = np.floor((points[..., 1] - self.origin[1]) / self.resolution)
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        flat = np.where(inside, iy * nx + ix, 0).astype(np.intp)
        return flat, inside


def build_distance_field(
    bounds: tuple[float, float, float, float],
    obstacles: tuple[NDArray[np.float64], ...],
    resolution: float = 0.1,
) -> DistanceField:
    """Rasterise the obstacles and the outside of ``bounds`` and run the exact EDT."""
    h = float(resolution)
    x_min, y_min, x_max, y_max = bounds
    ox, oy = x_min - h, y_min - h
    nx = math.ceil((x_max - x_min) / h - 1e-9) + 2
    ny = math.ceil((y_max - y_min) / h - 1e-9) + 2
    if nx * ny > 50_000_000:
        raise ValueError(f"distance field of {nx}x{ny} cells is too large; raise the resolution "
                         f"(now {h} m) or shrink the bounds {bounds}")
    xs = ox + (np.arange(nx) + 0.5) * h
    ys = oy + (np.arange(ny) + 0.5) * h
    eps = 1e-9
    out_x = (xs - h / 2 < x_min - eps) | (xs + h / 2 > x_max + eps)
    out_y = (ys - h / 2 < y_min - eps) | (ys + h / 2 > y_max + eps)
    occupied = out_y[:, None] | out_x[None, :]
    grow = _BUFFER_SLACK * h * math.sqrt(2.0) / 2.0
    for poly in obstacles:
        geom = shapely.Polygon(poly)
        if not geom.is_valid:
            geom = shapely.make_valid(geom)
        geom = geom.buffer(grow)
        gx0, gy0, gx1, gy1 = geom.bounds
        i0 = max(int(np.searchsorted(xs, gx0)) - 1, 0)
        i1 = min(int(np.searchsorted(xs, gx1)) + 1, nx)
        j0 = max(int(np.searchsorted(ys, gy0)) - 1, 0)
        j1 = min(int(np.searchsorted(ys, gy1)) + 1, ny)
        if i1 <= i0 or j1 <= j0:
            continue
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1])
        shapely.prepare(geom)
        occupied[j0:j1, i0:i1] |= shapely.intersects_xy(geom, gx, gy)
    values = distance_transform_edt(~occupied, sampling=h)
    values = np.asarray(values, dtype=np.float64)
    values.setflags(write=False)
    return DistanceField(values, (ox, oy), h)


_FIELD_CACHE: OrderedDict[tuple[object, ...], DistanceField] = OrderedDict()


def cached_distance_field(problem: PlanningProblem, resolution: float = 0.1) -> DistanceField:
    """The distance field of ``problem``'s world, built once and cached (LRU of 8 worlds)."""
    key = (*problem.world_key(), float(resolution))
    dist = _FIELD_CACHE.get(key)
    if dist is None:
        dist = build_distance_field(problem.bounds, problem.obstacles, resolution)
        _FIELD_CACHE[key] = dist
        while len(_FIELD_CACHE) > _CACHE_SIZE:
            _FIELD_CACHE.popitem(last=False)
    else:
        _FIELD_CACHE.move_to_end(key)
    return dist


def disc_cover(length: float, width: float, n_discs: int) -> tuple[NDArray[np.float64], float]:
    """Offsets along the long axis (n,) [m] and the common radius [m] of the covering discs."""
    seg = length / n_discs
    offsets = -length / 2 + seg * (np.arange(n_discs) + 0.5)
    return offsets, math.hypot(seg / 2, width / 2)


class DistanceFieldChecker:
    """Conservative footprint validity from a cached distance field (OMPL's validity checker).

    ``problem_or_scenario``: a ``PlanningProblem`` or a ``Scenario`` (its world); ``params``: the
    car (default: the problem's, or the scenario's first car); ``margin`` [m]: guaranteed
    clearance of the exact rectangle; ``resolution`` [m]: raster cell side; ``n_discs``: discs
    covering the footprint.
    """

    def __init__(
        self,
        problem_or_scenario: PlanningProblem | Scenario,
        params: VehicleParams | None = None,
        margin: float = 0.3,
        resolution: float = 0.1,
        n_discs: int = 5,
    ) -> None:
        if isinstance(problem_or_scenario, Scenario):
            sc = problem_or_scenario
            if sc.n_vehicles:
                problem = PlanningProblem.from_scenario(sc, 0)
            else:  # a world without cars: a placeholder task, only the world matters
                problem = PlanningProblem(np.array([0, 0, 0, 1.0, 0, 0]), np.zeros(2), 1.0, 1.0,
                                          sc.bounds, tuple(sc.obstacle_arrays()), name=sc.name)
        elif isinstance(problem_or_scenario, PlanningProblem):
            problem = problem_or_scenario
        else:
            raise TypeError("DistanceFieldChecker needs a PlanningProblem or a Scenario, got "
                            f"{type(problem_or_scenario).__name__}")
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"margin must be finite and >= 0 m, got {margin!r}")
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f"resolution must be finite and > 0 m, got {resolution!r}")
        if isinstance(n_discs, bool) or not isinstance(n_discs, int) or n_discs < 1:
            raise ValueError(f"n_discs must be an int >= 1, got {n_discs!r}")
        self.problem = problem
        self.params = params if params is not None else problem.params
        self.margin = float(margin)
        self.resolution = float(resolution)
        self.field = cached_distance_field(problem, self.resolution)
        self.disc_offsets, self.disc_radius = disc_cover(
            self.params.length, self.params.width, n_discs)
        self._flat = self.field.values.ravel()
        self._err = self.field.raster_error

    @property
    def threshold(self) -> float:
        """Clearance every disc centre needs: disc radius + margin [m]."""
        return self.disc_radius + self.margin

    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Lower bound (…,) on the distance [m] from each point to obstacles and outside.

        Negative inside occupied cells; ``-inf`` off the raster.
        """
        pts = np.asarray(points, dtype=np.float64)
        flat, inside = self.field.cell_index(pts)
        return np.where(inside, self._flat[flat] - self._err, -np.inf)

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
        cache = self.field.labels  # shared by every checker of this world
        lab = cache.get(thr)
        if lab is None:
            lab, _ = label(self.field.values >= thr, structure=np.ones((3, 3), dtype=bool))
            cache[thr] = lab
        return lab

    def goal_reachable(self, start_xy: ArrayLike, goal_xy: ArrayLike, goal_radius: float) -> bool:
        """Necessary condition for a path: the start cell and the goal disc share a component.

        A pose whose exact rectangle clears obstacles by ``margin`` has its centre at least
        ``width / 2 + margin`` from them, so its cell value is at least that minus the raster
        error; the centre's continuous path stays in one 8-connected component of such cells.
        False therefore proves that no margin-respecting path exists.
        """
        lab = self.free_components(self.params.width / 2 + self.margin - self._err - 1e-9)
        flat, inside = self.field.cell_index(np.asarray(start_xy, dtype=np.float64)[None])
        if not inside[0]:
            return False
        comp = lab.ravel()[flat[0]]
        if comp == 0:
            return False
        h = self.resolution
        g = np.asarray(goal_xy, dtype=np.float64)
        r = float(goal_radius) + h
        xs = np.arange(g[0] - r, g[0] + r + h, h)
        ys = np.arange(g[1] - r, g[1] + r + h, h)
        gx, gy = np.meshgrid(xs, ys)
        near = (gx - g[0]) ** 2 + (gy - g[1]) ** 2 <= r * r
        flat_g, inside_g = self.field.cell_index(np.stack([gx[near], gy[near]], axis=-1))
        return bool(np.any(lab.ravel()[flat_g[inside_g]] == comp))
