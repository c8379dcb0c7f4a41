"""Compiled substep loop of the batched core: actuators, integrator, exact checks, events.

``step_worlds`` advances every active world of a batch by ``n_sub`` substeps of ``h``; per
substep and world: the actuators, one integrator step of every alive car (explicit
Runge-Kutta from a Butcher tableau, or Adams-Bashforth 4 with a per-world history: one
compiled substep loop per family, so a process compiles only the family it uses), then the
exact checks of every alive car against the obstacle pieces, the bounds, the other present
cars (alive ones, wrecks under ``wreck_policy="remain"`` and parked cars under
``goal_policy="park"``, at their substep-start status) and its goal disc. A car that parks
(reaches its goal under ``"park"``) stops there: its ``v_x``, ``v_y`` and ``r`` are set to 0.
Precedence: vehicle (lowest-index other car) > obstacle > boundary; a crash in the substep
that reaches the goal counts as a crash. A car that stops being alive freezes at that substep.

Actuators, per substep of length ``h``:

* steering: the steer angle ``delta`` moves toward the commanded angle by at most
  ``max_steer_rate * h`` and is held over the substep;
* speed: a dead-beat controller picks the acceleration that would reach the commanded speed
  within the substep, clipped to ``[-max_brake, max_accel]``, held over the substep (so
  ``v_x`` approaches the command at the actuator limit and never overshoots it). In reverse
  (``v_x < 0``, or at rest with a negative command) speeding up backwards is the
  acceleration, so it is clipped to ``[-max_accel, max_brake]`` there (a negative command
  exists only with ``max_reverse_speed > 0``).

Array arguments of a batch of ``B`` worlds with ``N`` car slots (see ``BatchWorld``):
``prm (B, N, N_PARAMS)`` model parameters, ``car (B, N, N_CAR)`` the other per-car constants
(``CAR_*`` columns), states ``(B, N, 6)``, steer / commands ``(B, N)``, masks ``(B, N)``,
``collision`` / ``collided_with`` ``(B, N)`` int64, ``event_time (B, N)``, ``substeps
(B,)`` int64, obstacle tables as in ``dsbp_env.geometry.kernels`` with a leading ``B`` axis.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dsbp_env._util.types import BoolArray, FloatArray, IntArray
from dsbp_env.geometry.kernels import car_corners, out_of_bounds, rect_hits_obstacles, rects_overlap
from dsbp_env.jit import empty, jit, max_of, min_of
from dsbp_env.vehicle.model import blend_params, coefficients, derivative

# Columns of the per-car constant table.
(
    CAR_LENGTH,
    CAR_WIDTH,
    CAR_STEER_STEP,
    CAR_MAX_ACCEL,
    CAR_MAX_BRAKE,
    CAR_GOAL_X,
    CAR_GOAL_Y,
    CAR_GOAL_R2,
    CAR_RADIUS,
    CAR_SPEED_LIMIT,
) = range(10)
N_CAR = 10  # CAR_SPEED_LIMIT: speeds above it are non-physical (dsbp_env.core.safety)
NO_COLLISION, OBSTACLE, VEHICLE, BOUNDARY = 0, 1, 2, 3
METHOD_RK, METHOD_AB4 = 0, 1
_AB4 = (55.0 / 24.0, -59.0 / 24.0, 37.0 / 24.0, -9.0 / 24.0)


@jit
def row_any(mask: BoolArray, b: int) -> bool:
    """Whether ``mask[b]`` has a True entry (NumPy's ``any`` would make a cached kernel
    import numba's linear-algebra module, and so SciPy's, at load)."""
    for i in range(mask.shape[1]):
        if mask[b, i]:
            return True
    return False


@jit
def _stage_derivative(
    xi: FloatArray,
    accel: float,
    co: tuple[float, ...],
    bp: tuple[float, float, float, float, float],
    ks: FloatArray,
    st: int,
) -> None:
    """``ks[st] = f(xi)`` for one car."""
    d = derivative(xi[3], xi[4], xi[5], math.cos(xi[2]), math.sin(xi[2]), accel, co, bp)
    for k in range(6):
        ks[st, k] = d[k]


@jit
def _rk_step(
    states: FloatArray,
    b: int,
    i: int,
    co: tuple[float, ...],
    bp: tuple[float, float, float, float, float],
    accel: float,
    h: float,
    rk_a: FloatArray,
    rk_b: FloatArray,
    n_stages: int,
    ks: FloatArray,
    xi: FloatArray,
) -> None:
    """One explicit Runge-Kutta step of car ``i`` of world ``b``, in place."""
    for st in range(n_stages):
        for d in range(6):
            xi[d] = states[b, i, d]
        for j in range(st):
            aij = rk_a[st, j]
            if aij != 0.0:
                ha = h * aij
                for d in range(6):
                    xi[d] = xi[d] + ha * ks[j, d]
        _stage_derivative(xi, accel, co, bp, ks, st)
    for st in range(n_stages):
        bi = rk_b[st]
        if bi != 0.0:
            hb = h * bi
            for d in range(6):
                states[b, i, d] = states[b, i, d] + hb * ks[st, d]


@jit
def _ab4_step(
    states: FloatArray,
    b: int,
    i: int,
    co: tuple[float, ...],
    bp: tuple[float, float, float, float, float],
    accel: float,
    h: float,
    hist: FloatArray,
    n_hist: int,
    ks: FloatArray,
    xi: FloatArray,
) -> None:
    """One Adams-Bashforth 4 step of car ``i`` of world ``b`` (RK4 while ``n_hist`` < 4),
    in place; ``hist[b, :, i]`` holds f_n ... f_{n-3} of this car (shifted here)."""
    for d in range(6):
        xi[d] = states[b, i, d]
    _stage_derivative(xi, accel, co, bp, ks, 0)
    for m in range(3, 0, -1):
        for d in range(6):
            hist[b, m, i, d] = hist[b, m - 1, i, d]
    for d in range(6):
        hist[b, 0, i, d] = ks[0, d]
    if n_hist < 4:  # RK4 start-up step with k1 = f_n
        for st, c in ((1, 0.5), (2, 0.5), (3, 1.0)):
            for d in range(6):
                xi[d] = states[b, i, d] + (c * h) * ks[st - 1, d]
            _stage_derivative(xi, accel, co, bp, ks, st)
        for d in range(6):
            states[b, i, d] = states[b, i, d] + (h / 6.0) * (
                ks[0, d] + 2.0 * ks[1, d] + 2.0 * ks[2, d] + ks[3, d]
            )
    else:
        w0, w1, w2, w3 = _AB4
        for d in range(6):
            states[b, i, d] = states[b, i, d] + h * (
                w0 * hist[b, 0, i, d]
                + w1 * hist[b, 1, i, d]
                + w2 * hist[b, 2, i, d]
                + w3 * hist[b, 3, i, d]
            )


@jit
def actuate_world(
    b: int,
    h: float,
    car: FloatArray,
    states: FloatArray,
    steer: FloatArray,
    steer_cmd: FloatArray,
    speed_cmd: FloatArray,
    alive: BoolArray,
    accel_out: FloatArray,
) -> None:
    """Actuators of world ``b``'s alive cars: the new steer angles go to ``steer``, the
    accelerations to ``accel_out (N,)``."""
    inv_h = 1.0 / h
    for i in range(states.shape[1]):
        if not alive[b, i]:
            continue
        step = car[b, i, CAR_STEER_STEP]
        steer[b, i] = steer[b, i] + min_of(max_of(steer_cmd[b, i] - steer[b, i], -step), step)
        vx = states[b, i, 3]
        up, down = car[b, i, CAR_MAX_ACCEL], car[b, i, CAR_MAX_BRAKE]
        if vx < 0.0 or (vx == 0.0 and speed_cmd[b, i] < 0.0):  # reverse: speeding up
            up, down = down, up  # backwards is a negative acceleration
        accel_out[i] = min_of(max_of((speed_cmd[b, i] - vx) * inv_h, -down), up)


@jit
def _corners_of(b: int, car: FloatArray, states: FloatArray, j: int, cc: FloatArray) -> None:
    car_corners(
        states[b, j, 0],
        states[b, j, 1],
        states[b, j, 2],
        car[b, j, CAR_LENGTH],
        car[b, j, CAR_WIDTH],
        cc,
        j,
    )


@jit
def _vehicle_hit(
    b: int, i: int, car: FloatArray, states: FloatArray, present: BoolArray, cc: FloatArray
) -> int:
    """Index of the first present car that car ``i`` of world ``b`` overlaps, or -1."""
    for j in range(states.shape[1]):
        if j == i or not present[j]:
            continue
        dx, dy = states[b, i, 0] - states[b, j, 0], states[b, i, 1] - states[b, j, 1]
        near = car[b, i, CAR_RADIUS] + car[b, j, CAR_RADIUS]
        if dx * dx + dy * dy <= near * near and rects_overlap(cc, i, j):
            return j
    return -1


@jit
def check_world(
    b: int,
    k: int,
    h: float,
    remain: bool,
    park: bool,
    car: FloatArray,
    states: FloatArray,
    alive: BoolArray,
    finished: BoolArray,
    crashed: BoolArray,
    collision: IntArray,
    collided_with: IntArray,
    event_time: FloatArray,
    substeps: IntArray,
    pv: FloatArray,
    pn: IntArray,
    pbox: FloatArray,
    nq: IntArray,
    bounds: FloatArray,
    changed: BoolArray,
) -> bool:
    """Checks and events of world ``b`` after its substep ``k`` of this step; returns
    whether some car stopped (``park``: a car that reaches its goal stays, at rest)."""
    n = states.shape[1]
    cc = empty((n, 4, 2), np.float64)
    present = empty(n, np.bool_)
    kind = empty(n, np.int64)  # np.empty + fill: no np.zeros / np.full to compile
    other = empty(n, np.int64)
    reached = empty(n, np.bool_)
    kind[:] = NO_COLLISION
    other[:] = -1
    reached[:] = False
    for j in range(n):
        present[j] = alive[b, j] or (remain and crashed[b, j]) or (park and finished[b, j])
        if present[j]:
            _corners_of(b, car, states, j, cc)
    for i in range(n):
        if not alive[b, i]:
            continue
        other[i] = _vehicle_hit(b, i, car, states, present, cc)
        if other[i] >= 0:
            kind[i] = VEHICLE
        elif rect_hits_obstacles(cc, i, pv, pn, pbox, nq, b):
            kind[i] = OBSTACLE
        elif out_of_bounds(cc, i, bounds, b):
            kind[i] = BOUNDARY
        gx = states[b, i, 0] - car[b, i, CAR_GOAL_X]
        gy = states[b, i, 1] - car[b, i, CAR_GOAL_Y]
        reached[i] = gx * gx + gy * gy <= car[b, i, CAR_GOAL_R2]
    t = substeps[b] * h + (k + 1) * h
    stopped = False
    for i in range(n):
        if not alive[b, i] or not (kind[i] != NO_COLLISION or reached[i]):
            continue
        if kind[i] != NO_COLLISION:
            collision[b, i] = kind[i]
            collided_with[b, i] = other[i]
            crashed[b, i] = True
        else:
            finished[b, i] = True
            if park:  # parked: at rest from now on
                for d in range(3, 6):
                    states[b, i, d] = 0.0
        alive[b, i] = False
        event_time[b, i] = t
        changed[b, i] = True
        stopped = True
    return stopped


@jit
def flag_nonphysical(
    b: int, car: FloatArray, states: FloatArray, alive: BoolArray, bad: BoolArray
) -> bool:
    """Mark in ``bad (B, N)`` world ``b``'s alive cars whose state is non-finite or faster
    than ``CAR_SPEED_LIMIT``; returns whether there was one."""
    found = False
    for i in range(states.shape[1]):
        if not alive[b, i]:
            continue
        finite = True
        for d in range(6):
            finite = finite and math.isfinite(states[b, i, d])
        if not (
            finite and math.hypot(states[b, i, 3], states[b, i, 4]) <= car[b, i, CAR_SPEED_LIMIT]
        ):
            bad[b, i] = True
            found = True
    return found


def _substep_kernel(ab4: bool) -> Any:
    """The compiled substep loop of one integrator family (``ab4``: Adams-Bashforth 4, else
    explicit Runge-Kutta). ``ab4`` is a constant of the compiled code: each family compiles
    (and caches) only its own stepper, when a world first uses it."""

    def step_worlds(
        n_sub: int,
        h: float,
        rk_a: FloatArray,
        rk_b: FloatArray,
        n_stages: int,
        remain: bool,
        park: bool,
        active: BoolArray,
        prm: FloatArray,
        car: FloatArray,
        states: FloatArray,
        steer: FloatArray,
        steer_cmd: FloatArray,
        speed_cmd: FloatArray,
        alive: BoolArray,
        finished: BoolArray,
        crashed: BoolArray,
        collision: IntArray,
        collided_with: IntArray,
        event_time: FloatArray,
        substeps: IntArray,
        hist: FloatArray,
        hist_n: IntArray,
        pv: FloatArray,
        pn: IntArray,
        pbox: FloatArray,
        nq: IntArray,
        bounds: FloatArray,
        bad: BoolArray,
    ) -> BoolArray:
        n_worlds, n = alive.shape
        changed = empty((n_worlds, n), np.bool_)
        changed[:] = False
        accel = empty(n, np.float64)
        ks = empty((max_of(n_stages, 4), 6), np.float64)
        xi = empty(6, np.float64)
        for b in range(n_worlds):
            if not active[b] or not row_any(alive, b):
                continue
            event = False
            for k in range(n_sub):
                actuate_world(b, h, car, states, steer, steer_cmd, speed_cmd, alive, accel)
                n_hist = min_of(hist_n[b] + 1, 4)
                prm_b = prm[b]
                for i in range(n):
                    if not alive[b, i]:
                        continue
                    co = coefficients(steer[b, i], prm_b, i)
                    bp = blend_params(prm_b, i)
                    if ab4:  # a constant: numba compiles this branch only
                        _ab4_step(states, b, i, co, bp, accel[i], h, hist, n_hist, ks, xi)
                    else:
                        _rk_step(states, b, i, co, bp, accel[i], h, rk_a, rk_b, n_stages, ks, xi)
                if ab4:
                    hist_n[b] = n_hist
                if flag_nonphysical(b, car, states, alive, bad):
                    break
                if check_world(
                    b,
                    k,
                    h,
                    remain,
                    park,
                    car,
                    states,
                    alive,
                    finished,
                    crashed,
                    collision,
                    collided_with,
                    event_time,
                    substeps,
                    pv,
                    pn,
                    pbox,
                    nq,
                    bounds,
                    changed,
                ):
                    event = True
            substeps[b] += n_sub
            if event:
                hist_n[b] = 0  # a car froze: the multistep history restarts (a new trajectory)
        return changed

    step_worlds.__qualname__ = "step_worlds_ab4" if ab4 else "step_worlds_rk"
    return jit(step_worlds)


_STEP_WORLDS = {METHOD_RK: _substep_kernel(False), METHOD_AB4: _substep_kernel(True)}


def step_worlds(n_sub: int, h: float, method: int, *tables: Any) -> BoolArray:
    """Advance every ``active`` world that has an alive car by ``n_sub`` substeps of ``h``
    with integrator family ``method`` (``METHOD_RK`` or ``METHOD_AB4``); returns the cars
    whose status changed ``(B, N)``. A world in which an alive car becomes non-physical
    stops at that substep, unchecked, with the car marked in ``bad (B, N)``.

    ``tables``: ``rk_a, rk_b, n_stages, remain, park, active, prm, car, states, steer,
    steer_cmd, speed_cmd, alive, finished, crashed, collision, collided_with, event_time,
    substeps, hist, hist_n, pv, pn, pbox, nq, bounds, bad`` (the module doc)."""
    return _STEP_WORLDS[method](n_sub, h, *tables)  # type: ignore[no-any-return]


@jit
def collision_masks(
    b: int,
    car: FloatArray,
    states: FloatArray,
    present: BoolArray,
    pv: FloatArray,
    pn: IntArray,
    pbox: FloatArray,
    nq: IntArray,
    bounds: FloatArray,
) -> tuple[BoolArray, BoolArray, BoolArray]:
    """``(hit_obstacle, out_of_bounds, hit_car)`` of world ``b``'s current poses (every car;
    cars collide with the ``present (N,)`` ones)."""
    n = states.shape[1]
    cc = empty((n, 4, 2), np.float64)
    for j in range(n):
        _corners_of(b, car, states, j, cc)
    hit_obs = np.zeros(n, dtype=np.bool_)
    oob = np.zeros(n, dtype=np.bool_)
    hit_car = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        hit_obs[i] = rect_hits_obstacles(cc, i, pv, pn, pbox, nq, b)
        oob[i] = out_of_bounds(cc, i, bounds, b)
        for j in range(n):
            if j != i and present[j] and rects_overlap(cc, i, j):
                hit_car[i] = True
                break
    return hit_obs, oob, hit_car
