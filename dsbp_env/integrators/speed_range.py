"""The largest linearly stable substep of an integrator for a car over a whole speed range.

With ``v_x`` held (the env's acceleration only moves it slowly) the lateral states ``(v_y, r)``
of the model in :mod:`dsbp_env.vehicle.dynamics` obey an exactly linear system at each speed::

    d(v_y, r)/dt = A(v_x, delta) (v_y, r) + b(v_x, delta)
    A = (1 - w(v_x)) A_kin + w(v_x) A_dyn(v_x, delta)

where ``A_kin = -I / kinematic_relaxation_time`` (the kinematic branch relaxes both states to
their no-slip values), ``A_dyn`` is :func:`dsbp_env.vehicle.dynamics.lateral_jacobian` and ``w``
is the smoothstep weight :func:`dsbp_env.vehicle.dynamics.dynamic_weight`. The other states
(``X, Y, theta, v_x``) add only zero eigenvalues. ``A_dyn``'s eigenvalues grow like
``C_alpha / (m v_x)`` as the speed falls, so the binding speed is usually inside the blend band,
not at the top speed.

A fixed-step method with step ``h`` is linearly stable when every ``h lambda`` lies in its
stability region. :func:`max_stable_substep` returns the largest ``h`` for which that holds for
every eigenvalue at every speed in ``[0, v_max]`` and every steer ``|delta| <= max_steer``:
a grid search over (speed, steer), each eigenvalue's limit found along its ray by a scan and a
bisection, then a bounded refinement in speed around the binding grid point (Brent's
minimisation, :func:`bounded_minimum`). Eigenvalues with
``Re lambda >= 0`` (an oversteering car beyond its critical speed grows physically) are not
counted. The A-stable implicit methods return ``inf``. Results are cached per argument set.
Reverse (``v_x < 0``) has ``w = 0``, so ``A = A_kin`` as at ``v_x = 0``: the limit over
``[0, v_max]`` holds for the reverse gear as well.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from dsbp_env.integrators.stability import A_STABLE, amplification_array
from dsbp_env.vehicle.dynamics import dynamic_weight, lateral_jacobian
from dsbp_env.vehicle.params import DEFAULT_PARAMS, VehicleParams

_RHO = np.arange(1, 601) * 0.02  # |h lambda| scanned along each ray (explicit regions: < 12)
_CHUNK = 25  # ray points evaluated per pass
_TOL = 1e-12  # growth factor above 1 + _TOL counts as unstable
_N_STEER = 5  # steer angles in [0, max_steer] (A depends on delta through cos(delta) only)
_XATOL = 1e-6  # absolute speed tolerance of the refinement [m/s]
_GOLD = 0.5 * (3.0 - math.sqrt(5.0))  # golden-section fraction
_SQRT_EPS = math.sqrt(2.2e-16)


@dataclass(frozen=True)
class SpeedRangeLimit:
    """The binding case of :func:`speed_range_limit`: the step [s], speed [m/s], steer [rad]."""

    substep: float  # largest stable step [s] (inf for A-stable methods)
    speed: float  # v_x at which the limit binds [m/s] (nan if none)
    steer: float  # |delta| at which the limit binds [rad] (nan if none)
    eigenvalue: complex  # the binding eigenvalue of A [1/s]


def lateral_matrix(
    vx: float, steer: float, params: VehicleParams = DEFAULT_PARAMS
) -> NDArray[np.float64]:
    """The blended 2x2 matrix ``A`` of ``d(v_y, r)/dt`` at speed ``vx`` [m/s] and steer [rad]."""
    w = float(dynamic_weight(np.float64(vx), params))
    a_kin = -np.eye(2) / params.kinematic_relaxation_time
    return (1.0 - w) * a_kin + w * lateral_jacobian(vx, steer, params)


def ray_limits(method: str, lam: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Largest ``h`` [s] with ``h' lambda`` stable for all ``h' <= h``, per eigenvalue (vectorized).

    ``inf`` for eigenvalues with ``Re lambda >= 0`` and where no crossing is found.
    """
    lam = np.asarray(lam, dtype=np.complex128).ravel()
    out = np.full(lam.size, np.inf)
    ok = lam.real < 0.0
    if not ok.any():
        return out
    d = lam[ok] / np.abs(lam[ok])
    hi = np.full(d.size, np.inf)
    lo = np.zeros(d.size)
    for start in range(0, _RHO.size, _CHUNK):  # scan outwards until every ray has crossed
        todo = np.flatnonzero(np.isinf(hi))
        if todo.size == 0:
            break
        rho = _RHO[start : start + _CHUNK]
        bad = amplification_array(method, d[todo, None] * rho[None, :]) > 1.0 + _TOL
        hit = bad.any(axis=1)
        first = np.argmax(bad, axis=1)[hit]
        hi[todo[hit]] = rho[first]
        lo[todo[hit]] = np.where(
            first > 0, rho[np.maximum(first - 1, 0)], _RHO[start - 1] if start else 0.0
        )
    found = np.isfinite(hi)
    hi = np.where(found, hi, 1.0)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        unstable = amplification_array(method, d * mid) > 1.0 + _TOL
        hi = np.where(unstable, mid, hi)
        lo = np.where(unstable, lo, mid)
    limits = np.where(found, lo, np.inf) / np.abs(lam[ok])
    out[ok] = limits
    return out


def bounded_minimum(
    f: Callable[[float], float], a: float, b: float, xatol: float = _XATOL, max_iter: int = 500
) -> tuple[float, float]:
    """``(x, f(x))`` of a local minimum of ``f`` on ``[a, b]`` to within about ``xatol``.

    Brent's method: golden-section steps, replaced by a parabola through the three best points
    when that parabola's minimum falls inside the bracket and the step shrinks fast enough;
    ``f`` is never evaluated closer than the tolerance to a previous point or to the ends.
    """
    if not (math.isfinite(a) and math.isfinite(b) and a <= b):
        raise ValueError(f"bounded_minimum: need finite a <= b, got [{a!r}, {b!r}]")
    x = w = v = a + _GOLD * (b - a)
    fx = fw = fv = f(x)
    step = prev = 0.0  # last step and the one before it
    for _ in range(max_iter):
        mid = 0.5 * (a + b)
        tol = _SQRT_EPS * abs(x) + xatol / 3.0
        if abs(x - mid) <= 2.0 * tol - 0.5 * (b - a):
            break
        golden = True
        if abs(prev) > tol:  # try the parabola through (v, w, x)
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            if abs(p) < abs(0.5 * q * prev) and q * (a - x) < p < q * (b - x):
                prev, step = step, p / q
                golden = False
                u = x + step
                if u - a < 2.0 * tol or b - u < 2.0 * tol:  # too close to an end
                    step = math.copysign(tol, mid - x)
        if golden:
            prev = (a if x >= mid else b) - x
            step = _GOLD * prev
        u = x + (step if abs(step) >= tol else math.copysign(tol, step))
        fu = f(u)
        if fu <= fx:
            if u >= x:
                a = x
            else:
                b = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v in (x, w):
                v, fv = u, fu
    return x, fx


def _speed_grid(params: VehicleParams, v_max: float) -> NDArray[np.float64]:
    lo, hi = params.kinematic_speed_low, params.kinematic_speed_high
    pts = [np.array([0.0]), np.linspace(lo, hi, 41)]
    if v_max > hi:
        pts.append(np.geomspace(hi, v_max, 41))
    grid = np.unique(np.concatenate(pts))
    return np.append(grid[grid < v_max], v_max)


def _limit_at(method: str, params: VehicleParams, vx: float, steer: float) -> float:
    eig = np.linalg.eigvals(lateral_matrix(vx, steer, params))
    return float(ray_limits(method, eig).min())


@lru_cache(maxsize=256)
def speed_range_limit(
    method: str,
    params: VehicleParams = DEFAULT_PARAMS,
    v_max: float | None = None,
    max_steer: float | None = None,
) -> SpeedRangeLimit:
    """The binding (step, speed, steer, eigenvalue) of :func:`max_stable_substep`."""
    v_max = params.max_speed if v_max is None else float(v_max)
    max_steer = params.max_steer if max_steer is None else float(max_steer)
    if not (math.isfinite(v_max) and v_max >= 0.0):
        raise ValueError(f"v_max must be finite and >= 0, got {v_max!r}")
    if method in A_STABLE:
        return SpeedRangeLimit(math.inf, math.nan, math.nan, complex(math.nan))
    speeds = _speed_grid(params, v_max)
    steers = np.linspace(0.0, max_steer, _N_STEER)
    mats = np.array([[lateral_matrix(v, s, params) for s in steers] for v in speeds])
    eig = np.linalg.eigvals(mats)  # (n_speed, n_steer, 2)
    h = ray_limits(method, eig).reshape(eig.shape).min(axis=-1)
    i, j = np.unravel_index(int(np.argmin(h)), h.shape)
    best_v, best_h = float(speeds[i]), float(h[i, j])
    if math.isfinite(best_h) and 0 < i:  # refine between the neighbouring grid speeds
        a, b = float(speeds[i - 1]), float(speeds[min(i + 1, speeds.size - 1)])
        v_ref, h_ref = bounded_minimum(lambda v: _limit_at(method, params, v, steers[j]), a, b)
        if h_ref < best_h:
            best_v, best_h = float(v_ref), float(h_ref)
    eig_best = np.linalg.eigvals(lateral_matrix(best_v, steers[j], params))
    binding = eig_best[int(np.argmin(ray_limits(method, eig_best)))]
    return SpeedRangeLimit(best_h, best_v, float(steers[j]), complex(binding))


def max_stable_substep(
    method: str,
    params: VehicleParams = DEFAULT_PARAMS,
    v_max: float | None = None,
    max_steer: float | None = None,
) -> float:
    """Largest step [s] at which ``method`` is linearly stable for every speed in ``[0, v_max]``.

    ``v_max`` defaults to ``params.max_speed`` [m/s] and ``max_steer`` to ``params.max_steer``
    [rad]. ``inf`` for the A-stable implicit methods (``backward_euler``, ``trapezoidal``).
    """
    return speed_range_limit(method, params, v_max, max_steer).substep
