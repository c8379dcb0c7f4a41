"""Batched finite-difference Jacobian of a right-hand side."""

from __future__ import annotations

import numpy as np

from dsbp_env._util.types import FloatArray
from dsbp_env.integrators.base import RHS

_SQRT_EPS = float(np.sqrt(np.finfo(np.float64).eps))


def finite_difference_jacobian(f: RHS, x: FloatArray, fx: FloatArray | None = None) -> FloatArray:
    """Forward-difference Jacobian ``df/dx`` ``(N, d, d)`` of ``f`` at the batch ``x`` ``(N, d)``.

    One call of ``f`` per state component (each on the whole batch, so ``d`` calls, no loop over
    ``N``); the perturbation is ``sqrt(eps) * max(1, |x_j|)``. ``fx = f(x)`` may be passed to
    save a call. Relative accuracy is about ``1e-8``, enough for Newton iterations.
    """
    x = np.asarray(x, dtype=np.float64)
    if fx is None:
        fx = f(x)
    n, d = x.shape
    jac = np.empty((n, d, d))
    for j in range(d):
        dx = _SQRT_EPS * np.maximum(1.0, np.abs(x[:, j]))
        xp = x.copy()
        xp[:, j] += dx
        dx = xp[:, j] - x[:, j]  # the exactly representable perturbation
        jac[:, :, j] = (f(xp) - fx) / dx[:, None]
    return jac
