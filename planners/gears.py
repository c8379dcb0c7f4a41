"""Gears of a planned path: forward and reverse segments, cusps, and what they ask of a timing.

A path planned with the reverse gear (``VehicleParams.max_reverse_speed > 0``) holds
``v_x = +v`` (forward) or ``v_x = -v_rev`` (reverse) on each step. The motion from sample ``k``
to ``k + 1`` is in the gear of sample ``k + 1`` (``segment_gears``); a cusp is a sample
where the gear changes (the car stops there, at its pose, and sets off the other way), or the
start when the path begins in reverse (it is then timed from rest). Every timing of such a
path keeps the arc-length speed ``ds/dt >= 0``; the gears say which way the car moves along
it, and limit that speed:

* on reverse segments to ``max_reverse_speed``;
* at every cusp to (almost) standstill: the stop-and-go profile of :func:`stop_and_go_knots`
  stops exactly; the VT lattice (:mod:`planners.timing_lattice`) crosses a cusp at most at its
  slowest speed level (``a_max * step``, 0.6 m/s by default).

A path without reverse samples has no cusps and no limits: nothing changes for it.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from planners.trajectory import Trajectory

FloatArray = NDArray[np.float64]


def segment_gears(path: Trajectory) -> NDArray[np.int64]:
    """``(M - 1,)`` gear of each path step (+1 forward, -1 reverse): the sign of the next
    sample's ``v_x``."""
    vx = path.states[1:, 3]
    return np.where(vx < 0.0, -1, 1).astype(np.int64)


def has_reverse(path: Trajectory) -> bool:
    """Whether some step of ``path`` is driven in reverse."""
    return bool(len(path) > 1 and np.any(path.states[1:, 3] < 0.0))


def cusps(path: Trajectory) -> FloatArray:
    """Arc lengths [m] of the cusps: samples where the gear changes, and 0 when the path
    starts in reverse."""
    if len(path) < 2:
        return np.zeros(0)
    g = segment_gears(path)
    first = path.states[0, 3] >= 0.0 and g[0] < 0  # a reverse start
    change = np.flatnonzero(g[1:] != g[:-1]) + 1  # sample index of each gear change
    idx = np.concatenate([[0], change]) if first else change
    return path.arc_length[idx].astype(np.float64)


def starts_in_reverse(path: Trajectory) -> bool:
    """Whether the first step of ``path`` is in reverse (it is then timed from rest)."""
    return bool(len(path) > 1 and path.states[1, 3] < 0.0)


def speed_caps(path: Trajectory, reverse_speed: float | None = None) -> FloatArray:
    """``(K, 3)`` rows ``(s_lo, s_hi, cap)`` [m, m, m/s]: each reverse run of ``path`` at most
    ``reverse_speed`` (default: the path's own reverse ``|v_x|``), each cusp (``s_lo = s_hi``)
    at ``cap = 0`` (standstill)."""
    if not has_reverse(path):
        return np.zeros((0, 3))
    if reverse_speed is None:
        reverse_speed = float(-path.states[:, 3].min())
    arc = path.arc_length
    g = segment_gears(path)
    rows = []
    k = 0
    while k < g.size:
        j = k
        while j + 1 < g.size and g[j + 1] == g[k]:
            j += 1
        if g[k] < 0:
            rows.append((arc[k], arc[j + 1], float(reverse_speed)))
        k = j + 1
    rows += [(s, s, 0.0) for s in cusps(path)]
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def _ramp(
    d: float, v_in: float, v_top: float, v_out: float, a: float
) -> list[tuple[float, float, float]]:
    """Knot increments ``(dt, ds, v)`` of a trapezoid over ``d`` [m]: from ``v_in`` up to at
    most ``v_top`` and down to ``v_out`` at ``a`` [m/s^2] (a triangle when too short)."""
    if d <= 1e-12:
        return []
    v_top = max(v_top, v_in)  # a car faster than the top speed keeps its speed until it brakes
    d_up = max(v_top * v_top - v_in * v_in, 0.0) / (2.0 * a)
    d_dn = max(v_top * v_top - v_out * v_out, 0.0) / (2.0 * a)
    if d_up + d_dn > d:  # no cruise: the peak speed where the two ramps meet
        v_pk = math.sqrt(max((2.0 * a * d + v_in * v_in + v_out * v_out) / 2.0, 0.0))
        v_pk = max(v_pk, v_in, v_out)
        d_up = max(v_pk * v_pk - v_in * v_in, 0.0) / (2.0 * a)
        d_up = min(d_up, d)
        out = [(2.0 * d_up / max(v_in + v_pk, 1e-12), d_up, v_pk)] if d_up > 1e-12 else []
        rest = d - d_up
        if rest > 1e-12:
            out.append((2.0 * rest / max(v_pk + v_out, 1e-12), rest, v_out))
        return out
    out = []
    if d_up > 1e-12:
        out.append((2.0 * d_up / (v_in + v_top), d_up, v_top))
    cruise = d - d_up - d_dn
    if cruise > 1e-12:
        out.append((cruise / v_top, cruise, v_top))
    if d_dn > 1e-12:
        out.append((2.0 * d_dn / (v_top + v_out), d_dn, v_out))
    return out


def stop_and_go_knots(
    path: Trajectory, v0: float, v_forward: float, v_reverse: float, a_max: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Timing knots ``(t, s, v)`` of the fastest trapezoid profile that stops at every cusp.

    From ``v0`` [m/s] (0 when the path starts in reverse), each gear run at up to
    ``v_forward`` or ``v_reverse`` [m/s], changing speed at ``a_max`` [m/s^2], down to 0 at
    each cusp; the last run ends at its cruise speed (or what its ramp reached). A start
    faster than can stop before the first cusp brakes harder than ``a_max`` (the profile
    keeps the stop).
    """
    arc = path.arc_length
    big_l = float(arc[-1])
    cut = np.unique(np.concatenate([[0.0], cusps(path), [big_l]]))
    gears = segment_gears(path)
    v_in = 0.0 if starts_in_reverse(path) else float(v0)
    t, s, v = [0.0], [0.0], [v_in]
    for a, b in itertools.pairwise(cut):
        mid = np.searchsorted(arc, 0.5 * (a + b), side="right") - 1
        gear = gears[min(max(int(mid), 0), gears.size - 1)]
        top = v_reverse if gear < 0 else v_forward
        last = b >= big_l - 1e-12
        v_out = min(top, math.sqrt(v[-1] * v[-1] + 2.0 * a_max * (b - a))) if last else 0.0
        for dt, ds, vv in _ramp(b - a, v[-1], top, v_out, a_max):
            t.append(t[-1] + dt)
            s.append(s[-1] + ds)
            v.append(vv)
    if len(t) == 1:  # a zero-length path
        t.append(1e-6)
        s.append(0.0)
        v.append(v_in)
    s_arr = np.minimum(np.array(s), big_l)
    return np.array(t), s_arr, np.array(v)


def _speed_at(
    s: FloatArray, s0: FloatArray, s1: FloatArray, v0: FloatArray, v1: FloatArray
) -> FloatArray:
    """Speed at arc length ``s`` within knot intervals ``[s0, s1]`` (constant acceleration:
    ``v^2`` is linear in ``s``)."""
    w = np.clip((s - s0) / np.where(s1 > s0, s1 - s0, 1.0), 0.0, 1.0)
    return np.sqrt(np.maximum(v0 * v0 + w * (v1 * v1 - v0 * v0), 0.0))


def cap_violation(
    s_knots: FloatArray, v_knots: FloatArray, caps: FloatArray, cusp_speed: float
) -> str | None:
    """Why a timing (knots ``s`` [m], ``v`` [m/s], constant acceleration between knots)
    breaks the ``speed_caps`` rows ``caps``, or None: faster than a reverse run's cap within
    the run, or faster than ``cusp_speed`` [m/s] where it crosses a cusp."""
    s0, s1, v0, v1 = s_knots[:-1], s_knots[1:], v_knots[:-1], v_knots[1:]
    for lo, hi, cap in caps:
        a, b = np.maximum(s0, lo), np.minimum(s1, hi)
        meets = (a <= b + 1e-9) & (s1 > s0)
        top = np.maximum(_speed_at(a, s0, s1, v0, v1), _speed_at(b, s0, s1, v0, v1))
        limit = cusp_speed if hi <= lo else cap
        if np.any(meets & (top > limit + 1e-6)):
            where = (
                f"the cusp at s = {lo:.2f} m"
                if hi <= lo
                else (f"the reverse run {lo:.2f}-{hi:.2f} m")
            )
            return (
                f"{float(np.max(top[meets])):.2f} m/s on {where}, above its limit {limit:.2f} m/s"
            )
    return None
