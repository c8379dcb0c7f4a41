"""Fixed-step integrators for the bicycle model, selectable by name, plus adaptive Dormand-Prince.

``INTEGRATORS`` lists the eight methods; ``get_integrator(name)`` returns a fresh
:class:`Integrator` with ``step(f, x, h, jac=None)`` and ``reset()``; ``integrate(...)`` runs the
vehicle model for ``n_steps`` steps. ``integrate_adaptive`` / ``solve_dopri5_adaptive`` are the
error-controlled Dormand-Prince 5(4). ``max_stable_substep(name, params)`` is the largest
linearly stable fixed step over the car's whole speed range.
"""

from dsbp_env.integrators.adaptive import AdaptiveResult, integrate_adaptive, solve_dopri5_adaptive
from dsbp_env.integrators.base import RHS, ConvergenceError, Integrator, JacobianFn
from dsbp_env.integrators.explicit import ExplicitRungeKutta
from dsbp_env.integrators.implicit import NEWTON_MAX_ITER, NEWTON_TOL, BackwardEuler, Trapezoidal
from dsbp_env.integrators.jacobian import finite_difference_jacobian
from dsbp_env.integrators.multistep import AdamsBashforth4
from dsbp_env.integrators.registry import (
    INTEGRATORS,
    get_integrator,
    integrate,
    integrate_to,
    march,
    step_sequence,
)
from dsbp_env.integrators.rhs import vehicle_rhs
from dsbp_env.integrators.speed_range import (
    SpeedRangeLimit,
    max_stable_substep,
    speed_range_limit,
)
from dsbp_env.integrators.stability import A_STABLE, amplification, stability_limit
from dsbp_env.integrators.tableaus import TABLEAUS, ButcherTableau

__all__ = [
    "A_STABLE",
    "INTEGRATORS",
    "NEWTON_MAX_ITER",
    "NEWTON_TOL",
    "RHS",
    "TABLEAUS",
    "AdamsBashforth4",
    "AdaptiveResult",
    "BackwardEuler",
    "ButcherTableau",
    "ConvergenceError",
    "ExplicitRungeKutta",
    "Integrator",
    "JacobianFn",
    "SpeedRangeLimit",
    "Trapezoidal",
    "amplification",
    "finite_difference_jacobian",
    "get_integrator",
    "integrate",
    "integrate_adaptive",
    "integrate_to",
    "march",
    "max_stable_substep",
    "solve_dopri5_adaptive",
    "speed_range_limit",
    "stability_limit",
    "step_sequence",
    "vehicle_rhs",
]
