"""Implicit one-step methods (backward Euler, trapezoidal) solved by batched Newton iterations."""

from __future__ import annotations

import numpy as np

from dsbp_env._util.types import FloatArray
from dsbp_env.integrators.base import RHS, ConvergenceError, Integrator, JacobianFn
from dsbp_env.integrators.jacobian import finite_difference_jacobian

NEWTON_TOL = 1e-10
"""Newton stops when every row's update satisfies ``max|dy| <= tol * (1 + max|y|)``."""
NEWTON_MAX_ITER = 25
"""Iteration cap; reaching it without convergence raises :class:`ConvergenceError`."""


class _ImplicitOneStep(Integrator):
    """Shared Newton solver for ``y = x + h * (theta f(y) + (1 - theta) f(x))``, batched.

    Iterates ``(I - theta h J) dy = -G(y_k)`` from ``y_0 = x`` with ``J`` the Jacobian from
    ``jac`` or batched forward differences. ``J`` is kept from the previous step while ``f``,
    ``h`` and the batch shape are unchanged (``reuse_jacobian=True``), and re-evaluated at the
    current iterate whenever an update shrinks by less than half, so the iteration falls back to
    full Newton where the problem is strongly nonlinear. It stops when every row satisfies
    ``max|dy| <= tol * (1 + max|y|)`` (``tol = NEWTON_TOL = 1e-10``), after at most
    ``max_iter = NEWTON_MAX_ITER = 25`` iterations; otherwise, or on a non-finite iterate, it
    raises :class:`ConvergenceError` naming the batch rows. ``last_iterations`` records the
    iterations of the last step.
    """

    implicit = True
    theta: float = 1.0

    def __init__(
        self, tol: float = NEWTON_TOL, max_iter: int = NEWTON_MAX_ITER, reuse_jacobian: bool = True
    ) -> None:
        if not (np.isfinite(tol) and tol > 0.0):
            raise ValueError(f"Newton tolerance must be finite and > 0, got {tol!r}")
        if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
            raise ValueError(f"Newton max_iter must be an int >= 1, got {max_iter!r}")
        self.tol = float(tol)
        self.max_iter = max_iter
        self.reuse_jacobian = bool(reuse_jacobian)
        self.last_iterations = 0
        self._cache: tuple[RHS, JacobianFn | None, float, tuple[int, ...], FloatArray] | None = None

    def reset(self) -> None:
        """Drop the cached Newton matrix."""
        self._cache = None

    def _matrix(
        self, f: RHS, jac: JacobianFn | None, h: float, y: FloatArray, fy: FloatArray
    ) -> FloatArray:
        if jac is None:
            j = finite_difference_jacobian(lambda z: self._call(f, z), y, fy)
        else:
            j = np.asarray(jac(y), dtype=np.float64)
            if j.shape != (*y.shape, y.shape[1]):
                raise ValueError(f"jac must return shape {(*y.shape, y.shape[1])}, got {j.shape}")
        matrix = np.eye(y.shape[1])[None] - (self.theta * h) * j
        self._cache = (f, jac, h, y.shape, matrix)
        return matrix

    def step(self, f: RHS, x: FloatArray, h: float, jac: JacobianFn | None = None) -> FloatArray:
        """One implicit step of size ``h`` for the batch ``x`` ``(N, d)``."""
        x = np.asarray(x, dtype=np.float64)
        fx = self._call(f, x)
        c = self._cache
        if (
            self.reuse_jacobian
            and c is not None
            and c[0] is f
            and c[1] is jac
            and c[2] == h
            and c[3] == x.shape
        ):
            try:
                return self._solve(f, jac, x, fx, h, c[4], fresh=False)
            except ConvergenceError:
                pass  # the kept Jacobian was too stale: retry with a fresh one
        return self._solve(f, jac, x, fx, h, self._matrix(f, jac, h, x, fx), fresh=True)

    def _solve(
        self,
        f: RHS,
        jac: JacobianFn | None,
        x: FloatArray,
        fx: FloatArray,
        h: float,
        matrix: FloatArray,
        fresh: bool,
    ) -> FloatArray:
        th = self.theta
        explicit_part = x + ((1.0 - th) * h) * fx if th != 1.0 else x
        y, fy = x.copy(), fx
        prev_size: FloatArray | None = None
        for it in range(1, self.max_iter + 1):
            residual = y - explicit_part - (th * h) * fy
            dy = np.linalg.solve(matrix, -residual[..., None])[..., 0]
            y = y + dy
            if not np.all(np.isfinite(y)):
                bad = np.flatnonzero(~np.all(np.isfinite(y), axis=1))
                raise ConvergenceError(
                    f"{self.name}: Newton iterate became non-finite at step h={h} in batch rows "
                    f"{bad[:10].tolist()} (the step is too large or the state diverged)"
                )
            size = np.max(np.abs(dy), axis=1)
            scale = self.tol * (1.0 + np.max(np.abs(y), axis=1))
            if np.all(size <= scale):
                self.last_iterations = it
                return y
            fy = self._call(f, y)
            if prev_size is not None and np.any((size > scale) & (size > 0.5 * prev_size)):
                if not fresh:
                    raise ConvergenceError(f"{self.name}: slow convergence with a kept Jacobian")
                matrix = self._matrix(f, jac, h, y, fy)
            prev_size = size
        bad = np.flatnonzero(size > scale)
        raise ConvergenceError(
            f"{self.name}: Newton did not converge in {self.max_iter} iterations at h={h} "
            f"(tol={self.tol:g}) in batch rows {bad[:10].tolist()}; largest update "
            f"{float(np.max(size)):.3g}. Use a smaller step or pass an exact Jacobian."
        )


class BackwardEuler(_ImplicitOneStep):
    """Backward (implicit) Euler ``y = x + h f(y)``: first order, L-stable.

    Newton tolerance ``NEWTON_TOL = 1e-10`` (relative update), cap ``NEWTON_MAX_ITER = 25``.
    """

    name = "backward_euler"
    order = 1
    theta = 1.0


class Trapezoidal(_ImplicitOneStep):
    """Trapezoidal rule ``y = x + h/2 (f(x) + f(y))``: second order, A-stable.

    Newton tolerance ``NEWTON_TOL = 1e-10`` (relative update), cap ``NEWTON_MAX_ITER = 25``.
    """

    name = "trapezoidal"
    order = 2
    theta = 0.5
