"""The integrator interface shared by every fixed-step method."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

from dsbp_env._util.types import FloatArray

RHS = Callable[[FloatArray], FloatArray]
"""Right-hand side ``f(x) -> dx/dt`` of a batch ``x`` of shape ``(N, d)`` (inputs held fixed)."""
JacobianFn = Callable[[FloatArray], FloatArray]
"""Jacobian ``J(x) -> df/dx`` of shape ``(N, d, d)`` for a batch ``x`` of shape ``(N, d)``."""


class ConvergenceError(RuntimeError):
    """An implicit method's Newton iteration did not converge within its iteration cap."""


class Integrator(ABC):
    """One fixed step ``x_{n+1} = Phi_h(x_n)`` of an ODE solver, vectorised over a batch.

    Attributes:
        name: registry name of the method (e.g. ``"rk4"``).
        order: classical order of accuracy ``p`` (global error ``O(h^p)``).
        implicit: whether a step solves a nonlinear system (then ``jac`` is used).
    """

    name: str = ""
    order: int = 0
    implicit: bool = False

    @abstractmethod
    def step(self, f: RHS, x: FloatArray, h: float, jac: JacobianFn | None = None) -> FloatArray:
        """Advance the batch ``x`` ``(N, d)`` by one step ``h`` [s] of ``dx/dt = f(x)``.

        ``jac`` (optional) returns the Jacobian ``(N, d, d)``; explicit methods ignore it and
        implicit methods fall back to batched finite differences when it is ``None``.
        """

    def reset(self) -> None:  # noqa: B027 (deliberately a no-op default)
        """Forget any history (multistep methods); a no-op for one-step methods."""

    @property
    def rhs_evaluations(self) -> int:
        """Number of calls of ``f`` made since construction (for cost accounting)."""
        return self._n_rhs

    _n_rhs: int = 0

    def _call(self, f: RHS, x: FloatArray) -> FloatArray:
        self._n_rhs += 1
        return f(x)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, order={self.order})"
