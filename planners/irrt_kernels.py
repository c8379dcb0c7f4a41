"""Compiled kernel of the IRRT extension step: steer, integrate, check, stop (numba).

:func:`extend_steps` runs the per-step loop of :func:`planners.steer.extend_batch` for every
member of a batch with the same arithmetic as its NumPy form: the pure-pursuit angle of
:func:`planners.steer.steering_toward`, an explicit Runge-Kutta step from its Butcher tableau
on the one compiled bicycle model (:mod:`dsbp_env.vehicle.model`), the swept-motion check of
the interpolated poses against the lazily tiled distance field with ``step_inflation``, the
goal disc, the target and the step limit. Only members still running are integrated and
checked (a stopped member's later rows repeat its last state, which no caller reads), and a
member stops checking its poses at the first invalid one.

The kernel returns to Python instead of doing what only Python can do, and is called again to
resume: when a pose needs a tile of the field that is not built yet (``NEED_TILE``: nothing of
that step was written, the caller builds the tile and repeats the step), and, when the caller
restricts where the goal disc counts, when a running member enters the disc (``NEED_END``: the
step is written up to its goal check, which the caller finishes).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dsbp_env.jit import jit
from dsbp_env.vehicle.model import blend_params, coefficients, derivative

DONE, NEED_TILE, NEED_END = 0, 1, 2


@jit
def _wrap(a: float) -> float:
    """``planners.steer.wrap_angle`` of one angle."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@jit
def _steer(
    x: NDArray[np.float64],
    tx: float,
    ty: float,
    look: float,
    wheelbase: float,
    k_us: float,
    max_steer: float,
) -> float:
    """``planners.steer.steering_toward`` of one state ``x (6,)`` toward ``(tx, ty)``."""
    dx = tx - x[0]
    dy = ty - x[1]
    alpha = _wrap(math.atan2(dy, dx) - x[2])
    v = x[3]
    back = v < 0.0
    if back:
        alpha = _wrap(alpha + math.pi)
    ld = min(max(math.hypot(dx, dy), 1e-6), look)
    if abs(alpha) < math.pi / 2:
        kappa = 2.0 * math.sin(alpha) / ld
    else:
        kappa = (1.0 if alpha > 0.0 else (-1.0 if alpha < 0.0 else 0.0)) * 1e3
    if back:
        delta = -math.atan(kappa * wheelbase)
    else:
        delta = math.atan(kappa * wheelbase) + k_us * v * v * kappa
    return min(max(delta, -max_steer), max_steer)


@jit
def _rk_step(
    x: NDArray[np.float64],
    d: float,
    prm: NDArray[np.float64],
    h: float,
    n_sub: int,
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    ks: NDArray[np.float64],
    out: NDArray[np.float64],
) -> bool:
    """``n_sub`` explicit RK steps of ``h`` of one state (tableau ``a``, ``b``) into ``out``;
    False if the result is not finite."""
    co = coefficients(d, prm, 0)
    bp = blend_params(prm, 0)
    n_st = b.shape[0]
    xi = np.empty(6)
    for k in range(6):
        out[k] = x[k]
    for _ in range(n_sub):
        for i in range(n_st):
            for k in range(6):
                xi[k] = out[k]
            for j in range(i):
                aij = a[i, j]
                if aij != 0.0:
                    for k in range(6):
                        xi[k] = xi[k] + (h * aij) * ks[j, k]
            dx = derivative(xi[3], xi[4], xi[5], math.cos(xi[2]), math.sin(xi[2]), 0.0, co, bp)
            for k in range(6):
                ks[i, k] = dx[k]
        for i in range(n_st):
            bi = b[i]
            if bi != 0.0:
                for k in range(6):
                    out[k] = out[k] + (h * bi) * ks[i, k]
    for k in range(6):
        if not math.isfinite(out[k]):
            return False
    return True


@jit
def _inflation(x0: NDArray[np.float64], x1: NDArray[np.float64], dt: float, off: float, q: int):
    """``planners.steer.step_inflation`` of one member (the scalar form)."""
    dp = math.hypot(x1[0] - x0[0], x1[1] - x0[1])
    dth = abs(x1[2] - x0[2])
    chord = dp + off * dth
    r = max(abs(x0[5]), abs(x1[5]))
    vy = max(abs(x0[4]), abs(x1[4]))
    vx = max(abs(x0[3]), abs(x1[3]))
    dvy = abs(x1[4] - x0[4]) / dt
    dr = abs(x1[5] - x0[5]) / dt
    accel = vy * r + dvy + vx * r + (dr + r * r) * off
    return 0.5 * chord / q + accel * dt * dt / 4.0 + off * dth * dth / 8.0


# Scalar settings of ``extend_steps`` (the ``par`` row, ``settings_row``).
(
    S_DT,
    S_H,
    S_NSUB,
    S_NINTERP,
    S_THRESHOLD,
    S_GX,
    S_GY,
    S_GOAL_R2,
    S_ASK_END,
    S_WHEELBASE,
    S_KUS,
    S_MAX_STEER,
    S_OX,
    S_OY,
    S_RES,
    S_NY,
    S_NX,
    S_TILE,
    S_DENSE,
    S_ERR,
    S_OFF,
) = range(21)
N_SETTINGS = 21


@jit
def _pose_free(
    px: float,
    py: float,
    th: float,
    need: float,
    offsets: NDArray[np.float64],
    slot: NDArray[np.int64],
    dense: NDArray[np.float64],
    store: NDArray[np.float64],
    par: NDArray[np.float64],
) -> int:
    """1 if every disc of the pose has clearance >= ``need``, 0 if not, ``-1 - key`` if a
    tile (``key = ty * ntx + tx``) is missing."""
    ox, oy, h, err = par[S_OX], par[S_OY], par[S_RES], par[S_ERR]
    ny, nx, tile = par[S_NY], par[S_NX], int(par[S_TILE])
    c, s = math.cos(th), math.sin(th)
    clr = math.inf
    for k in range(offsets.shape[0]):
        cx = px + c * offsets[k]
        cy = py + s * offsets[k]
        fx = np.floor((cx - ox) / h)
        fy = np.floor((cy - oy) / h)
        if not (fx >= 0 and fx < nx and fy >= 0 and fy < ny):
            return 0  # off the raster: clearance -inf
        ix, iy = int(fx), int(fy)
        ty, tx = iy // tile, ix // tile
        sl = slot[ty, tx]
        if sl < 0:
            return -1 - (ty * slot.shape[1] + tx)
        if par[S_DENSE] > 0.0:
            val = dense[iy, ix]
        else:
            val = store[sl, iy - ty * tile, ix - tx * tile]
        clr = min(clr, val - err)
    return 1 if clr >= need else 0


@jit
def _step_free(
    x0: NDArray[np.float64],
    x1: NDArray[np.float64],
    offsets: NDArray[np.float64],
    slot: NDArray[np.int64],
    dense: NDArray[np.float64],
    store: NDArray[np.float64],
    par: NDArray[np.float64],
) -> int:
    """``planners.steer._step_free`` of one member (1 free, 0 not, ``-1 - key`` a tile)."""
    n_interp = int(par[S_NINTERP])
    need = par[S_THRESHOLD] + _inflation(x0, x1, par[S_DT], par[S_OFF], n_interp)
    th1 = x0[2] + _wrap(x1[2] - x0[2])
    for q in range(1, n_interp + 1):
        w = q / n_interp
        px = x0[0] + w * (x1[0] - x0[0])
        py = x0[1] + w * (x1[1] - x0[1])
        th = x0[2] + w * (th1 - x0[2])
        free = _pose_free(px, py, th, need, offsets, slot, dense, store, par)
        if free != 1:
            return free
    return 1


@jit
def extend_steps(
    i0: int,
    traj: NDArray[np.float64],
    steer: NDArray[np.float64],
    n_used: NDArray[np.int64],
    ok: NDArray[np.bool_],
    running: NDArray[np.bool_],
    goal_step: NDArray[np.int64],
    targets: NDArray[np.float64],
    n_limit: NDArray[np.int64],
    look: NDArray[np.float64],
    reach2: NDArray[np.float64],
    prm: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    offsets: NDArray[np.float64],
    slot: NDArray[np.int64],
    dense: NDArray[np.float64],
    store: NDArray[np.float64],
    par: NDArray[np.float64],
) -> tuple[int, int, int]:
    """Steps ``i0, i0 + 1, ...`` of the batch until every member stops.

    ``prm``: the car's parameter row (1, P); ``a`` (S, S), ``b`` (S,): the method's tableau;
    ``offsets``, ``slot``, ``dense``, ``store``: the discs and the field (``field_view``);
    ``par``: the scalar settings (``settings_row``). Returns ``(step, code, key)``: ``DONE``
    with the steps made, ``NEED_TILE`` at step ``step`` with the tile ``key``, or
    ``NEED_END`` after step ``step``'s collision checks.
    """
    h, n_sub = par[S_H], int(par[S_NSUB])
    gx, gy, goal_r2 = par[S_GX], par[S_GY], par[S_GOAL_R2]
    wheelbase, k_us, max_steer = par[S_WHEELBASE], par[S_KUS], par[S_MAX_STEER]
    r = traj.shape[1]
    n_max = steer.shape[0]
    ks = np.empty((b.shape[0], 6))
    x_new = np.empty((r, 6))
    d = np.zeros(r)
    free = np.zeros(r, dtype=np.bool_)
    for i in range(i0, n_max):
        for j in range(r):  # integrate and check the running members
            if not running[j]:
                continue
            x = traj[i, j]
            d[j] = _steer(x, targets[j, 0], targets[j, 1], look[j], wheelbase, k_us, max_steer)
            xn = x_new[j]
            if not _rk_step(x, d[j], prm, h, n_sub, a, b, ks, xn):
                for k in range(6):
                    xn[k] = x[k]
                free[j] = False
                continue
            f = _step_free(x, xn, offsets, slot, dense, store, par)
            if f < 0:
                return i, NEED_TILE, -1 - f
            free[j] = f == 1
        any_goal = False
        for j in range(r):
            src = x_new if running[j] else traj[i]
            for k in range(6):
                traj[i + 1, j, k] = src[j, k]
            if running[j]:
                steer[i, j] = d[j]
                ok[j] = ok[j] and free[j]
                running[j] = free[j]
                n_used[j] += running[j]
                ex, ey = x_new[j, 0] - gx, x_new[j, 1] - gy
                any_goal = any_goal or (running[j] and ex * ex + ey * ey <= goal_r2)
        if par[S_ASK_END] > 0.0 and any_goal:
            return i, NEED_END, 0
        if not finish_step(
            i, traj, n_used, running, goal_step, targets, n_limit, reach2, par, free
        ):
            return i + 1, DONE, 0
    return n_max, DONE, 0


@jit
def finish_step(
    i: int,
    traj: NDArray[np.float64],
    n_used: NDArray[np.int64],
    running: NDArray[np.bool_],
    goal_step: NDArray[np.int64],
    targets: NDArray[np.float64],
    n_limit: NDArray[np.int64],
    reach2: NDArray[np.float64],
    par: NDArray[np.float64],
    end_ok: NDArray[np.bool_],
) -> bool:
    """The end of step ``i`` (goal disc where ``end_ok``, target reached, step limit); True
    if any member still runs."""
    gx, gy, goal_r2, ask_end = par[S_GX], par[S_GY], par[S_GOAL_R2], par[S_ASK_END] > 0.0
    more = False
    for j in range(traj.shape[1]):
        if not running[j]:
            continue
        ex, ey = traj[i + 1, j, 0] - gx, traj[i + 1, j, 1] - gy
        in_goal = ex * ex + ey * ey <= goal_r2 and (end_ok[j] or not ask_end)
        if in_goal and goal_step[j] < 0:
            goal_step[j] = i + 1
        tx, ty = traj[i + 1, j, 0] - targets[j, 0], traj[i + 1, j, 1] - targets[j, 1]
        running[j] = (not in_goal) and tx * tx + ty * ty > reach2[j] and n_used[j] < n_limit[j]
        more = more or running[j]
    return more


def field_view(
    checker: object,
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], bool]:
    """``(slot, dense, store, use_dense)`` of a ``DistanceFieldChecker``'s tiled field as built
    so far (take a new view after building a tile)."""
    return checker.tiles.kernel_arrays()  # type: ignore[attr-defined]


def settings_row(
    dt: float,
    n_sub: int,
    n_interp: int,
    goal: tuple[float, float, float, bool],
    car: tuple[float, float, float],
    checker: object,
) -> NDArray[np.float64]:
    """The ``par`` row of :func:`extend_steps`: planner step ``dt`` [s] of ``n_sub`` substeps,
    ``n_interp`` checked poses per step, ``goal = (gx, gy, radius, ask_end)``, ``car =
    (wheelbase, understeer gradient, max steer)`` and the checker (threshold, field)."""
    par = np.zeros(N_SETTINGS)
    tiles = checker.tiles  # type: ignore[attr-defined]
    par[S_DT], par[S_H], par[S_NSUB], par[S_NINTERP] = dt, dt / n_sub, n_sub, n_interp
    par[S_THRESHOLD] = checker.threshold  # type: ignore[attr-defined]
    par[S_GX], par[S_GY], par[S_GOAL_R2] = goal[0], goal[1], goal[2] * goal[2]
    par[S_ASK_END] = float(goal[3])
    par[S_WHEELBASE], par[S_KUS], par[S_MAX_STEER] = car
    par[S_OX], par[S_OY], par[S_RES] = tiles.origin[0], tiles.origin[1], tiles.resolution
    par[S_NY], par[S_NX], par[S_TILE] = tiles.shape[0], tiles.shape[1], tiles.tile
    par[S_DENSE] = float(tiles.kernel_arrays()[3])
    par[S_ERR] = checker.raster_error  # type: ignore[attr-defined]
    par[S_OFF] = float(np.max(np.abs(checker.disc_offsets)))  # type: ignore[attr-defined]
    return par
