"""The obstacle region X_obs of velocity tuning on a (t, s) grid (the paper's black blocks).

Grid and resolution. Row ``a`` is the closed time interval ``[a dt, (a+1) dt]``; column ``b`` is
the closed arc-length interval ``[b ds, min((b+1) ds, L)]`` of the timed car's path (length L).
Defaults: ``dt = 0.05 s``, ``ds = 0.2 m``. Cell ``(a, b)`` is occupied when, for some time in
row ``a`` and some arc length in column ``b``, the car could touch a higher-priority car.

Conservative by construction (so that a timing through free cells is collision-free in
continuous time, not just at the samples):

- the timed car is represented in column ``b`` by its footprint at the column's mid arc length,
  grown on every side by ``d_b`` = the largest distance any point of the body can move within
  the column (half the column's arc length plus the circumradius times the heading change);
- each higher-priority car is represented in row ``a`` by its footprint at the row's mid time,
  grown by ``e_a`` = the same bound over its motion during the row;
- both are further grown by ``margin`` (default 0.25 m), so free cells mean a gap >= 2 margin.

A body moving rigidly stays inside its mid-interval footprint grown by the largest point
displacement (points move at most |v| + |r| R), and a disc of radius d lies inside the square of
half-side d, so growing the rectangle's half-length and half-width by d covers the swept area.
Higher-priority cars that leave (goal policy ``"leave"``) exist only while present
(``t <= t_end``); rows after every car has left are free and are not stored. A car that parks
(``TimedTrajectory.parks``) is a static obstacle from its arrival on: its last pose, grown by
``margin`` only, occupies its columns in every row from ``ceil(t_end / dt)`` on, and in every
row past the stored ones (the grid's ``tail``).

The overlap test is the exact separating-axis test for two oriented rectangles, in closed form
(centre offset projected on the four axes), vectorized over the (t, s) pairs left by a circle
prefilter (centre distance <= sum of circumradii), processed in chunks of rows to bound memory.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dsbp_env.vehicle.params import DEFAULT_PARAMS
from planners.lazy_memory import lazy_zeros
from planners.result import check_deadline
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory
from planners.xobs_kernels import near_pairs

CHUNK_CELLS = 1 << 20  # grid cells per chunk of work between two deadline checks
_CHUNK_PAIRS = 1 << 20  # (rows x columns) per chunk of the brute-force prefilter
_BLOCK = 8  # rows or columns per block of the coarse-to-fine prefilter


@dataclass(frozen=True)
class XObsGrid:
    """Occupancy of the (t, s) grid: ``occupied[a, b]`` and the index of a blocking car."""

    dt: float  # row height [s]
    ds: float  # column width [m]
    path_length: float  # L [m]
    occupied: NDArray[np.bool_]  # (A, B) True inside X_obs
    blocker: NDArray[np.int16]  # (A, B) vehicle index of a car that blocks the cell, -1 if free
    margin: float = 0.25  # inflation of every footprint [m]
    tail: NDArray[np.bool_] | None = None  # (B,) columns blocked in every row >= A (parked cars)
    tail_blocker: NDArray[np.int16] | None = None  # (B,) parked car blocking each column, or -1
    # (A, B + 1) running counts of occupied cells along each row; computed when None
    _cum: NDArray[np.int32] | None = field(default=None, repr=False, compare=False)
    _tail_cum: NDArray[np.int32] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied, dtype=bool)
        cum = self._cum if self._cum is not None else row_counts(occ)
        if cum.shape != (occ.shape[0], occ.shape[1] + 1):
            raise ValueError(f"XObsGrid: _cum has shape {cum.shape}, occupied {occ.shape}")
        tail = np.zeros(occ.shape[1], bool) if self.tail is None else np.asarray(self.tail, bool)
        who = (
            np.full(occ.shape[1], -1, np.int16)
            if self.tail_blocker is None
            else np.asarray(self.tail_blocker, np.int16)
        )
        object.__setattr__(self, "occupied", occ)
        object.__setattr__(self, "_cum", cum)
        object.__setattr__(self, "tail", tail)
        object.__setattr__(self, "tail_blocker", who)
        object.__setattr__(self, "_tail_cum", np.concatenate([[0], np.cumsum(tail)]))

    def end_clear_time(self) -> float:
        """Earliest time [s] from which the last column (the path end) stays free for ever.

        ``inf`` when a parked car blocks it for ever; 0 when it is never blocked.
        """
        if self.tail[-1]:  # type: ignore[index]
            return math.inf
        rows = np.flatnonzero(self.occupied[:, -1]) if self.n_rows else np.zeros(0, np.int64)
        return float((rows[-1] + 1) * self.dt) if rows.size else 0.0

    @property
    def n_rows(self) -> int:
        """Number of stored time rows A (rows >= A are free)."""
        return int(self.occupied.shape[0])

    @property
    def n_cols(self) -> int:
        """Number of arc-length columns B."""
        return int(self.occupied.shape[1])

    @property
    def t_clear(self) -> float:
        """Time after which no higher-priority car is present [s]."""
        return self.n_rows * self.dt

    def range_blocked(
        self, rows: NDArray[np.int64], s_lo: NDArray[np.float64], s_hi: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Whether any cell of row ``rows`` between arc lengths ``s_lo <= s_hi`` [m] is occupied.

        Vectorized (any equal shapes). Rows beyond the grid are free.
        """
        rows = np.asarray(rows, dtype=np.int64)
        lo = np.clip(np.floor(np.asarray(s_lo) / self.ds), 0, self.n_cols - 1).astype(np.int64)
        hi = np.clip(np.ceil(np.asarray(s_hi) / self.ds) - 1, 0, self.n_cols - 1).astype(np.int64)
        hi = np.maximum(hi, lo)
        past = rows >= self.n_rows
        tail = past & ((self._tail_cum[hi + 1] - self._tail_cum[lo]) > 0)
        if self.n_rows == 0:
            return tail
        inside = (rows >= 0) & ~past
        r = np.where(inside, rows, 0)
        count = self._cum[r, hi + 1] - self._cum[r, lo]
        return (inside & (count > 0)) | tail

    def blockers(self, tail: bool = True) -> set[int]:
        """Vehicle indices that block some stored cell, and (``tail``) some tail column."""
        who = [self.blocker[self.occupied]]  # (free cells have no blocker)
        if tail:
            who.append(self.tail_blocker[self.tail])  # type: ignore[index]
        return {int(b) for b in np.unique(np.concatenate(who)) if b >= 0}

    def cell_blocker(self, t: float, s: float) -> int:
        """Vehicle index blocking the cell that contains (t [s], s [m]), or -1."""
        a = math.floor(t / self.dt)
        b = min(max(math.floor(s / self.ds), 0), self.n_cols - 1)
        if a < 0:
            return -1
        if a >= self.n_rows:
            return int(self.tail_blocker[b])  # type: ignore[index]
        return int(self.blocker[a, b])


def heading_variation(path: Trajectory) -> NDArray[np.float64]:
    """(M,) cumulative total variation of the (unwrapped) heading along the path [rad]."""
    theta = np.unwrap(path.states[:, 2])
    return np.concatenate([[0.0], np.cumsum(np.abs(np.diff(theta)))])


def rect_overlap(
    ca: NDArray[np.float64],
    tha: NDArray[np.float64],
    ha: NDArray[np.float64],
    cb: NDArray[np.float64],
    thb: NDArray[np.float64],
    hb: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """Exact SAT overlap of oriented rectangles (centres (P,2), headings (P,), half dims (P,2))."""
    d = cb - ca
    ca_, sa_ = np.cos(tha), np.sin(tha)
    cb_, sb_ = np.cos(thb), np.sin(thb)
    rel = thb - tha
    c, s = np.abs(np.cos(rel)), np.abs(np.sin(rel))
    hax, hay, hbx, hby = ha[:, 0], ha[:, 1], hb[:, 0], hb[:, 1]
    sep = np.abs(d[:, 0] * ca_ + d[:, 1] * sa_) > hax + hbx * c + hby * s
    sep |= np.abs(-d[:, 0] * sa_ + d[:, 1] * ca_) > hay + hbx * s + hby * c
    sep |= np.abs(d[:, 0] * cb_ + d[:, 1] * sb_) > hbx + hax * c + hay * s
    sep |= np.abs(-d[:, 0] * sb_ + d[:, 1] * cb_) > hby + hax * s + hay * c
    return ~sep


_rect_overlap = rect_overlap  # former private name


def _path_cells(
    path: Trajectory, length: float, width: float, ds: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mid poses (B,3) and grown half dims (B,2) of the timed car's arc-length columns."""
    big_l = path.length
    n_cols = max(1, math.ceil(big_l / ds - 1e-9))
    lo = np.arange(n_cols) * ds
    hi = np.minimum(lo + ds, big_l)
    mid = 0.5 * (lo + hi)
    tv = np.interp(np.stack([lo, mid, hi]), path.arc_length, heading_variation(path))
    radius = 0.5 * math.hypot(length, width)
    grow = 0.5 * (hi - lo) + radius * np.maximum(tv[1] - tv[0], tv[2] - tv[1])
    half = np.column_stack([0.5 * length + grow, 0.5 * width + grow])
    return path.pose_at_s(mid), half


def _obstacle_rows(
    obstacle: TimedTrajectory, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mid poses (A_j,3) and grown half dims (A_j,2) of a moving car's time rows."""
    n_rows = max(1, math.ceil(obstacle.t_end / dt - 1e-9))
    lo = np.arange(n_rows) * dt
    hi = np.minimum(lo + dt, obstacle.t_end)
    mid = 0.5 * (lo + hi)
    s = obstacle.s_at(np.stack([lo, mid, hi]))
    path = obstacle.path
    tv = np.interp(s, path.arc_length, heading_variation(path))
    radius = 0.5 * math.hypot(obstacle.length, obstacle.width)
    grow = np.maximum(
        s[1] - s[0] + radius * (tv[1] - tv[0]), s[2] - s[1] + radius * (tv[2] - tv[1])
    )
    half = np.column_stack([0.5 * obstacle.length + grow, 0.5 * obstacle.width + grow])
    return path.pose_at_s(s[1]), half


_ROWS_CACHE: OrderedDict[
    tuple[int, float], tuple[TimedTrajectory, NDArray[np.float64], NDArray[np.float64]]
] = OrderedDict()
_ROWS_CACHE_SIZE = 256


def _rows_cached(
    obstacle: TimedTrajectory, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``_obstacle_rows`` of this very trajectory object, kept for the next cars (a DSBP pass
    computes the X_obs of every car against the same higher-priority trajectories)."""
    key = (id(obstacle), dt)
    hit = _ROWS_CACHE.get(key)
    if hit is not None and hit[0] is obstacle:
        _ROWS_CACHE.move_to_end(key)
        return hit[1], hit[2]
    pose, half = _obstacle_rows(obstacle, dt)
    _ROWS_CACHE[key] = (obstacle, pose, half)
    while len(_ROWS_CACHE) > _ROWS_CACHE_SIZE:
        _ROWS_CACHE.popitem(last=False)
    return pose, half


def compute_xobs(
    path: Trajectory,
    obstacles: Sequence[TimedTrajectory],
    *,
    length: float = DEFAULT_PARAMS.length,
    width: float = DEFAULT_PARAMS.width,
    margin: float = 0.25,
    dt: float = 0.05,
    ds: float = 0.2,
    prune: bool = True,
    deadline: float = math.inf,
) -> XObsGrid:
    """X_obs of a car (footprint ``length`` x ``width`` [m]) on ``path`` among moving cars.

    ``obstacles`` are the higher-priority cars' timed trajectories; ``blocker`` records their
    ``vehicle`` index (or their position in ``obstacles`` when that is -1). ``prune=False``
    tests every (row, column) pair by brute force (same grid; for tests and benchmarks).
    ``deadline`` (``time.perf_counter()`` seconds) is checked before each moving car and
    between chunks of at most ``CHUNK_CELLS`` grid cells; once it has passed,
    :class:`planners.result.DeadlinePassed` is raised (a 1 km path among cars that drive for
    two minutes has a grid of some 10^7 cells).
    """
    if path.is_empty:
        raise ValueError("compute_xobs: the path is empty (its planner failed)")
    for name, value in (("dt", dt), ("ds", ds), ("length", length), ("width", width)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
            raise ValueError(f"compute_xobs: {name} must be finite and > 0, got {value!r}")
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"compute_xobs: margin must be finite and >= 0, got {margin!r}")
    for j, ob in enumerate(obstacles):
        if not isinstance(ob, TimedTrajectory):
            raise TypeError(
                f"compute_xobs: obstacle {j} must be a TimedTrajectory, got {type(ob).__name__}"
            )
    check_deadline(deadline, "X_obs")
    pose_s, half_s = _path_cells(path, length, width, ds)
    half_s = half_s + margin
    n_cols = pose_s.shape[0]
    n_rows = max((math.ceil(ob.t_end / dt - 1e-9) for ob in obstacles), default=0)
    occupied = lazy_zeros((n_rows, n_cols), bool)  # (small pages: planners.lazy_memory)
    blocker = lazy_zeros((n_rows, n_cols), np.int16)
    for rows in _row_chunks(n_rows, n_cols, deadline):
        blocker[rows] = -1
    tail = np.zeros(n_cols, dtype=bool)
    tail_blocker = np.full(n_cols, -1, dtype=np.int16)
    for j, ob in enumerate(obstacles):
        check_deadline(deadline, "X_obs")
        ident = ob.vehicle if ob.vehicle >= 0 else j
        pose_o, half_o = _rows_cached(ob, float(dt))
        _mark(occupied, blocker, pose_s, half_s, pose_o, half_o + margin, ident, prune)
        if ob.parks:
            end = ob.path.poses[-1][None]
            half_end = np.array([[0.5 * ob.length + margin, 0.5 * ob.width + margin]])
            cols = np.zeros((1, n_cols), dtype=bool)
            who = np.full((1, n_cols), -1, dtype=np.int16)
            _mark(cols, who, pose_s, half_s, end, half_end, ident, prune)
            a0 = math.ceil(ob.t_end / dt - 1e-9)
            for rows in _row_chunks(n_rows, n_cols, deadline, a0):
                blocker[rows] = np.where((blocker[rows] < 0) & cols, ident, blocker[rows])
                occupied[rows] |= cols
            tail_blocker[cols[0] & ~tail] = ident
            tail |= cols[0]
    return XObsGrid(
        dt=float(dt),
        ds=float(ds),
        path_length=path.length,
        occupied=occupied,
        blocker=blocker,
        margin=float(margin),
        tail=tail,
        tail_blocker=tail_blocker,
        _cum=row_counts(occupied, deadline),
    )


def _row_chunks(n_rows: int, n_cols: int, deadline: float, first: int = 0) -> Iterator[slice]:
    """Slices of rows ``first`` .. ``n_rows - 1`` of at most ``CHUNK_CELLS`` cells each, with
    ``deadline`` checked before each (:func:`planners.result.check_deadline`)."""
    step = max(1, CHUNK_CELLS // max(n_cols, 1))
    for a0 in range(first, n_rows, step):
        check_deadline(deadline, "X_obs")
        yield slice(a0, min(a0 + step, n_rows))


def row_counts(occupied: NDArray[np.bool_], deadline: float = math.inf) -> NDArray[np.int32]:
    """(A, B + 1) running counts of ``occupied`` (A, B) along each row (column 0 is zero).

    Only rows that hold an occupied cell are summed (the others stay zero: most rows of a long
    path's grid are free), ``CHUNK_CELLS`` cells at a time, ``deadline`` checked before each.
    """
    n_rows, n_cols = occupied.shape
    cum = lazy_zeros((n_rows, n_cols + 1), np.int32)
    for rows in _row_chunks(n_rows, n_cols, deadline):
        block = occupied[rows]
        busy = np.flatnonzero(block.any(axis=1))
        if busy.size:
            cum[rows.start + busy, 1:] = np.cumsum(block[busy], axis=1, dtype=np.int32)
    return cum


def _mark(
    occupied: NDArray[np.bool_],
    blocker: NDArray[np.int16],
    pose_s: NDArray[np.float64],
    half_s: NDArray[np.float64],
    pose_o: NDArray[np.float64],
    half_o: NDArray[np.float64],
    ident: int,
    prune: bool = True,
) -> None:
    """Mark row k where the k-th obstacle footprint (pose_o, half_o) meets a path column.

    ``prune`` (default): skip the pair when the swept bounding boxes never meet, and find the
    near (row, column) pairs coarse-to-fine (:mod:`planners.xobs_kernels`); otherwise test
    every pair. Both mark the same cells.
    """
    rad_s = np.hypot(half_s[:, 0], half_s[:, 1])
    rad_o = np.hypot(half_o[:, 0], half_o[:, 1])
    if prune and _boxes_apart(pose_s, rad_s, pose_o, rad_o):
        return
    pairs = _near_pairs_pruned if prune else _near_pairs_dense
    for ia, ib in pairs(pose_s, rad_s, pose_o, rad_o):
        hit = rect_overlap(
            pose_s[ib, :2], pose_s[ib, 2], half_s[ib], pose_o[ia, :2], pose_o[ia, 2], half_o[ia]
        )
        ra, rb = ia[hit], ib[hit]
        fresh = ~occupied[ra, rb]
        blocker[ra[fresh], rb[fresh]] = ident
        occupied[ra, rb] = True


def _boxes_apart(
    pose_s: NDArray[np.float64],
    rad_s: NDArray[np.float64],
    pose_o: NDArray[np.float64],
    rad_o: NDArray[np.float64],
) -> bool:
    """Whether the bounding boxes of all the path's and all the obstacle's circles are apart."""
    lo_s, hi_s = (pose_s[:, :2] - rad_s[:, None]).min(0), (pose_s[:, :2] + rad_s[:, None]).max(0)
    lo_o, hi_o = (pose_o[:, :2] - rad_o[:, None]).min(0), (pose_o[:, :2] + rad_o[:, None]).max(0)
    return bool(np.any(hi_o < lo_s) or np.any(hi_s < lo_o))


def _near_pairs_dense(
    pose_s: NDArray[np.float64],
    rad_s: NDArray[np.float64],
    pose_o: NDArray[np.float64],
    rad_o: NDArray[np.float64],
) -> Iterator[tuple[NDArray[np.int64], NDArray[np.int64]]]:
    """Near (row, column) pairs by brute force, in chunks of rows."""
    rows_per_chunk = max(1, _CHUNK_PAIRS // pose_s.shape[0])
    for a0 in range(0, pose_o.shape[0], rows_per_chunk):
        a1 = min(a0 + rows_per_chunk, pose_o.shape[0])
        dx = pose_o[a0:a1, None, 0] - pose_s[None, :, 0]
        dy = pose_o[a0:a1, None, 1] - pose_s[None, :, 1]
        near = dx * dx + dy * dy <= (rad_o[a0:a1, None] + rad_s[None, :]) ** 2
        ia, ib = np.nonzero(near)
        if ia.size:
            yield ia + a0, ib


def _near_pairs_pruned(
    pose_s: NDArray[np.float64],
    rad_s: NDArray[np.float64],
    pose_o: NDArray[np.float64],
    rad_o: NDArray[np.float64],
) -> Iterator[tuple[NDArray[np.int64], NDArray[np.int64]]]:
    """The same pairs, coarse-to-fine (compiled)."""
    size = min(pose_o.shape[0] * pose_s.shape[0], 1 << 16)
    while True:
        ia, ib = np.empty(size, np.int64), np.empty(size, np.int64)
        m = near_pairs(
            np.ascontiguousarray(pose_o[:, :2]),
            rad_o,
            np.ascontiguousarray(pose_s[:, :2]),
            rad_s,
            _BLOCK,
            ia,
            ib,
        )
        if m >= 0:
            break
        size *= 4
    if m:
        yield ia[:m], ib[:m]
