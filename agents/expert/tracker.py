"""Batched trajectory tracking: steer on the planned path, speed on the VT timing s(t).

``TrackingReference`` stacks the timed trajectories of several cars into padded arrays (path
samples, arc length, heading, curvature; timing knots), so that every query below runs for all
tracked cars at once with no Python loop over the cars.

``PathTracker`` keeps each car's progress index along its path and computes, for the cars'
true states ``(X, Y, theta, v_x, v_y, r)``:

* the projection on the path: arc length ``s`` [m], signed cross-track error ``e`` [m]
  (positive: the car is left of the path) and heading error [rad] (car minus path);
* the steering command, either

  - pure pursuit: the target is the path point ``lookahead = max(lookahead_min,
    lookahead_time * v)`` metres of arc ahead of the projection, the arc through it has
    curvature ``kappa = 2 sin(alpha) / d``; or
  - Stanley with curvature feed-forward: ``kappa_path(s + v * preview) - (heading error +
    atan(gain * e_front / (v + 1))) / L``;

  both computed from the state predicted ``steer_preview`` seconds ahead (constant speed and
  yaw rate), which offsets the lag of the env's steer-rate limit, and turned into an angle by
  the steady-state bicycle law ``delta = atan(kappa L) + K_us v^2 kappa``;
* the speed command ``v_ref(t + speed_preview) + progress_gain * (s_ref(t) - s)``: the VT
  profile plus feedback on the progress along the path.

Each path is extended past its end by a straight line along its last heading (backwards if
it ends in reverse), so that the look-ahead and the projection stay defined until the car
enters its goal disc.

Reverse (paths with cusps, :mod:`planners.gears`). A path is cut at its cusps into gear runs.
The run being tracked is the one that holds the timing's ``s_ref(t)`` (the timing stops at
each cusp, so the switch happens at standstill); the projection is searched within that run
and the look-ahead target does not pass its end, so a car never skips to the run that comes
back past it. In a reverse run the speed command is negative (``-max_reverse_speed`` at
most) and the steering is pure pursuit backwards: the heading error is taken from the
direction of motion ``theta + pi`` and the kinematic bicycle needs ``delta = -atan(kappa L)``
(Stanley steering is used forward only; reverse runs are tracked by pure pursuit).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dsbp_env._util.types import BoolArray, FloatArray, IntArray
from planners.steer import wrap_angle
from planners.timed_trajectory import TimedTrajectory

_EXTENSION = 40.0  # straight extension past the path end [m]
_EXT_STEP = 1.0  # sample spacing of the extension [m]
_WINDOW_BACK = 3  # segments behind the last projection searched
_WINDOW_AHEAD = 40  # segments ahead of the last projection searched


def row_searchsorted(grid: FloatArray, q: FloatArray, counts: IntArray) -> IntArray:
    """Per row ``i``, the segment ``k`` in ``0 .. counts[i] - 2`` with ``grid[i, k] <= q[i]``.

    ``grid`` (n, m) is non-decreasing along each row over its first ``counts[i]`` entries (the
    rest is padding that repeats the last value); ``q`` (n,) is clipped to each row's range.
    """
    n, m = grid.shape
    lo = float(grid.min())
    span = float(grid.max()) - lo + 1.0
    off = np.arange(n) * span
    flat = (grid - lo + off[:, None]).ravel()
    last = grid[np.arange(n), counts - 1]
    qc = np.clip(q, grid[:, 0], last) - lo + off
    k = np.searchsorted(flat, qc, side="right") - 1 - np.arange(n) * m
    return np.clip(k, 0, np.maximum(counts - 2, 0))


@dataclass(frozen=True)
class TrackingReference:
    """Padded per-car path and timing arrays of ``n`` timed trajectories (see module doc)."""

    points: FloatArray  # (n, M, 2) path samples [m], extension included
    heading: FloatArray  # (n, M) unwrapped body heading [rad]
    arc: FloatArray  # (n, M) arc length [m]
    curvature: FloatArray  # (n, M) heading change per metre [1/m]
    n_points: IntArray  # (n,) real samples per row (extension included)
    length: FloatArray  # (n,) planned path length L [m] (extension excluded)
    t_knots: FloatArray  # (n, K) timing knots [s]
    s_knots: FloatArray  # (n, K) arc length at the knots [m]
    v_knots: FloatArray  # (n, K) speed at the knots [m/s]
    n_knots: IntArray  # (n,) real knots per row
    t_end: FloatArray  # (n,) end of each timing [s]
    run_start: FloatArray  # (n, G) arc length where each gear run starts [m] (padded: inf)
    run_end: FloatArray  # (n, G) arc length where it ends [m] (the last run: inf)
    run_gear: IntArray  # (n, G) +1 forward, -1 reverse
    run_first: IntArray  # (n, G) first segment of each run
    run_last: IntArray  # (n, G) last segment of each run
    n_runs: IntArray  # (n,) real runs per row

    @classmethod
    def from_trajectories(cls, trajectories: Sequence[TimedTrajectory]) -> TrackingReference:
        """Stack ``trajectories`` (one per tracked car, at least one)."""
        if not trajectories:
            raise ValueError("TrackingReference needs at least one timed trajectory")
        rows = [_path_row(tt) for tt in trajectories]
        m = max(r[0].shape[0] for r in rows)
        k = max(tt.t_knots.size for tt in trajectories)
        n = len(rows)
        points = np.zeros((n, m, 2))
        heading, arc, curv = np.zeros((n, m)), np.zeros((n, m)), np.zeros((n, m))
        tk, sk, vk = np.zeros((n, k)), np.zeros((n, k)), np.zeros((n, k))
        n_points = np.zeros(n, np.int64)
        n_knots = np.zeros(n, np.int64)
        for i, ((p, h, a, c, _), tt) in enumerate(zip(rows, trajectories, strict=True)):
            j = p.shape[0]
            points[i, :j], points[i, j:] = p, p[-1]
            heading[i, :j], heading[i, j:] = h, h[-1]
            arc[i, :j], arc[i, j:] = a, a[-1]
            curv[i, :j] = c
            n_points[i] = j
            kk = tt.t_knots.size
            t = tt.t_knots if kk > 1 else np.array([0.0, max(tt.t_end, 1e-6)])
            s = tt.s_knots if kk > 1 else np.repeat(tt.s_knots, 2)
            v = tt.v_knots if kk > 1 else np.repeat(tt.v_knots, 2)
            kk = t.size
            if kk > k:
                tk, sk, vk = (np.pad(x, ((0, 0), (0, kk - k)), mode="edge") for x in (tk, sk, vk))
                k = kk
            tk[i, :kk], tk[i, kk:] = t, t[-1]
            sk[i, :kk], sk[i, kk:] = s, s[-1]
            vk[i, :kk], vk[i, kk:] = v, v[-1]
            n_knots[i] = kk
        length = np.array([tt.path_length for tt in trajectories])
        t_end = np.array([tt.t_end for tt in trajectories])
        runs = _stack_runs([_runs(gears, a) for (_, _, a, _, gears) in rows])
        return cls(points, heading, arc, curv, n_points, length, tk, sk, vk, n_knots, t_end, *runs)

    @property
    def n(self) -> int:
        """Number of tracked cars."""
        return int(self.points.shape[0])

    def timing(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(s_ref, v_ref)`` (n,) at plan times ``t`` (n,) [s] (clipped to [0, t_end])."""
        rows = np.arange(self.n)
        tc = np.clip(t, 0.0, self.t_end)
        k = row_searchsorted(self.t_knots, tc, self.n_knots)
        t0, t1 = self.t_knots[rows, k], self.t_knots[rows, k + 1]
        s0, v0, v1 = self.s_knots[rows, k], self.v_knots[rows, k], self.v_knots[rows, k + 1]
        dt = np.maximum(t1 - t0, 1e-12)
        tau = np.clip(tc - t0, 0.0, dt)
        acc = (v1 - v0) / dt
        s = np.minimum(s0 + v0 * tau + 0.5 * acc * tau * tau, self.length)
        return s, v0 + acc * tau

    def run_of(self, s: FloatArray) -> IntArray:
        """Index (n,) of the gear run that holds arc length ``s`` (n,) [m]."""
        rows = np.arange(self.n)
        start = np.where(np.isfinite(self.run_start), self.run_start, np.inf)
        k = np.sum(start[rows] <= s[:, None] + 1e-9, axis=1) - 1
        return np.clip(k, 0, self.n_runs - 1)

    def at_arc(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Points (n, 2), headings (n,) and curvatures (n,) at arc lengths ``s`` (n,) [m]."""
        rows = np.arange(self.n)
        k = row_searchsorted(self.arc, s, self.n_points)
        a0, a1 = self.arc[rows, k], self.arc[rows, k + 1]
        w = np.clip((s - a0) / np.maximum(a1 - a0, 1e-12), 0.0, 1.0)
        p = self.points[rows, k] + w[:, None] * (self.points[rows, k + 1] - self.points[rows, k])
        h = self.heading[rows, k] + w * (self.heading[rows, k + 1] - self.heading[rows, k])
        c = self.curvature[rows, k] + w * (self.curvature[rows, k + 1] - self.curvature[rows, k])
        return p, h, c


def _path_row(
    tt: TimedTrajectory,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, IntArray]:
    """Points, unwrapped headings, arc lengths, curvatures and segment gears of one path plus
    its extension."""
    st = tt.path.states
    p = st[:, :2]
    seg = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))
    keep = np.concatenate([[True], seg > 1e-9])  # drop repeated samples (a waiting start)
    p, st = p[keep], st[keep]
    h = np.unwrap(st[:, 2])
    v = np.maximum(np.abs(st[:, 3]), 1e-3)
    c = st[:, 5] / v  # yaw rate / speed = d theta / d s on the planner's constant-speed path
    gears = np.where(st[1:, 3] < 0.0, -1, 1).astype(np.int64)  # segment k: the gear of k + 1
    last = int(gears[-1]) if gears.size else 1
    m_ext = round(_EXTENSION / _EXT_STEP)
    d = _EXT_STEP * np.arange(1, m_ext + 1) * last
    ext = p[-1] + d[:, None] * np.array([np.cos(h[-1]), np.sin(h[-1])])
    p = np.vstack([p, ext])
    h = np.concatenate([h, np.full(m_ext, h[-1])])
    c = np.concatenate([c, np.zeros(m_ext)])
    gears = np.concatenate([gears, np.full(m_ext, last)])
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])))])
    return p, h, arc, c, gears


def _runs(
    gears: IntArray, arc: FloatArray
) -> tuple[FloatArray, FloatArray, IntArray, IntArray, IntArray]:
    """Start / end arc lengths, gear, first and last segment of each gear run of one row."""
    change = np.flatnonzero(gears[1:] != gears[:-1]) + 1
    first = np.concatenate([[0], change]).astype(np.int64)
    last = np.concatenate([change - 1, [gears.size - 1]]).astype(np.int64)
    end = arc[last + 1].astype(np.float64)
    end[-1] = np.inf
    return arc[first].astype(np.float64), end, gears[first], first, last


def _stack_runs(
    per_row: list[tuple[FloatArray, FloatArray, IntArray, IntArray, IntArray]],
) -> tuple[FloatArray, FloatArray, IntArray, IntArray, IntArray, IntArray]:
    """The rows' runs, padded to the most runs (start inf, the last run repeated)."""
    g = max(r[0].size for r in per_row)
    n = len(per_row)
    start, end = np.full((n, g), np.inf), np.full((n, g), np.inf)
    gear, first, last = (np.zeros((n, g), np.int64) for _ in range(3))
    counts = np.zeros(n, np.int64)
    for i, (a, b, ge, f, la) in enumerate(per_row):
        k = a.size
        start[i, :k], end[i, :k] = a, b
        gear[i, :k], gear[i, k:] = ge, ge[-1]
        first[i, :k], first[i, k:] = f, f[-1]
        last[i, :k], last[i, k:] = la, la[-1]
        counts[i] = k
    return start, end, gear, first, last, counts


@dataclass(frozen=True)
class TrackingErrors:
    """Where the cars are relative to their plans (all arrays (n,))."""

    s: FloatArray  # arc length of the projection on the path [m]
    cross_track: FloatArray  # signed lateral offset from the path (left > 0) [m]
    heading: FloatArray  # car heading minus path heading, wrapped [rad]
    progress: FloatArray  # s - s_ref(t) (> 0: ahead of the timing) [m]
    s_ref: FloatArray  # planned arc length now [m]
    v_ref: FloatArray  # planned speed now [m/s]


class PathTracker:
    """Steering and speed commands that track a ``TrackingReference`` (see module docstring).

    Args:
        reference: the stacked plans of the tracked cars.
        wheelbase: L [m] per car (n,); understeer: K_us [rad s^2 / m] per car (n,);
        lf: centre of gravity to front axle [m] per car (n,) (Stanley's reference point).
        max_steer: |delta| limit [rad] per car (n,); max_speed: speed limit [m/s] per car (n,);
        max_reverse_speed: reverse speed limit [m/s] per car (n,) (None: no reverse).
        steering: ``"pure_pursuit"`` or ``"stanley"``; the remaining arguments are the
            ``ExpertConfig`` fields of the same names.
    """

    def __init__(
        self,
        reference: TrackingReference,
        *,
        wheelbase: FloatArray,
        understeer: FloatArray,
        lf: FloatArray,
        max_steer: FloatArray,
        max_speed: FloatArray,
        max_reverse_speed: FloatArray | None = None,
        steering: str = "pure_pursuit",
        lookahead_time: float = 0.5,
        lookahead_min: float = 3.0,
        stanley_gain: float = 1.5,
        steer_preview: float = 0.25,
        progress_gain: float = 1.0,
        speed_preview: float = 0.1,
        end_speed: float = 5.0,
    ) -> None:
        self.ref = reference
        self.wheelbase = np.asarray(wheelbase, dtype=np.float64)
        self.understeer = np.asarray(understeer, dtype=np.float64)
        self.lf = np.asarray(lf, dtype=np.float64)
        self.max_steer = np.asarray(max_steer, dtype=np.float64)
        self.max_speed = np.asarray(max_speed, dtype=np.float64)
        self.max_reverse_speed = (
            np.zeros_like(self.max_speed)
            if max_reverse_speed is None
            else np.asarray(max_reverse_speed, dtype=np.float64)
        )
        self.steering = steering
        self.lookahead_time = lookahead_time
        self.lookahead_min = lookahead_min
        self.stanley_gain = stanley_gain
        self.steer_preview = steer_preview
        self.progress_gain = progress_gain
        self.speed_preview = speed_preview
        self.end_speed = end_speed
        self.segment = np.zeros(reference.n, dtype=np.int64)  # last projection segment per car
        self.run = np.zeros(reference.n, dtype=np.int64)  # gear run being tracked per car

    def copy(self) -> PathTracker:
        """An independent tracker in the same state (same reference, own progress indices)."""
        new = object.__new__(PathTracker)
        new.__dict__.update(self.__dict__)
        new.segment = self.segment.copy()
        new.run = self.run.copy()
        return new

    # ------------------------------------------------------------------ geometry
    def project(self, rows: IntArray, xy: FloatArray) -> tuple[FloatArray, FloatArray, IntArray]:
        """Arc length (m,) and signed cross-track error (m,) of points ``xy`` (m, 2) of cars
        ``rows``, searched in a window around each car's last projection; also the segments."""
        ref = self.ref
        win = np.arange(-_WINDOW_BACK, _WINDOW_AHEAD)
        run = self.run[rows]
        lo = ref.run_first[rows, run]
        hi = np.minimum(ref.run_last[rows, run], np.maximum(ref.n_points[rows] - 2, 0))
        base = np.clip(self.segment[rows], lo, hi)
        idx = np.clip(base[:, None] + win[None, :], lo[:, None], hi[:, None])  # (m, W)
        a = ref.points[rows[:, None], idx]  # (m, W, 2)
        b = ref.points[rows[:, None], idx + 1]
        ab = b - a
        ap = xy[:, None, :] - a
        l2 = np.maximum(np.einsum("mwk,mwk->mw", ab, ab), 1e-12)
        u = np.clip(np.einsum("mwk,mwk->mw", ap, ab) / l2, 0.0, 1.0)
        d = ap - u[..., None] * ab
        j = np.argmin(np.einsum("mwk,mwk->mw", d, d), axis=1)
        r = np.arange(rows.size)
        seg = idx[r, j]
        abj, apj = ab[r, j], ap[r, j]
        s = ref.arc[rows, seg] + u[r, j] * np.sqrt(l2[r, j])
        cross = (abj[:, 0] * apj[:, 1] - abj[:, 1] * apj[:, 0]) / np.sqrt(l2[r, j])
        return s, cross, seg

    def errors(self, states: FloatArray, t: FloatArray) -> TrackingErrors:
        """Tracking errors of all tracked cars (states (n, 6), plan times t (n,) [s]); updates
        the progress indices."""
        rows = np.arange(self.ref.n)
        s_ref, v_ref = self.ref.timing(t)
        self.run = np.maximum(self.run, self.ref.run_of(s_ref))  # switch runs at a cusp
        s, cross, seg = self.project(rows, states[:, :2])
        self.segment = seg
        _, h, _ = self.ref.at_arc(s)
        heading = wrap_angle(states[:, 2] - h)
        return TrackingErrors(s, cross, heading, s - s_ref, s_ref, v_ref)

    # ------------------------------------------------------------------ commands
    def commands(
        self, states: FloatArray, t: FloatArray, errors: TrackingErrors
    ) -> tuple[FloatArray, FloatArray]:
        """Steer [rad] and speed [m/s] commands (n,) for states (n, 6) at plan times t (n,)."""
        steer = self._steer(states, errors)
        _, v_ahead = self.ref.timing(t + self.speed_preview)
        speed = v_ahead + self.progress_gain * (errors.s_ref - errors.s)
        late = t > self.ref.t_end
        speed = np.where(late, np.maximum(speed, self.end_speed), speed)
        back = self._gear() < 0
        speed = np.where(
            back, -np.clip(speed, 0.0, self.max_reverse_speed), np.clip(speed, 0.0, self.max_speed)
        )
        return steer, speed

    def _gear(self) -> IntArray:
        """The gear (n,) of each car's tracked run (+1 forward, -1 reverse)."""
        return self.ref.run_gear[np.arange(self.ref.n), self.run]

    def _steer(self, states: FloatArray, errors: TrackingErrors) -> FloatArray:
        back = self._gear() < 0
        v_signed = np.where(back, np.minimum(states[:, 3], 0.0), np.maximum(states[:, 3], 0.0))
        v = np.abs(v_signed)
        tau = self.steer_preview
        th = states[:, 2] + states[:, 5] * tau  # predicted heading and position
        mid = states[:, 2] + 0.5 * states[:, 5] * tau
        step = (v_signed * tau)[:, None] * np.column_stack((np.cos(mid), np.sin(mid)))
        xy = states[:, :2] + step
        if self.steering == "pure_pursuit":
            delta = self._pursuit(xy, th, errors.s + v * tau, v, back)
        else:
            delta = self._stanley(xy, th, v)
            if back.any():
                delta = np.where(back, self._pursuit(xy, th, errors.s + v * tau, v, back), delta)
        return np.clip(delta, -self.max_steer, self.max_steer)

    def _pursuit(
        self, xy: FloatArray, th: FloatArray, s_pred: FloatArray, v: FloatArray, back: BoolArray
    ) -> FloatArray:
        """Pure pursuit from the predicted poses, backwards for the ``back`` cars, toward a
        target that stays within the tracked gear run."""
        rows = np.arange(self.ref.n)
        big_l = self.wheelbase
        ld = np.maximum(self.lookahead_min, self.lookahead_time * v)
        run_end = self.ref.run_end[rows, self.run]
        target, _, _ = self.ref.at_arc(np.minimum(s_pred + ld, run_end))
        dx, dy = target[:, 0] - xy[:, 0], target[:, 1] - xy[:, 1]
        dist = np.maximum(np.hypot(dx, dy), 1e-6)
        alpha = wrap_angle(np.arctan2(dy, dx) - th - np.where(back, np.pi, 0.0))
        alpha = np.clip(alpha, -0.5 * np.pi, 0.5 * np.pi)
        kappa = 2.0 * np.sin(alpha) / dist
        return np.where(
            back,
            -np.arctan(kappa * big_l),
            np.arctan(kappa * big_l) + self.understeer * v * v * kappa,
        )

    def _stanley(self, xy: FloatArray, th: FloatArray, v: FloatArray) -> FloatArray:
        """Stanley at the front axle of the predicted pose, with curvature feed-forward."""
        rows = np.arange(self.ref.n)
        big_l = self.wheelbase
        front = xy + self.lf[:, None] * np.column_stack((np.cos(th), np.sin(th)))
        s_f, e_f, _ = self.project(rows, front)
        _, h_f, k_f = self.ref.at_arc(s_f)
        e_h = wrap_angle(th - h_f)
        correction = e_h + np.arctan(self.stanley_gain * e_f / (v + 1.0))
        kappa = k_f - np.tan(np.clip(correction, -1.2, 1.2)) / big_l
        return np.arctan(kappa * big_l) + self.understeer * v * v * kappa
