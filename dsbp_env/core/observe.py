"""Compiled observation assembly of the batched core (the parts of ``dsbp_env.envs.observations``).

``observe_worlds`` writes, for every observed car of every world, the configured parts in
order (codes ``PART_EGO``, ``PART_GOAL``, ``PART_LIDAR``, ``PART_NEIGHBORS``) as float32,
multiplies by the normalisation scales (if any) and clips to the Box bounds. The definitions
(ego frame, units, bounds) are in ``dsbp_env.envs.observations``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.types import FloatArray
from dsbp_env.core.physics import CAR_GOAL_X, CAR_GOAL_Y, CAR_LENGTH, CAR_WIDTH, row_any
from dsbp_env.geometry.kernels import car_corners, scan
from dsbp_env.jit import empty, jit, max_of, min_of

PART_EGO, PART_GOAL, PART_LIDAR, PART_NEIGHBORS = 0, 1, 2, 3
PART_SIZES_FIXED = {PART_EGO: 6, PART_GOAL: 3}


@jit
def present_corners(
    b: int, car: FloatArray, states: FloatArray, present: NDArray[np.bool_], out: FloatArray
) -> int:
    """Corners of world ``b``'s present cars into ``out (N, 4, 2)``; returns how many."""
    m = 0
    for j in range(states.shape[1]):
        if present[b, j]:
            car_corners(
                states[b, j, 0],
                states[b, j, 1],
                states[b, j, 2],
                car[b, j, CAR_LENGTH],
                car[b, j, CAR_WIDTH],
                out,
                m,
            )
            m += 1
    return m


@jit
def lidar_world(
    b: int,
    i: int,
    r: float,
    states: FloatArray,
    seg: FloatArray,
    ns: NDArray[np.int64],
    cc: FloatArray,
    m: int,
    cos_k: FloatArray,
    sin_k: FloatArray,
    out: FloatArray,
) -> None:
    """Lidar scan ``out (n_beams,)`` of car ``i`` of world ``b`` (cars ``cc[:m]``; beam
    offsets with cos ``cos_k`` and sin ``sin_k``)."""
    x = states[b, i]
    scan(x[0], x[1], x[2], r, seg[b], ns[b], cc, m, cos_k, sin_k, out)


@jit
def _neighbors(
    b: int, i: int, k: int, states: FloatArray, present: NDArray[np.bool_], row: FloatArray
) -> None:
    """The ``k`` nearest other present cars of car ``i`` (7 entries each) into ``row``."""
    n = states.shape[1]
    xi = states[b, i]
    ci, si = math.cos(xi[2]), math.sin(xi[2])
    vix = xi[3] * ci - xi[4] * si  # world-frame velocity (v_x + i v_y) * u_i
    viy = xi[3] * si + xi[4] * ci
    dist = empty(n, np.float64)
    dist[:] = np.inf
    for j in range(n):
        if j != i and present[b, j]:
            dist[j] = math.hypot(states[b, j, 0] - xi[0], states[b, j, 1] - xi[1])
    for s in range(7 * k):
        row[s] = 0.0
    for slot in range(min_of(k, n - 1)):
        best = -1
        for j in range(n):  # stable: the lowest index among equal distances
            if dist[j] < np.inf and (best < 0 or dist[j] < dist[best]):
                best = j
        if best < 0:
            break
        xj = states[b, best]
        dist[best] = np.inf
        px, py = xj[0] - xi[0], xj[1] - xi[1]
        cj, sj = math.cos(xj[2]), math.sin(xj[2])
        vx = xj[3] * cj - xj[4] * sj - vix
        vy = xj[3] * sj + xj[4] * cj - viy
        o = 7 * slot  # rotate world -> ego frame: multiply by conj(u_i)
        row[o] = px * ci + py * si
        row[o + 1] = py * ci - px * si
        row[o + 2] = cj * ci + sj * si
        row[o + 3] = sj * ci - cj * si
        row[o + 4] = vx * ci + vy * si
        row[o + 5] = vy * ci - vx * si
        row[o + 6] = 1.0


@jit
def observe_worlds(
    parts: NDArray[np.int64],
    r: float,
    cos_k: FloatArray,
    sin_k: FloatArray,
    k_near: int,
    inv_scale: NDArray[np.float32],
    normalize: bool,
    low: NDArray[np.float32],
    high: NDArray[np.float32],
    observe: NDArray[np.bool_],
    present: NDArray[np.bool_],
    car: FloatArray,
    states: FloatArray,
    steer: FloatArray,
    seg: FloatArray,
    ns: NDArray[np.int64],
    out: NDArray[np.float32],
    scans: FloatArray,
) -> None:
    """Observations ``out (B, N, D)`` of the ``observe (B, N)`` cars (other rows untouched);
    the raw lidar distances go to ``scans (B, N, n_beams)``."""
    n_worlds, n = observe.shape
    d = out.shape[2]
    cc = empty((n, 4, 2), np.float64)
    row = empty(d, np.float64)
    n_beams = cos_k.shape[0]
    for b in range(n_worlds):
        if not row_any(observe, b):
            continue
        m = present_corners(b, car, states, present, cc)
        for i in range(n):
            if not observe[b, i]:
                continue
            x = states[b, i]
            c, s = math.cos(x[2]), math.sin(x[2])
            o = 0
            for part in parts:
                if part == PART_EGO:
                    row[o], row[o + 1], row[o + 2] = x[3], x[4], x[5]
                    row[o + 3], row[o + 4], row[o + 5] = c, s, steer[b, i]
                    o += 6
                elif part == PART_GOAL:
                    gx, gy = car[b, i, CAR_GOAL_X] - x[0], car[b, i, CAR_GOAL_Y] - x[1]
                    dist = math.hypot(gx, gy)
                    row[o] = dist
                    if dist > 0.0:
                        row[o + 1] = (gx * c + gy * s) / dist
                        row[o + 2] = (gy * c - gx * s) / dist
                    else:
                        row[o + 1], row[o + 2] = 1.0, 0.0
                    o += 3
                elif part == PART_LIDAR:
                    lidar_world(b, i, r, states, seg, ns, cc, m, cos_k, sin_k, scans[b, i])
                    for k in range(n_beams):
                        row[o + k] = scans[b, i, k]
                    o += n_beams
                else:
                    _neighbors(b, i, k_near, states, present, row[o : o + 7 * k_near])
                    o += 7 * k_near
            for e in range(d):
                v = np.float32(row[e])
                if normalize:
                    v = v * inv_scale[e]
                out[b, i, e] = min_of(max_of(v, low[e]), high[e])
