"""Step-aside detours: a lower-priority car pulls over beside its path, waits, and goes on.

When VT proves that a car cannot be timed on its path (another car comes head-on through its
lane), the car may still get out of the way if there is room beside its path: a bay, an
alcove, a wider part of the road. :func:`detour_paths` finds such places and builds, for each,
a dynamically consistent path that follows the car's own path, shifts sideways into the place
and back, and goes on to the goal; VT then chooses the timing, which may stop the car in the
place while the other cars pass (``v_min = 0``).

1. **Pockets.** Along the path (every ``POCKET_STEP`` [m]) and on both sides, the least
   lateral offset ``d`` (steps of ``OFFSET_STEP`` up to ``MAX_OFFSET`` [m]) at which the car,
   parallel to its path, is valid in the planning space (static margin) and its footprint,
   grown by ``clearance`` [m], overlaps no pose of the *other* cars' paths that drive against
   or across it (headings more than 60 degrees apart; cars going the same way are left to
   VT), where the car on its path itself does not (there VT can already wait); the pocket
   then lies up to ``DEPTH`` [m] deeper where the room goes on (a tracked detour falls short
   of its reference in a short pocket, and VT needs it clear for a while). Pockets the car
   reaches at its nominal speed ``SLACK`` [s] before an opposing car comes within ``REACH``
   [m] come first, farthest along the path first (a car behind may need the room behind it);
   they are spread along the path (at least ``SPREAD`` [m] apart). DSBP's step-aside mode
   tries the others (``in_time_only=False``) only as its last resort.
2. **Reference.** The own path, resampled every 0.5 m, shifted by ``d b(s)`` along its left
   normal, where the bump ``b`` is 1 over a hold length around the pocket and rises and
   falls as a half cosine over a ramp length (``SHAPES``: gentle ramps need long pockets,
   short pockets such as alcoves need steep ramps; pure pursuit rounds the corners).
3. **Tracking.** Every reference is followed by pure pursuit with the planning space's
   propagator (``propagate_while_valid``, one planner step at a time, all references in one
   batch), at the car's nominal speed; a member stops when its motion becomes invalid, and
   succeeds when it enters the goal disc where it may end (``PlanningProblem.end_allowed``)
   and one of its poses clears the opposing and crossing paths. The detours are returned
   one per pocket first (in pocket order), then the other shapes.

Deterministic: the pockets and ramps are a fixed function of the path and the other paths.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from planners.problem import PlanningProblem
from planners.result import PlannerStatus, PlanResult, PlanStats, Tree
from planners.space import PlanningSpace
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory
from planners.xobs import rect_overlap

POCKET_STEP = 1.0  # spacing of the pocket candidates along the path [m]
OFFSET_STEP = 0.25  # lateral offset step [m]
MAX_OFFSET = 9.0  # largest lateral offset tried [m]
SLACK = 1.0  # time to spare for braking into a pocket [s]
REACH = 7.0  # an opposing car this near a pocket [m] must come after the car is in it
SPREAD = 1.5  # least distance between two chosen pockets along the path [m]
# (half length of the fully shifted part, ramp length) [m] of the detours tried per pocket:
# short pockets (alcoves) need steep ramps, steep ramps need a short hold
SHAPES = ((0.5, 3.5), (1.0, 4.0), (1.0, 5.0), (1.5, 6.0), (2.5, 8.0), (2.5, 12.0))
DEPTH = 1.0  # a pocket lies up to this much [m] deeper than the least clear offset (room
# permitting)
POCKET_SLACK = 0.6  # extra clearance of the pockets over the tracked detours [m]
_REF_DS = 0.5  # reference resampling [m]
_CROSS_COS = 0.5  # other-path poses with cos(heading difference) below this count


def _resample(path: Trajectory, ds: float = _REF_DS) -> NDArray[np.float64]:
    """Poses (M, 3) every ``ds`` [m] of arc length, the last one at the end."""
    n = max(2, math.ceil(path.length / ds) + 1)
    return path.pose_at_s(np.linspace(0.0, path.length, n))


def _others(timed: Sequence[TimedTrajectory]) -> NDArray[np.float64]:
    """(K, 5) poses (x, y, theta, half length, half width) along the other cars' paths."""
    rows = [
        np.column_stack(
            [
                _resample(tt.path, 1.0),
                np.full(
                    (max(2, math.ceil(tt.path.length) + 1), 2), (0.5 * tt.length, 0.5 * tt.width)
                ),
            ]
        )
        for tt in timed
    ]
    return np.concatenate(rows) if rows else np.zeros((0, 5))


def find_pockets(
    space: PlanningSpace,
    path: Trajectory,
    timed: Sequence[TimedTrajectory],
    clearance: float,
    max_pockets: int,
    in_time_only: bool = False,
) -> list[tuple[float, float]]:
    """Up to ``max_pockets`` (s [m], signed offset [m]) places beside ``path`` (see above);
    ``in_time_only``: only those the car reaches in time."""
    if path.length < 2.0 * POCKET_STEP:
        return []
    s = np.arange(POCKET_STEP, path.length - POCKET_STEP, POCKET_STEP)
    base = path.pose_at_s(s)  # (S, 3)
    normal = np.column_stack([-np.sin(base[:, 2]), np.cos(base[:, 2])])
    offsets = np.arange(OFFSET_STEP, MAX_OFFSET + 1e-9, OFFSET_STEP)
    others = _others(timed)
    half = np.array([0.5 * space.params.length, 0.5 * space.params.width]) + clearance
    found: list[tuple[bool, float, float]] = []  # (too late, s, d)
    passes = _passes(timed)
    speed = max(float(path.states[0, 3]), 1e-3)
    for side in (1.0, -1.0):
        d = side * offsets  # (D,)
        pts = base[:, None, :2] + d[None, :, None] * normal[:, None, :]  # (S, D, 2)
        poses = np.concatenate(
            [pts, np.broadcast_to(base[:, None, 2:3], (*pts.shape[:2], 1))], axis=2
        )
        ok = space.is_valid(poses)  # (S, D)
        for i in np.flatnonzero(ok.any(axis=1)):
            if _clear_of(base[i], half, others):  # room on the path itself: VT waits there
                continue
            for j in np.flatnonzero(ok[i]):
                if _clear_of(poses[i, j], half, others):
                    late = _first_pass(passes, poses[i, j]) <= s[i] / speed + SLACK
                    k = _deeper(ok[i], j)
                    found.append((bool(late), float(s[i]), float(d[k])))
                    break
    found.sort(key=lambda f: (f[0], -f[1]))  # in time first, then farthest along
    chosen: list[tuple[float, float]] = []
    for late, s_i, d_i in found:
        if late and in_time_only:
            break
        if all(abs(s_i - c) >= SPREAD or np.sign(d_i) != np.sign(e) for c, e in chosen):
            chosen.append((s_i, d_i))
        if len(chosen) >= max_pockets:
            break
    return chosen


def _deeper(ok: NDArray[np.bool_], j: int) -> int:
    """The offset index up to ``DEPTH`` [m] beyond ``j`` to which ``ok`` stays true from ``j``
    (a tracked detour falls short of its reference in a short pocket: the extra depth keeps
    it clear of the opposing car for longer)."""
    k = j
    while k + 1 < ok.size and k + 1 - j <= round(DEPTH / OFFSET_STEP) and ok[k + 1]:
        k += 1
    return k


def _passes(timed: Sequence[TimedTrajectory], dt: float = 0.2) -> NDArray[np.float64]:
    """(K, 4) samples (t, x, y, theta) of the other cars every ``dt`` [s]."""
    rows = []
    for tt in timed:
        t = np.arange(0.0, tt.t_end + dt, dt)
        rows.append(np.column_stack([t, tt.pose_at(t)]))
    return np.concatenate(rows) if rows else np.zeros((0, 4))


def _first_pass(passes: NDArray[np.float64], pose: NDArray[np.float64]) -> float:
    """First time [s] an opposing or crossing car comes within ``REACH`` [m] of ``pose``."""
    near = (np.hypot(passes[:, 1] - pose[0], passes[:, 2] - pose[1]) < REACH) & (
        np.cos(passes[:, 3] - pose[2]) < _CROSS_COS
    )
    return float(passes[near, 0].min()) if near.any() else math.inf


def _clear_of(
    pose: NDArray[np.float64], half: NDArray[np.float64], others: NDArray[np.float64]
) -> bool:
    """True if the grown footprint at ``pose`` misses every opposing or crossing pose."""
    if others.shape[0] == 0:
        return True
    cross = np.cos(others[:, 2] - pose[2]) < _CROSS_COS
    o = others[cross]
    if o.shape[0] == 0:
        return True
    k = o.shape[0]
    hit = rect_overlap(
        np.tile(pose[:2], (k, 1)),
        np.full(k, pose[2]),
        np.tile(half, (k, 1)),
        o[:, :2],
        o[:, 2],
        o[:, 3:5],
    )
    return not bool(hit.any())


def _reference(
    ref: NDArray[np.float64],
    s_ref: NDArray[np.float64],
    s0: float,
    d: float,
    hold: float,
    ramp: float,
) -> NDArray[np.float64]:
    """(M, 2) reference positions: ``ref`` shifted by ``d b(s)`` along its left normal."""
    u = np.abs(s_ref - s0) - hold
    bump = np.where(u <= 0.0, 1.0, np.where(u >= ramp, 0.0, 0.5 * (1.0 + np.cos(np.pi * u / ramp))))
    normal = np.column_stack([-np.sin(ref[:, 2]), np.cos(ref[:, 2])])
    return ref[:, :2] + (d * bump)[:, None] * normal


def detour_paths(
    space: PlanningSpace,
    problem: PlanningProblem,
    path: Trajectory,
    timed: Sequence[TimedTrajectory],
    clearance: float,
    max_pockets: int = 6,
    deadline: float = math.inf,
    in_time_only: bool = False,
) -> list[PlanResult]:
    """Tracked detour paths (EXACT results) through the pockets beside ``path``, best first.

    Pockets are looked for with ``clearance + POCKET_SLACK`` [m]; a tracked detour is kept
    only if one of its poses clears the opposing and crossing paths by ``clearance`` [m].
    """
    pockets = find_pockets(space, path, timed, clearance + POCKET_SLACK, max_pockets, in_time_only)
    if not pockets:
        return []
    ref = _resample(path)
    s_ref = np.linspace(0.0, path.length, ref.shape[0])
    keys = [(s0, d, hold, ramp) for s0, d in pockets for hold, ramp in SHAPES]
    refs = [_reference(ref, s_ref, *key) for key in keys]
    tracked = track(space, problem, refs, deadline)
    others = _others(timed)
    half = np.array([0.5 * space.params.length, 0.5 * space.params.width]) + clearance
    ranked = []  # (shape index, pocket index): one detour per pocket first, then the next
    for k, ((s0, d, _, ramp), traj) in enumerate(zip(keys, tracked, strict=True)):
        if traj is not None and any(_clear_of(q, half, others) for q in traj.poses):
            ranked.append(
                (
                    k % len(SHAPES),
                    k // len(SHAPES),
                    PlanResult(
                        PlannerStatus.EXACT,
                        traj,
                        Tree.empty(),
                        PlanStats(0, 0, 0.0),
                        f"step-aside detour: {d:+.2f} m beside s = {s0:.1f} m, ramps of {ramp:g} m",
                    ),
                )
            )
    ranked.sort(key=lambda item: item[:2])
    return [res for _, _, res in ranked]


def track(
    space: PlanningSpace,
    problem: PlanningProblem,
    refs: list[NDArray[np.float64]],
    deadline: float = math.inf,
    dt: float = 0.1,
) -> list[Trajectory | None]:
    """Follow each reference polyline (M_i, 2) from ``problem.start`` by pure pursuit.

    All members advance one planner step ``dt`` [s] per propagation call; a member ends in the
    goal disc (where ``problem.end_allowed``) or fails (invalid motion, no progress).
    """
    r = len(refs)
    v = problem.speed
    look = max(2.5, 0.4 * v)
    p = space.params
    n_sub = space.substeps("rk4", v, dt)
    x = np.tile(problem.start, (r, 1))
    hist = [[problem.start.copy()] for _ in range(r)]
    steer: list[list[float]] = [[] for _ in range(r)]
    idx = np.zeros(r, dtype=np.int64)
    alive = np.ones(r, dtype=bool)
    done = np.zeros(r, dtype=bool)
    n_max = int(3 * max(len(rf) for rf in refs) * _REF_DS / max(v * dt, 1e-6)) + 20

    def end_ok(states: NDArray[np.float64]) -> NDArray[np.bool_]:
        return problem.end_allowed(states, p.length, p.width)

    for _ in range(n_max):
        run = np.flatnonzero(alive & ~done)
        if run.size == 0 or time_up(deadline):
            break
        targets = np.empty((run.size, 2))
        for k, m in enumerate(run):
            targets[k], idx[m] = _target(refs[m], idx[m], x[m], look)
        ext = space.propagate_while_valid(
            x[run],
            targets,
            np.ones(run.size, dtype=np.int64),
            dt=dt,
            lookahead=look,
            n_sub=n_sub,
            goal=problem.goal,
            goal_radius=problem.goal_radius,
            end_allowed=end_ok,
        )
        for k, m in enumerate(run):
            if not ext.ok[k] or ext.n_used[k] < 1:
                alive[m] = False
                continue
            x[m] = ext.traj[1, k]
            hist[m].append(x[m].copy())
            steer[m].append(float(ext.steer[0, k]))
            done[m] = ext.goal_step[k] >= 1
    out: list[Trajectory | None] = []
    for m in range(r):
        if not done[m]:
            out.append(None)
            continue
        states = np.array(hist[m])
        st = np.array([*steer[m], steer[m][-1]])
        out.append(Trajectory(np.arange(states.shape[0]) * dt, states, st))
    return out


def _target(
    ref: NDArray[np.float64], i: int, state: NDArray[np.float64], look: float
) -> tuple[NDArray[np.float64], int]:
    """The look-ahead point of ``ref`` from ``state`` and the updated nearest index."""
    hi = min(ref.shape[0], i + 40)
    d = np.hypot(ref[i:hi, 0] - state[0], ref[i:hi, 1] - state[1])
    i = i + int(np.argmin(d))
    j = min(ref.shape[0] - 1, i + max(1, int(look / _REF_DS)))
    return ref[j], i


def time_up(deadline: float) -> bool:
    """True once ``time.perf_counter()`` has passed ``deadline``."""
    return time.perf_counter() >= deadline
