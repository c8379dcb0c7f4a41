"""Explicit Runge-Kutta steps driven by a Butcher tableau."""

from __future__ import annotations

import numpy as np

from dsbp_env.integrators.base import RHS, FloatArray, Integrator, JacobianFn
from dsbp_env.integrators.tableaus import ButcherTableau


class ExplicitRungeKutta(Integrator):
    """Fixed-step explicit Runge-Kutta method given by ``tableau`` (vectorised over the batch).

    Trailing stages with zero weight (Dormand-Prince's first-same-as-last stage) are skipped, so
    a fixed ``dopri5`` step costs six right-hand-side evaluations.
    """

    def __init__(self, tableau: ButcherTableau) -> None:
        self.tableau = tableau
        self.name = tableau.name
        self.order = tableau.order
        used = np.flatnonzero(tableau.b)
        self._n_stages = int(used[-1]) + 1

    def step(self, f: RHS, x: FloatArray, h: float, jac: JacobianFn | None = None) -> FloatArray:
        """One explicit step of size ``h`` for the batch ``x`` ``(N, d)``."""
        a, b = self.tableau.a, self.tableau.b
        ks: list[FloatArray] = []
        for i in range(self._n_stages):
            xi = x
            for j in range(i):
                if a[i, j] != 0.0:
                    xi = xi + (h * a[i, j]) * ks[j]
            ks.append(self._call(f, xi))
        out = x
        for i in range(self._n_stages):
            if b[i] != 0.0:
                out = out + (h * b[i]) * ks[i]
        return np.asarray(out, dtype=np.float64)
