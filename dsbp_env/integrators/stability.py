"""Linear stability of the integrators: growth factors and step limits along an eigenvalue."""

from __future__ import annotations

import numpy as np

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
