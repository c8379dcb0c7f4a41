"""Compiled kernel of the optional neighbour observation parts (``neighbor_ttca``,
``neighbor_goals``): per observed car, for its ``k`` nearest other present cars in the order of
the ``neighbors`` part (nearest first, the lowest index among equal distances).

* ``ttca (B, N, 2 k)``: time to the closest approach ``t* = clip(-(p . v) / |v|^2, 0, t_max)``
  [s] of the relative position ``p`` and world velocity ``v`` (constant velocities), and the
  distance at that time ``|p + v t*|`` [m]; an empty slot is ``(t_max, far)``.
* ``goals (B, N, 3 k)``: cos and sin, in the ego frame, of the bearing from the neighbour to
  ITS goal, and the neighbour's distance to its goal [m]; an empty slot is ``(0, 0, 0)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env.core.physics import CAR_GOAL_X, CAR_GOAL_Y
from dsbp_env.jit import empty, jit, max_of, min_of

FloatArray = NDArray[np.float64]


@jit
def _nearest(
    b: int, i: int, k: int, states: FloatArray, present: NDArray[np.bool_], order: NDArray[np.int64]
) -> int:
    """The indices of the ``k`` nearest other present cars of car ``i`` into ``order``;
    returns how many there are."""
    n = states.shape[1]
    dist = np.full(n, np.inf)
    for j in range(n):
        if j != i and present[b, j]:
            dist[j] = math.hypot(
                states[b, j, 0] - states[b, i, 0], states[b, j, 1] - states[b, i, 1]
            )
    count = 0
    for _slot in range(min_of(k, n - 1)):
        best = -1
        for j in range(n):
            if dist[j] < np.inf and (best < 0 or dist[j] < dist[best]):
                best = j
        if best < 0:
            break
        order[count] = best
        count += 1
        dist[best] = np.inf
    return count


@jit
def _world_velocity(x: FloatArray) -> tuple[float, float]:
    c, s = math.cos(x[2]), math.sin(x[2])
    return x[3] * c - x[4] * s, x[3] * s + x[4] * c


@jit
def neighbor_extras(
    k: int,
    t_max: float,
    far: float,
    observe: NDArray[np.bool_],
    present: NDArray[np.bool_],
    car: FloatArray,
    states: FloatArray,
    ttca: FloatArray,
    goals: FloatArray,
) -> None:
    """Fill ``ttca (B, N, 2 k)`` and ``goals (B, N, 3 k)`` for the ``observe (B, N)`` cars
    (module docstring); other rows are left as they are."""
    n_worlds, n = observe.shape
    order = empty(max_of(k, 1), np.int64)
    for b in range(n_worlds):
        for i in range(n):
            if not observe[b, i]:
                continue
            xi = states[b, i]
            ci, si = math.cos(xi[2]), math.sin(xi[2])
            vix, viy = _world_velocity(xi)
            m = _nearest(b, i, k, states, present, order)
            for slot in range(k):
                if slot >= m:
                    ttca[b, i, 2 * slot], ttca[b, i, 2 * slot + 1] = t_max, far
                    for e in range(3):
                        goals[b, i, 3 * slot + e] = 0.0
                    continue
                j = order[slot]
                xj = states[b, j]
                px, py = xj[0] - xi[0], xj[1] - xi[1]
                vjx, vjy = _world_velocity(xj)
                vx, vy = vjx - vix, vjy - viy
                vv = vx * vx + vy * vy
                t = 0.0 if vv < 1e-12 else min_of(max_of(-(px * vx + py * vy) / vv, 0.0), t_max)
                ttca[b, i, 2 * slot] = t
                ttca[b, i, 2 * slot + 1] = math.hypot(px + vx * t, py + vy * t)
                gx, gy = car[b, j, CAR_GOAL_X] - xj[0], car[b, j, CAR_GOAL_Y] - xj[1]
                dist = math.hypot(gx, gy)
                if dist > 0.0:
                    goals[b, i, 3 * slot] = (gx * ci + gy * si) / dist
                    goals[b, i, 3 * slot + 1] = (gy * ci - gx * si) / dist
                else:
                    goals[b, i, 3 * slot], goals[b, i, 3 * slot + 1] = 0.0, 0.0
                goals[b, i, 3 * slot + 2] = dist
