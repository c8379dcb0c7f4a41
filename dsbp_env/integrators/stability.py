"""Linear stability of the integrators: growth factors and step limits along an eigenvalue."""

from __future__ import annotations

from functools import cache

import numpy as np
from numpy.typing import NDArray

from dsbp_env.integrators.tableaus import TABLEAUS

_AB4_BETA = np.array([55.0, -59.0, 37.0, -9.0]) / 24.0


def amplification(method: str, z: complex) -> float:
    """Spectral radius of the method's one-step map for ``y' = lambda y`` at ``z = h lambda``.

    Runge-Kutta: ``|R(z)|`` of the stability polynomial; backward Euler ``1/|1 - z|``;
    trapezoidal ``|(1 + z/2)/(1 - z/2)|``; AB4: the largest root modulus of
    ``zeta^4 - zeta^3 - z (55 zeta^3 - 59 zeta^2 + 37 zeta - 9)/24``. Stable iff <= 1.
    """
    z = complex(z)
    if method in TABLEAUS:
        return float(abs(TABLEAUS[method].stability_function(z)))
    if method == "backward_euler":
        return float(1.0 / abs(1.0 - z))
    if method == "trapezoidal":
        return float(abs((1.0 + 0.5 * z) / (1.0 - 0.5 * z)))
    if method == "ab4":
        poly = np.array([1.0, -1.0, 0.0, 0.0, 0.0], dtype=complex)
        poly[1:] -= z * _AB4_BETA
        return float(np.max(np.abs(np.roots(poly))))
    raise ValueError(f"no stability model for method {method!r}")


@cache
def _rk_polynomial(method: str) -> tuple[float, ...]:
    """Coefficients of the explicit RK stability polynomial, highest power first.

    ``R(z) = 1 + sum_k (b^T A^(k-1) 1) z^k`` (``A`` is strictly lower triangular, so finite).
    """
    tab = TABLEAUS[method]
    coeffs, v = [1.0], np.ones(tab.stages)
    for _ in range(tab.stages):
        coeffs.append(float(tab.b @ v))
        v = tab.a @ v
    return tuple(reversed(coeffs))


A_STABLE: frozenset[str] = frozenset({"backward_euler", "trapezoidal"})


def amplification_array(method: str, z: NDArray[np.complex128]) -> NDArray[np.float64]:
    """:func:`amplification` for an array of ``z = h lambda`` at once (same shape as ``z``)."""
    z = np.asarray(z, dtype=np.complex128)
    if method in TABLEAUS:
        out = np.zeros_like(z)
        for c in _rk_polynomial(method):  # Horner, highest power first
            out = out * z + c
        return np.abs(out)
    if method == "backward_euler":
        return 1.0 / np.abs(1.0 - z)
    if method == "trapezoidal":
        return np.abs((1.0 + 0.5 * z) / (1.0 - 0.5 * z))
    if method == "ab4":
        # companion matrices of zeta^4 + c1 zeta^3 + c2 zeta^2 + c3 zeta + c4
        flat = z.ravel()
        comp = np.zeros((flat.size, 4, 4), dtype=np.complex128)
        comp[:, 0, 0] = 1.0 + flat * _AB4_BETA[0]
        comp[:, 0, 1:] = flat[:, None] * _AB4_BETA[1:]
        comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
        return np.max(np.abs(np.linalg.eigvals(comp)), axis=-1).reshape(z.shape)
    raise ValueError(f"no stability model for method {method!r}")


def stability_limit(
    method: str, lam: complex, h_search: float = 2.0, resolution: float = 1e-3
) -> float:
    """Largest ``h`` [s] such that every step in ``(0, h]`` is linearly stable for ``lambda``.

    Scans ``h`` on a grid of ``resolution`` up to ``h_search`` and refines the first crossing of
    ``amplification = 1`` by bisection; returns ``inf`` if no crossing is found (A-stable).
    """
    lam = complex(lam)
    grid = np.arange(resolution, h_search + resolution, resolution)
    growth = np.array([amplification(method, h * lam) for h in grid])
    unstable = np.flatnonzero(growth > 1.0 + 1e-12)
    if unstable.size == 0:
        return float("inf")
    i = int(unstable[0])
    lo = 0.0 if i == 0 else float(grid[i - 1])
    hi = float(grid[i])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if amplification(method, mid * lam) > 1.0 + 1e-12:
            hi = mid
        else:
            lo = mid
    return lo
