"""Settings the physics core refuses, and the non-physical-state check it runs after a step.

Two construction-time rules (a :class:`~dsbp_env.errors.ConfigError` names the setting, the
car and the limit):

* **Stability.** The fixed substep ``h`` must not exceed
  :func:`dsbp_env.integrators.max_stable_substep` of the integrator for each car's
  ``VehicleParams`` (linear stability of the lateral dynamics at every speed
  ``0 .. max_speed`` and steer ``|delta| <= max_steer``). The A-stable implicit methods have
  no limit.
* **Tunnelling.** Collisions are checked once per substep, so a car could jump over a thin
  obstacle or another car between two checks. It can only do so if, along its direction of
  travel, it moves further than its own extent plus the other body's. The core therefore
  requires, with ``TUNNELLING_FRACTION`` = 0.75 as safety margin and ``W`` the footprint
  width (its smallest extent in any direction) and ``v`` the car's ``max_speed``:

  - car vs obstacle: ``v h <= TUNNELLING_FRACTION (W + w_min)``, where ``w_min`` is the
    thinnest obstacle's width (the smallest caliper width over the convex pieces the
    collision check uses; for a convex obstacle, its minimum width);
  - car vs car: ``(v_i + v_j) h <= TUNNELLING_FRACTION (W_i + W_j)`` for every pair.

  Grazing a corner between two checks (a contact shorter than one substep) is not excluded.

At run time the compiled substep loop (``dsbp_env.core.BatchWorld.step``) flags, at every
substep and before any collision, goal or reward is computed, cars whose state is non-finite
or whose speed exceeds ``NONPHYSICAL_SPEED_FACTOR`` × ``max_speed``: the parallel environment
raises a :class:`~dsbp_env.errors.NonPhysicalStateError`, the vector environment truncates
that world and sets ``infos["nonphysical"]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from dsbp_env.errors import ConfigError
from dsbp_env.geometry.collision import ObstacleSet
from dsbp_env.geometry.polygon_kernels import caliper_width
from dsbp_env.integrators import INTEGRATORS, speed_range_limit
from dsbp_env.scenarios.scenario import Scenario

TUNNELLING_FRACTION = 0.75
NONPHYSICAL_SPEED_FACTOR = 2.0


def check_stability(scenario: Scenario, substep: float, integrator: str) -> None:
    """Refuse an integrator/substep combination that is unstable for some car."""
    if integrator not in INTEGRATORS:
        raise ConfigError(
            f"integrator: unknown integrator {integrator!r}; valid names: {', '.join(INTEGRATORS)}"
        )
    seen = set()
    for k, spec in enumerate(scenario.vehicles):
        if spec.params in seen:
            continue
        seen.add(spec.params)
        lim = speed_range_limit(integrator, spec.params)
        if substep > lim.substep:
            raise ConfigError(
                f"substep: integrator {integrator!r} is unstable at substep {substep:g} s for "
                f"vehicles[{k}] (speeds 0-{spec.params.max_speed:g} m/s): its largest stable "
                f"substep is {lim.substep:.4g} s (binding at {lim.speed:.2f} m/s); use a smaller "
                "substep or an A-stable integrator ('backward_euler', 'trapezoidal')"
            )


def thinnest_obstacle_width(pieces: ObstacleSet | Sequence[NDArray[np.float64]]) -> float:
    """The smallest caliper width [m] over convex obstacle ``pieces`` (inf if none).

    ``pieces`` is an ``ObstacleSet`` (its precomputed ``thinnest_width``) or the convex
    counter-clockwise ``(M, 2)`` pieces of the checked obstacles (``ObstacleSet.pieces``, the
    partition the collision check already holds); both use the compiled caliper width.
    """
    if isinstance(pieces, ObstacleSet):
        return pieces.thinnest_width
    return min(
        (caliper_width(np.ascontiguousarray(p, dtype=np.float64), len(p)) for p in pieces),
        default=math.inf,
    )


def check_tunnelling(
    scenario: Scenario,
    substep: float,
    pieces: ObstacleSet | Sequence[NDArray[np.float64]],
    pairs: bool = True,
) -> None:
    """Refuse a substep at which a car could pass through an obstacle or a car unchecked.
    ``pairs=False`` skips the car-car rule, which depends on the cars' ``VehicleParams``
    only (for a new map with the cars of a checked scenario)."""
    speed = np.array([v.params.max_speed for v in scenario.vehicles])
    width = np.array([min(v.params.width, v.params.length) for v in scenario.vehicles])
    travel = speed * substep
    w_min = thinnest_obstacle_width(pieces)
    bad = travel > TUNNELLING_FRACTION * (width + w_min)
    if bad.any():
        k = int(np.argmax(bad))
        raise ConfigError(
            f"substep: at substep {substep:g} s vehicles[{k}] moves up to {travel[k]:.3g} m per "
            f"collision check (max_speed {speed[k]:g} m/s), more than {TUNNELLING_FRACTION} x "
            f"(its width {width[k]:g} m + the thinnest obstacle's {w_min:.3g} m): it could pass "
            f"through the obstacle; use a substep <= "
            f"{TUNNELLING_FRACTION * (width[k] + w_min) / speed[k]:.3g} s"
        )
    if not pairs:
        return
    pair = (travel[:, None] + travel[None, :]) > TUNNELLING_FRACTION * (
        width[:, None] + width[None, :]
    )
    np.fill_diagonal(pair, False)
    if pair.any():
        i, j = (int(a) for a in np.argwhere(pair)[0])
        limit = TUNNELLING_FRACTION * (width[i] + width[j]) / (speed[i] + speed[j])
        raise ConfigError(
            f"substep: at substep {substep:g} s vehicles[{i}] and vehicles[{j}] close in by up "
            f"to {travel[i] + travel[j]:.3g} m per collision check, more than "
            f"{TUNNELLING_FRACTION} x their widths ({width[i]:g} + {width[j]:g} m): they could "
            f"pass through each other; use a substep <= {limit:.3g} s"
        )


def check_world_settings(
    scenario: Scenario,
    substep: float,
    integrator: str,
    pieces: ObstacleSet | Sequence[NDArray[np.float64]],
) -> None:
    """Both construction-time rules (stability, then tunnelling); ``pieces`` is the checked
    obstacles' ``ObstacleSet`` or its convex pieces (``ObstacleSet.pieces``)."""
    check_stability(scenario, substep, integrator)
    check_tunnelling(scenario, substep, pieces)
