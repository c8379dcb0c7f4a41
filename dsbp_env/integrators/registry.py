"""Integrators by name and the vehicle-model integration entry points."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from dsbp_env._util.types import FloatArray
from dsbp_env.integrators.base import Integrator
from dsbp_env.integrators.explicit import ExplicitRungeKutta
from dsbp_env.integrators.implicit import BackwardEuler, Trapezoidal
from dsbp_env.integrators.multistep import AdamsBashforth4
from dsbp_env.integrators.rhs import vehicle_rhs
from dsbp_env.integrators.tableaus import BUTCHER6, DOPRI5, EULER, KUTTA3, RK4
from dsbp_env.integrators.validation import (
    check_input,
    check_n_steps,
    check_params,
    check_states,
    check_step,
)
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

INTEGRATORS: tuple[str, ...] = (
    "euler",
    "backward_euler",
    "trapezoidal",
    "rk3",
    "rk4",
    "rk6",
    "dopri5",
    "ab4",
)

_FACTORIES: dict[str, Callable[[], Integrator]] = {
    "euler": lambda: ExplicitRungeKutta(EULER),
    "backward_euler": BackwardEuler,
    "trapezoidal": Trapezoidal,
    "rk3": lambda: ExplicitRungeKutta(KUTTA3),
    "rk4": lambda: ExplicitRungeKutta(RK4),
    "rk6": lambda: ExplicitRungeKutta(BUTCHER6),
    "dopri5": lambda: ExplicitRungeKutta(DOPRI5),
    "ab4": AdamsBashforth4,
}


def get_integrator(name: str) -> Integrator:
    """A fresh integrator instance for ``name`` (one of :data:`INTEGRATORS`)."""
    if not isinstance(name, str):
        raise TypeError(f"integrator name must be a str, one of {INTEGRATORS}; got {name!r}")
    factory = _FACTORIES.get(name)
    if factory is None:
        raise ValueError(f"unknown integrator {name!r}; valid names: {', '.join(INTEGRATORS)}")
    return factory()


def _prepare(
    method: str,
    states: ArrayLike,
    steer: ArrayLike,
    params: VehicleParams,
    accel: ArrayLike | None,
) -> tuple[Integrator, FloatArray, Callable[[FloatArray], FloatArray]]:
    integrator = get_integrator(method)
    x = check_states(states)
    params = check_params(params)
    delta = check_input(steer, x.shape[0], "steer")
    assert delta is not None
    a = check_input(accel, x.shape[0], "accel")
    return integrator, x, vehicle_rhs(delta, params, a)


def march(
    integrator: Integrator,
    f: Callable[[FloatArray], FloatArray],
    x: FloatArray,
    steps: list[float],
    return_trajectory: bool = False,
) -> FloatArray:
    """Apply ``integrator.step`` for each step size in ``steps`` (overflow warnings muted).

    Returns the final batch, or the trajectory ``(len(steps) + 1, *x.shape)`` including ``x``.
    """
    traj = np.empty((len(steps) + 1, *x.shape)) if return_trajectory else None
    if traj is not None:
        traj[0] = x
    with np.errstate(over="ignore", invalid="ignore"):
        for i, h in enumerate(steps):
            x = integrator.step(f, x, h)
            if traj is not None:
                traj[i + 1] = x
    return traj if traj is not None else x


def integrate(
    method: str,
    states: ArrayLike,
    steer: ArrayLike,
    h: float,
    n_steps: int,
    params: VehicleParams = DEFAULT_PARAMS,
    accel: ArrayLike | None = None,
    return_trajectory: bool = False,
) -> FloatArray:
    """Integrate the bicycle model ``n_steps`` fixed steps of ``h`` [s] with inputs held.

    ``states`` is ``(N, 6)`` ordered (X, Y, theta, v_x, v_y, r); ``steer`` [rad] and ``accel``
    [m/s^2] (default 0) are scalars or ``(N,)``. Returns the final states ``(N, 6)``, or with
    ``return_trajectory=True`` every state ``(n_steps + 1, N, 6)`` including the initial one.
    Bad input (unknown method, h <= 0 or non-finite, negative or non-integer n_steps, wrong
    shapes, NaN/inf) raises ValueError/TypeError. An unstable method at a too-large step returns
    non-finite or huge values rather than raising (check ``np.isfinite``); an implicit method
    whose Newton iteration fails raises :class:`ConvergenceError`.
    """
    integrator, x, f = _prepare(method, states, steer, params, accel)
    h = check_step(h)
    n = check_n_steps(n_steps)
    return march(integrator, f, x, [h] * n, return_trajectory)


def step_sequence(h: float, t_end: float) -> list[float]:
    """Steps of ``h`` covering ``[0, t_end]``: ``floor(t_end/h)`` full steps plus a shorter one.

    A remainder below ``1e-9 h`` is absorbed (so 3.0 / 0.1 gives 30 steps, not 30 + a sliver).
    """
    h = check_step(h)
    t_end = check_step(t_end, "t_end")
    n_full = int(np.floor(t_end / h + 1e-9))
    steps = [h] * n_full
    rest = t_end - n_full * h
    if rest > 1e-9 * h:
        steps.append(rest)
    return steps


def integrate_to(
    method: str,
    states: ArrayLike,
    steer: ArrayLike,
    h: float,
    t_end: float,
    params: VehicleParams = DEFAULT_PARAMS,
    accel: ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Integrate to time ``t_end`` [s] with steps ``h`` and a shorter last step if needed.

    Returns ``(t (M,), trajectory (M, N, 6))`` including ``t = 0``. For ``ab4`` the shorter last
    step is an RK4 step (a multistep history needs equal steps).
    """
    integrator, x, f = _prepare(method, states, steer, params, accel)
    steps = step_sequence(h, t_end)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return t, march(integrator, f, x, steps, True)
