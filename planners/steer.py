"""Steering law, batched propagation and the swept-motion inflation used by the RRT planners.

Steering law (closed loop: re-computed from the current state at every integration step and
held over the step). A pure-pursuit arc toward the sample: heading error
``alpha = wrap(atan2(dy, dx) - theta)``, look-ahead
``L_d = min(distance to sample, lookahead)`` (``lookahead`` defaults to the reach of one
extension, ``v_x * horizon``), curvature ``kappa = 2 sin(alpha) / L_d`` (``sign(alpha) * inf``
when the sample is behind, ``|alpha| > pi / 2``). The angle that holds that curvature in steady
state on the linear-tire bicycle is ``delta = atan(kappa L) + K_us v_x^2 kappa`` (understeer
gradient ``K_us``), clipped to ``[-max_steer, max_steer]``. In reverse (``v_x < 0``, see
:mod:`planners.gears`) the heading error is taken from the direction of motion ``theta + pi``
and the kinematic bicycle backwards needs ``delta = -atan(kappa L)``.

Propagation. All members of a round are integrated in one ``(R, 6)`` batch. Each planner step
``dt`` (default 0.1 s) is ``n_sub`` substeps of ``h = dt / n_sub`` of the
``dsbp_env.integrators`` method (default rk4), exactly as
``integrate(method, x, steer, dt / n_sub, n_sub)`` would; the stored inputs are the per-step
angles, so re-integrating them that way reproduces the states (a multistep method such as ab4
restarts at every planner step under this scheme). ``n_sub`` comes from the linear stability
rule (:func:`stable_substeps`): the planner holds ``v_x`` at the nominal speed, so the binding
case is that speed, at every steer angle; at 10 m/s rk4 needs one substep (0.1 s), at 2 m/s two.

Swept motion. After each step the new state and ``n_interp - 1`` poses linearly interpolated
between the old and new state are checked, with every disc inflated by ``step_inflation``:
half the largest disc-centre chord per sub-interval (``(|dp| + o_max |dtheta|) / n_interp``),
plus twice the linear-interpolation error bound ``A dt^2 / 8`` of a point with acceleration
``A <= |v_y r| + |dv_y/dt| + v_x |r| + (|dr/dt| + r^2) o_max`` (finite differences over the
step, maxima of the two end states), plus ``o_max dtheta^2 / 8`` for interpolating the heading
(``o_max`` the largest disc offset from the centre of gravity). The dense exact-geometry test
of returned paths checks that this bound holds.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dsbp_env.integrators import Integrator, get_integrator, integrate
from dsbp_env.integrators.explicit import ExplicitRungeKutta
from dsbp_env.integrators.speed_range import lateral_matrix, ray_limits
from dsbp_env.vehicle.dynamics import bicycle_dynamics
from dsbp_env.vehicle.model import param_row
from dsbp_env.vehicle.params import VehicleParams
from planners.irrt_kernels import (
    DONE,
    NEED_TILE,
    S_GOAL_R2,
    S_GX,
    S_GY,
    extend_steps,
    field_view,
    finish_step,
    settings_row,
)
from planners.validity import DistanceFieldChecker


def wrap_angle(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wrap angles to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def steering_toward(
    states: NDArray[np.float64],
    target: NDArray[np.float64],
    params: VehicleParams,
    lookahead: float,
) -> NDArray[np.float64]:
    """(K,) steering angles [rad] from states (K, 6) toward targets (2,) or (K, 2)."""
    tgt = np.asarray(target, dtype=np.float64)
    dx = tgt[..., 0] - states[:, 0]
    dy = tgt[..., 1] - states[:, 1]
    alpha = wrap_angle(np.arctan2(dy, dx) - states[:, 2])
    v = states[:, 3]
    back = v < 0.0  # reverse: pursue along the direction of motion, theta + pi
    if back.any():
        alpha = np.where(back, wrap_angle(alpha + np.pi), alpha)
    ld = np.clip(np.hypot(dx, dy), 1e-6, lookahead)
    kappa = np.where(np.abs(alpha) < np.pi / 2, 2.0 * np.sin(alpha) / ld, np.sign(alpha) * 1e3)
    delta = np.arctan(kappa * params.wheelbase) + params.understeer_gradient * v * v * kappa
    if back.any():  # kinematic backwards: path curvature -tan(delta) / L, no understeer
        delta = np.where(back, -np.arctan(kappa * params.wheelbase), delta)
    return np.clip(delta, -params.max_steer, params.max_steer)


SUBSTEP_SAFETY = 0.9  # substeps are at most this fraction of the linear stability limit
_N_STEER = 7  # steer angles in [0, max_steer] checked by stable_substeps


@functools.lru_cache(maxsize=256)
def stable_step(method: str, params: VehicleParams, speed: float) -> float:
    """Largest linearly stable step [s] of ``method`` at the constant speed ``v_x`` [m/s].

    The lateral states obey ``d(v_y, r)/dt = A(v_x, delta) (v_y, r) + b`` exactly when ``v_x``
    is held (``dsbp_env.integrators.speed_range.lateral_matrix``, kinematic blend included); the
    limit is the least over the eigenvalues of ``A`` at every steer in ``[0, max_steer]`` of the
    step that keeps ``h lambda`` in the method's stability region (``inf``: A-stable).
    Cached (a pure function of its arguments; every path planner asks for it).
    """
    steers = np.linspace(0.0, params.max_steer, _N_STEER)
    eig = np.array(
        [np.linalg.eigvals(lateral_matrix(float(speed), float(d), params)) for d in steers]
    )
    return float(ray_limits(method, eig).min())


def stable_substeps(method: str, params: VehicleParams, speed: float, dt: float) -> int:
    """Substeps per planner step ``dt`` [s]: ``ceil(dt / (0.9 stable_step))`` (at least 1)."""
    limit = stable_step(method, params, speed)
    if not np.isfinite(limit):
        return 1
    return max(1, int(np.ceil(dt / (SUBSTEP_SAFETY * limit) - 1e-12)))


def propagate(
    states: NDArray[np.float64],
    steer: NDArray[np.float64],
    params: VehicleParams,
    dt: float,
    n_steps: int,
    method: str = "rk4",
    n_sub: int = 1,
) -> NDArray[np.float64]:
    """(n_steps + 1, K, 6) states every ``dt`` from (K, 6) with constant steer (K,).

    Each step of ``dt`` is ``n_sub`` substeps of ``dt / n_sub``; the initial row is included.
    """
    traj = integrate(
        method, states, steer, dt / n_sub, n_steps * n_sub, params=params, return_trajectory=True
    )
    return traj[::n_sub]


@dataclass
class Extensions:
    """The outcome of extending a batch of R members toward their samples."""

    traj: NDArray[np.float64]  # (n + 1, R, 6) states, initial row included
    steer: NDArray[np.float64]  # (n, R) steering angle held over each step [rad]
    n_used: NDArray[np.int64]  # (R,) steps of each extension (its end state is traj[n_used])
    ok: NDArray[np.bool_]  # (R,) collision-free (over its n_used steps) and finite
    goal_step: NDArray[np.int64]  # (R,) first step whose state is in the goal disc, or -1


def step_inflation(
    x0: NDArray[np.float64], x1: NDArray[np.float64], dt: float, offset_max: float, n_interp: int
) -> NDArray[np.float64]:
    """(R,) inflation [m] covering the true motion between the checked poses of one step."""
    dp = np.hypot(x1[:, 0] - x0[:, 0], x1[:, 1] - x0[:, 1])
    dth = np.abs(x1[:, 2] - x0[:, 2])
    chord = dp + offset_max * dth
    r = np.maximum(np.abs(x0[:, 5]), np.abs(x1[:, 5]))
    vy = np.maximum(np.abs(x0[:, 4]), np.abs(x1[:, 4]))
    vx = np.maximum(np.abs(x0[:, 3]), np.abs(x1[:, 3]))
    dvy = np.abs(x1[:, 4] - x0[:, 4]) / dt
    dr = np.abs(x1[:, 5] - x0[:, 5]) / dt
    accel = vy * r + dvy + vx * r + (dr + r * r) * offset_max
    return 0.5 * chord / n_interp + accel * dt * dt / 4.0 + offset_max * dth * dth / 8.0


def _advance(
    integrator: Integrator,
    x: NDArray[np.float64],
    d: NDArray[np.float64],
    params: VehicleParams,
    h: float,
    n_sub: int,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """One planner step of ``n_sub`` integrator sub-steps; non-finite members stay put."""
    integrator.reset()  # what a fresh integrate(method, x, d, h, n_sub) call does

    def rhs(z: NDArray[np.float64]) -> NDArray[np.float64]:
        return bicycle_dynamics(z, d, params)

    x_new = x
    for _ in range(n_sub):
        x_new = np.asarray(integrator.step(rhs, x_new, h), dtype=np.float64)
    finite = np.isfinite(x_new).all(axis=1)
    return np.where(finite[:, None], x_new, x), finite


def _step_free(
    checker: DistanceFieldChecker,
    x: NDArray[np.float64],
    x_new: NDArray[np.float64],
    w: NDArray[np.float64],
    dt: float,
    off: float,
    n_interp: int,
) -> NDArray[np.bool_]:
    """Whether the step from ``x`` to ``x_new`` (R, 6) is collision-free, per member."""
    p0, p1 = x[:, :3], x_new[:, :3].copy()
    p1[:, 2] = p0[:, 2] + wrap_angle(p1[:, 2] - p0[:, 2])
    poses = p0 + w * (p1 - p0)  # (q, R, 3): interpolated poses and the new state
    extra = step_inflation(x, x_new, dt, off, n_interp)
    return checker.is_valid(poses, extra).all(axis=0)


def _in_goal(
    running: NDArray[np.bool_],
    x_new: NDArray[np.float64],
    goal: NDArray[np.float64],
    goal_radius: float,
    end_allowed: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None,
) -> NDArray[np.bool_]:
    """Running members inside the goal disc (and allowed to end there by ``end_allowed``)."""
    gx, gy = x_new[:, 0] - goal[0], x_new[:, 1] - goal[1]
    in_goal = running & (gx * gx + gy * gy <= goal_radius * goal_radius)
    if end_allowed is not None and in_goal.any():
        in_goal[in_goal] &= end_allowed(x_new[in_goal])
    return in_goal


def _buffers(
    states: NDArray[np.float64], n_max: int
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.bool_],
    NDArray[np.int64],
]:
    """extend_batch's outputs before the first step: trajectory (from ``states``), steering,
    steps used, validity and goal step (-1: not reached)."""
    r = states.shape[0]
    traj = np.empty((n_max + 1, r, 6))
    traj[0] = states
    steer = np.zeros((n_max, r))
    n_used = np.zeros(r, dtype=np.int64)
    ok = np.ones(r, dtype=bool)
    goal_step = np.full(r, -1, dtype=np.int64)
    return traj, steer, n_used, ok, goal_step


def _extend_compiled(
    states: NDArray[np.float64],
    targets: NDArray[np.float64],
    n_limit: NDArray[np.int64],
    checker: DistanceFieldChecker,
    params: VehicleParams,
    step: tuple[float, int, NDArray[np.float64], float, int],
    integrator: ExplicitRungeKutta,
    lookahead: float | NDArray[np.float64],
    end_allowed: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None,
    deadline: float,
) -> Extensions:
    """:func:`extend_batch` by the compiled kernel (explicit Runge-Kutta methods)."""
    dt, n_interp, goal, goal_radius, n_sub = step
    r, n_max = states.shape[0], int(n_limit.max())
    traj, steer, n_used, ok, goal_step = _buffers(states, n_max)
    running = n_limit > 0
    tab = integrator.tableau
    n_st = int(np.flatnonzero(tab.b)[-1]) + 1  # trailing zero-weight stages are skipped
    a = np.ascontiguousarray(tab.a[:n_st, :n_st], dtype=np.float64)
    b = np.ascontiguousarray(tab.b[:n_st], dtype=np.float64)
    prm = param_row(params)[None]
    offsets = np.ascontiguousarray(checker.disc_offsets, dtype=np.float64)
    goal4 = (float(goal[0]), float(goal[1]), float(goal_radius), end_allowed is not None)
    car = (params.wheelbase, params.understeer_gradient, params.max_steer)
    par = settings_row(dt, n_sub, n_interp, goal4, car, checker)
    look = np.ascontiguousarray(np.broadcast_to(lookahead, (r,)), dtype=np.float64)
    reach2 = (np.abs(states[:, 3]) * dt) ** 2
    tg = np.ascontiguousarray(targets, dtype=np.float64)
    args = (tg, n_limit, look, reach2, prm, a, b, offsets)
    i = last = 0
    with np.errstate(over="ignore", invalid="ignore"):
        while True:
            slot, dense, store, _ = field_view(checker)
            i, code, key = extend_steps(
                i, traj, steer, n_used, ok, running, goal_step, *args, slot, dense, store, par
            )
            last = i
            if code == DONE:
                break
            if code == NEED_TILE:
                if time.perf_counter() >= deadline:
                    break  # no new tile past the deadline
                checker.tiles.build_tile(key)
            else:  # NEED_END after step i: the goal disc counts only where the caller allows
                last = i = i + 1
                if not _finish_end(i, traj, n_used, running, goal_step, args, par, end_allowed):
                    break
                if i >= n_max:
                    break
            if time.perf_counter() >= deadline:
                break
    ok &= n_used > 0
    return Extensions(traj[: last + 1], steer[:last], n_used, ok, goal_step)


def _finish_end(
    i: int,
    traj: NDArray[np.float64],
    n_used: NDArray[np.int64],
    running: NDArray[np.bool_],
    goal_step: NDArray[np.int64],
    args: tuple,
    par: NDArray[np.float64],
    end_allowed: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None,
) -> bool:
    """End of step ``i - 1`` with ``end_allowed`` asked about the members in the goal disc;
    True if any member still runs."""
    tg, n_limit, _, reach2 = args[:4]
    x = traj[i]
    ex, ey = x[:, 0] - par[S_GX], x[:, 1] - par[S_GY]
    ask = running & (ex * ex + ey * ey <= par[S_GOAL_R2])
    end_ok = np.ones(x.shape[0], dtype=bool)
    if ask.any() and end_allowed is not None:
        end_ok[ask] = end_allowed(x[ask])
    return bool(
        finish_step(i - 1, traj, n_used, running, goal_step, tg, n_limit, reach2, par, end_ok)
    )


def extend_batch(
    states: NDArray[np.float64],
    targets: NDArray[np.float64],
    n_limit: NDArray[np.int64],
    checker: DistanceFieldChecker,
    params: VehicleParams,
    dt: float,
    method: str,
    lookahead: float,
    n_interp: int,
    goal: NDArray[np.float64],
    goal_radius: float,
    n_sub: int = 1,
    end_allowed: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None = None,
    deadline: float = math.inf,
    compiled: bool = True,
) -> Extensions:
    """Steer every member (R, 6) toward its target (R, 2) for at most ``n_limit`` (R,) steps.

    Closed loop: the pure-pursuit angle is re-computed every step and held over it; the whole
    batch is advanced one planner step at a time (the same arithmetic as one
    ``integrate(method, x, steer, dt / n_sub, n_sub)`` call, without its validation) and
    checked with one validity call per step (the new state and ``n_interp - 1`` interpolated
    poses, inflated by ``step_inflation``). A member stops when it collides, reaches its
    target (within one step of travel), enters the goal disc or uses up ``n_limit``; the loop
    ends as soon as every member has stopped, or at ``deadline`` (``time.perf_counter()``
    seconds; the steps made so far are kept).

    Explicit Runge-Kutta methods (rk4, the default, and the other tableau methods) run in
    the compiled kernel :func:`planners.irrt_kernels.extend_steps` (the same steps, with the
    deadline checked whenever the kernel returns to build a tile of the field, and at the
    end); the other integrators in NumPy, step by step. Past ``n_used`` a member's rows are
    not meaningful (the kernel repeats its last state there). ``compiled=False`` takes the
    NumPy steps for every method (the reference the kernel is tested against).
    """
    n_max = int(n_limit.max())
    integrator = get_integrator(method)
    if compiled and isinstance(integrator, ExplicitRungeKutta) and n_max > 0:
        return _extend_compiled(
            states,
            targets,
            n_limit,
            checker,
            params,
            (dt, n_interp, goal, goal_radius, n_sub),
            integrator,
            lookahead,
            end_allowed,
            deadline,
        )
    traj, steer, n_used, ok, goal_step = _buffers(states, n_max)
    running = n_limit > 0
    reach2 = (np.abs(states[:, 3]) * dt) ** 2
    off = float(np.max(np.abs(checker.disc_offsets)))
    w = (np.arange(1, n_interp + 1) / n_interp)[:, None, None]  # (q, 1, 1)
    x = states
    last = 0
    h = dt / n_sub
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(n_max):
            d = steering_toward(x, targets, params, lookahead)
            x_new, finite = _advance(integrator, x, d, params, h, n_sub)
            traj[i + 1] = x_new
            steer[i] = d
            last = i + 1
            free = _step_free(checker, x, x_new, w, dt, off, n_interp) & finite
            ok &= free | ~running
            running &= free
            n_used += running
            in_goal = _in_goal(running, x_new, goal, goal_radius, end_allowed)
            goal_step[in_goal & (goal_step < 0)] = i + 1
            tx, ty = x_new[:, 0] - targets[:, 0], x_new[:, 1] - targets[:, 1]
            running &= ~in_goal & (tx * tx + ty * ty > reach2) & (n_used < n_limit)
            x = x_new
            if not running.any() or time.perf_counter() >= deadline:
                break
    ok &= n_used > 0
    return Extensions(traj[: last + 1], steer[:last], n_used, ok, goal_step)
