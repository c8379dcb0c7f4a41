"""Raster distance fields of a static world: whole (for connectivity) or lazily tiled (queries).

Raster. Square cells of side ``h = resolution`` (default 0.1 m) cover the bounds plus a
one-cell border. A cell is *occupied* if its square may touch an obstacle or the outside of
the bounds: its centre lies in the obstacle polygon buffered by ``1.01 * h * sqrt(2) / 2``
(the 1 % covers the polygonal approximation of the round buffer), or the square is not fully
inside the bounds. ``D`` is the exact Euclidean distance (``scipy.ndimage.distance_transform_edt``)
from each free cell centre to the nearest occupied cell centre.

Error bound. Every obstacle point lies in an occupied cell, within ``h sqrt(2)/2`` of its
centre, and a query point is snapped to its cell centre, again within ``h sqrt(2)/2``. So the
true distance from a point ``p`` to the obstacles and the outside satisfies
``d(p) >= D(cell(p)) - h sqrt(2)`` (``raster_error``).

Two forms with the same cells and the same values:

- :class:`DistanceField` rasterises the whole world at once (cost proportional to the map
  area: about 0.15 s per million cells). Only the connectivity proof of the planners needs it.
- :class:`TiledDistanceField` builds square tiles of ``tile`` cells on first use, each from a
  window that extends ``cap`` [m] beyond the tile (or, once the whole field of the world is
  cached, as a slice of it), and clips values at ``cap``. Distances up to
  ``cap`` are exactly those of the whole field (every occupied cell within ``cap`` of a tile cell
  lies in its window); larger ones read as ``cap``, still a lower bound. Set-up is therefore
  independent of the map size, and a query costs only the tiles it touches.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt

from planners.lazy_memory import lazy_zeros

_BUFFER_SLACK = 1.01  # covers the chord error of shapely's round buffer (quad_segs=8: 0.5 %)
_CACHE_SIZE = 8
MAX_FIELD_CELLS = 50_000_000  # refuse whole fields larger than this
DENSE_MAX_CELLS = 4_000_000  # tiled fields up to this size keep one dense array (32 MB)
RESERVE_TILES = 4096  # tiles the stack of a large world reserves (address space, 512 MB)
SECONDS_PER_CELL = 2.0e-7  # rough cost of a whole field per cell (for budget decisions) [s]

World = tuple[tuple[float, float, float, float], tuple[NDArray[np.float64], ...]]


def raster_shape(bounds: tuple[float, float, float, float], h: float) -> tuple[int, int]:
    """(ny, nx) of the raster of ``bounds`` at cell side ``h`` [m] (with its 1-cell border)."""
    x_min, y_min, x_max, y_max = bounds
    nx = math.ceil((x_max - x_min) / h - 1e-9) + 2
    ny = math.ceil((y_max - y_min) / h - 1e-9) + 2
    return ny, nx


def _prepared_obstacles(obstacles: tuple[NDArray[np.float64], ...], h: float) -> list:
    grow = _BUFFER_SLACK * h * math.sqrt(2.0) / 2.0
    out = []
    for poly in obstacles:
        geom = shapely.Polygon(poly)
        if not geom.is_valid:
            geom = shapely.make_valid(geom)
        geom = geom.buffer(grow)
        shapely.prepare(geom)
        out.append(geom)
    return out


def _occupancy(
    xs: NDArray[np.float64],
    ys: NDArray[np.float64],
    bounds: tuple[float, float, float, float],
    geoms: list,
    h: float,
) -> NDArray[np.bool_]:
    """Occupied cells (len(ys), len(xs)) of the cell centres ``xs`` x ``ys``."""
    x_min, y_min, x_max, y_max = bounds
    eps = 1e-9
    out_x = (xs - h / 2 < x_min - eps) | (xs + h / 2 > x_max + eps)
    out_y = (ys - h / 2 < y_min - eps) | (ys + h / 2 > y_max + eps)
    occupied = out_y[:, None] | out_x[None, :]
    for geom in geoms:
        gx0, gy0, gx1, gy1 = geom.bounds
        i0 = max(int(np.searchsorted(xs, gx0)) - 1, 0)
        i1 = min(int(np.searchsorted(xs, gx1)) + 1, xs.size)
        j0 = max(int(np.searchsorted(ys, gy0)) - 1, 0)
        j1 = min(int(np.searchsorted(ys, gy1)) + 1, ys.size)
        if i1 <= i0 or j1 <= j0:
            continue
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1])
        occupied[j0:j1, i0:i1] |= shapely.intersects_xy(geom, gx, gy)
    return occupied


@dataclass(frozen=True)
class DistanceField:
    """Raster distance field ``D`` [m] of one world: free cell centre to nearest occupied one."""

    values: NDArray[np.float64]  # (ny, nx) distance of each cell centre, 0 if occupied [m]
    origin: tuple[float, float]  # lower-left corner of cell (0, 0) [m]
    resolution: float  # cell side h [m]
    labels: dict[float, NDArray[np.int32]] = field(  # free-space components by threshold
        default_factory=dict, compare=False, repr=False
    )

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

    def lookup(self, points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Field values (…,) at the cells of points (…, 2) and whether they lie on the raster."""
        flat, inside = self.cell_index(points)
        return self.values.ravel()[flat], inside


def build_distance_field(
    bounds: tuple[float, float, float, float],
    obstacles: tuple[NDArray[np.float64], ...],
    resolution: float = 0.1,
) -> DistanceField:
    """Rasterise the obstacles and the outside of ``bounds`` and run the exact EDT."""
    h = float(resolution)
    ny, nx = raster_shape(bounds, h)
    if nx * ny > MAX_FIELD_CELLS:
        raise ValueError(
            f"distance field of {nx}x{ny} cells is too large; raise the resolution "
            f"(now {h} m) or shrink the bounds {bounds}"
        )
    ox, oy = bounds[0] - h, bounds[1] - h
    xs = ox + (np.arange(nx) + 0.5) * h
    ys = oy + (np.arange(ny) + 0.5) * h
    occupied = _occupancy(xs, ys, bounds, _prepared_obstacles(obstacles, h), h)
    values = np.asarray(distance_transform_edt(~occupied, sampling=h), dtype=np.float64)
    values.setflags(write=False)
    return DistanceField(values, (ox, oy), h)


class TiledDistanceField:
    """The distance field of a world, built tile by tile on demand and clipped at ``cap`` [m].

    ``tile``: tile side in cells (default 128); ``cap``: largest distance represented [m] (it
    must exceed every clearance a query asks for). ``lookup`` has the interface of
    :meth:`DistanceField.lookup`; ``tiles_built`` counts the tiles made so far.
    """

    def __init__(
        self,
        bounds: tuple[float, float, float, float],
        obstacles: tuple[NDArray[np.float64], ...],
        resolution: float = 0.1,
        cap: float = 4.0,
        tile: int = 128,
    ) -> None:
        self.bounds = tuple(float(v) for v in bounds)
        self.resolution = h = float(resolution)
        self.cap = float(cap)
        self.tile = int(tile)
        self.shape = raster_shape(self.bounds, h)  # type: ignore[arg-type]
        self.origin = (self.bounds[0] - h, self.bounds[1] - h)
        self.halo = math.ceil(self.cap / h) + 1
        self._whole_key = (*world_key(self.bounds, obstacles), h)  # type: ignore[arg-type]
        self._geoms = _prepared_obstacles(obstacles, h)
        self._boxes = np.array([g.bounds for g in self._geoms]).reshape(-1, 4)
        nty, ntx = (math.ceil(n / self.tile) for n in self.shape)
        self._slot = np.full((nty, ntx), -1, dtype=np.int64)
        # small worlds: one dense array filled tile by tile (a lookup is one gather); large
        # ones: a growing stack of tiles addressed through their slot
        self._dense: NDArray[np.float64] | None = None
        if nty * ntx * self.tile * self.tile <= DENSE_MAX_CELLS:
            self._dense = lazy_zeros((nty * self.tile, ntx * self.tile))
        # reserved at once: untouched pages are mapped lazily (small pages, planners.lazy_memory),
        # so only built tiles cost memory, and the stack is copied (a pause of the planner) only
        # past the reserve
        reserve = 0 if self._dense is not None else min(nty * ntx, RESERVE_TILES)
        self._store = lazy_zeros((reserve, self.tile, self.tile))
        self.tiles_built = 0

    @property
    def raster_error(self) -> float:
        """Bound on ``D(cell(p)) - d(p)``: one cell diagonal ``h sqrt(2)`` [m]."""
        return self.resolution * math.sqrt(2.0)

    def _build_tile(self, ty: int, tx: int) -> None:
        whole = _WHOLE_CACHE.get(self._whole_key)
        if whole is not None:  # the same cells and values: a slice (clipped at cap)
            t = self.tile
            values = np.zeros((t, t))  # past the raster: outside the bounds, occupied
            part = whole.values[ty * t : (ty + 1) * t, tx * t : (tx + 1) * t]
            values[: part.shape[0], : part.shape[1]] = part
            self._store_tile(ty, tx, values)
            return
        h, t, w = self.resolution, self.tile, self.halo
        i0, j0 = tx * t - w, ty * t - w
        xs = self.origin[0] + (np.arange(i0, i0 + t + 2 * w) + 0.5) * h
        ys = self.origin[1] + (np.arange(j0, j0 + t + 2 * w) + 0.5) * h
        b = self._boxes
        near = (
            (b[:, 0] <= xs[-1] + h)
            & (b[:, 2] >= xs[0] - h)
            & (b[:, 1] <= ys[-1] + h)
            & (b[:, 3] >= ys[0] - h)
        )
        geoms = [g for g, k in zip(self._geoms, near, strict=True) if k]
        occ = _occupancy(xs, ys, self.bounds, geoms, h)  # type: ignore[arg-type]
        if occ.all():
            values = np.zeros((t, t))
        elif not occ.any():
            values = np.full((t, t), self.cap)
        else:
            values = distance_transform_edt(~occ, sampling=h)[w : w + t, w : w + t]
        self._store_tile(ty, tx, values)

    def _store_tile(self, ty: int, tx: int, values: NDArray[np.float64]) -> None:
        """Keep the (tile, tile) ``values`` of tile ``(ty, tx)``, clipped at ``cap``."""
        t = self.tile
        slot = self.tiles_built
        values = np.minimum(values, self.cap)
        if self._dense is not None:
            self._dense[ty * t : (ty + 1) * t, tx * t : (tx + 1) * t] = values
        else:
            if slot == self._store.shape[0]:
                grown = lazy_zeros((max(2 * slot, 4), t, t))
                grown[:slot] = self._store
                self._store = grown
            self._store[slot] = values
        self._slot[ty, tx] = slot
        self.tiles_built += 1

    def build_tile(self, key: int) -> None:
        """Build tile ``key = ty * n_tiles_x + tx`` (nothing if it is built)."""
        ty, tx = divmod(int(key), self._slot.shape[1])
        if self._slot[ty, tx] < 0:
            self._build_tile(ty, tx)

    def kernel_arrays(
        self,
    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], bool]:
        """``(slot, dense, store, use_dense)`` for compiled lookups: the slot of every tile
        (-1: not built), the dense array (small worlds; else a (1, 1) dummy) and the stack of
        tiles (large worlds). Valid until the next tile is built."""
        dense = self._dense if self._dense is not None else np.zeros((1, 1))
        return self._slot, dense, self._store, self._dense is not None

    def lookup(self, points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Field values (…,) at the cells of points (…, 2) and whether they lie on the raster."""
        h, t = self.resolution, self.tile
        ny, nx = self.shape
        fx = np.floor((points[..., 0] - self.origin[0]) / h)
        fy = np.floor((points[..., 1] - self.origin[1]) / h)
        inside = (fx >= 0) & (fx < nx) & (fy >= 0) & (fy < ny)
        ix = np.clip(fx, 0, nx - 1).astype(np.intp)
        iy = np.clip(fy, 0, ny - 1).astype(np.intp)
        ty, tx = iy // t, ix // t
        slot = self._slot[ty, tx]
        if (slot < 0).any():
            missing = np.unique((ty * self._slot.shape[1] + tx)[slot < 0])
            for key in missing:
                self._build_tile(*divmod(int(key), self._slot.shape[1]))
            slot = self._slot[ty, tx]
        if self._dense is not None:
            return self._dense.ravel()[iy * self._dense.shape[1] + ix], inside
        flat = (slot * t + (iy - ty * t)) * t + (ix - tx * t)
        return self._store.ravel()[flat], inside


_WHOLE_CACHE: OrderedDict[tuple[object, ...], DistanceField] = OrderedDict()
_TILED_CACHE: OrderedDict[tuple[object, ...], TiledDistanceField] = OrderedDict()


def _cached(cache: OrderedDict, key: tuple[object, ...], make):  # type: ignore[no-untyped-def]
    value = cache.get(key)
    if value is None:
        value = make()
        cache[key] = value
        while len(cache) > _CACHE_SIZE:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return value


def world_key(
    bounds: tuple[float, ...], obstacles: tuple[NDArray[np.float64], ...]
) -> tuple[object, ...]:
    """Hashable key of a static world (bounds and obstacles) for caching fields."""
    return (
        tuple(bounds),
        tuple(p.tobytes() for p in obstacles),
        tuple(p.shape[0] for p in obstacles),
    )


def whole_field(
    bounds: tuple[float, float, float, float],
    obstacles: tuple[NDArray[np.float64], ...],
    resolution: float = 0.1,
) -> DistanceField:
    """The whole distance field of a world, built once and cached (LRU of 8 worlds)."""
    key = (*world_key(bounds, obstacles), float(resolution))
    return _cached(_WHOLE_CACHE, key, lambda: build_distance_field(bounds, obstacles, resolution))


def whole_field_is_cached(
    bounds: tuple[float, float, float, float],
    obstacles: tuple[NDArray[np.float64], ...],
    resolution: float = 0.1,
) -> bool:
    """True when :func:`whole_field` would return at once."""
    return (*world_key(bounds, obstacles), float(resolution)) in _WHOLE_CACHE


def tiled_field(
    bounds: tuple[float, float, float, float],
    obstacles: tuple[NDArray[np.float64], ...],
    resolution: float = 0.1,
    cap: float = 4.0,
) -> TiledDistanceField:
    """The lazily tiled field of a world (shared and cached, LRU of 8 worlds)."""
    key = (*world_key(bounds, obstacles), float(resolution), float(cap))
    return _cached(
        _TILED_CACHE, key, lambda: TiledDistanceField(bounds, obstacles, resolution, cap)
    )
