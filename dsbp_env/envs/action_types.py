"""Action types: the mapping between an env's actions and physical (steer, speed) commands.

An action type holds the per-car physical bounds ``low`` / ``high`` of shape ``(n, 2)``:
column 0 is the steer angle δ [rad] in ``[-max_steer, max_steer]``, column 1 the speed command
[m/s] in ``[-max_reverse_speed, max_speed]`` (``physical_bounds``; ``max_reverse_speed`` is 0 by
default, so the range is ``[0, max_speed]``). Only these bounds know about the sign of the
speed: the reverse gear (``VehicleParams.max_reverse_speed > 0``) only lowers ``low[:, 1]``; a
negative command drives backwards.

* ``PhysicalAction``: the action IS the physical command, in ``Box(low[i], high[i])``.
* ``NormalizedAction``: the action is in ``[-1, 1]^2`` and maps linearly onto
  ``[low[i], high[i]]`` (-1 is ``low``, +1 is ``high``): with reverse, speed -1 is
  ``-max_reverse_speed`` and the action of standstill is ``-1 + 2 r / (r + max_speed)``
  (``r = max_reverse_speed``); without, -1 is standstill (the shipped policies' mapping).

Every method is vectorised over arrays of shape ``(..., 2)``. ``cars`` selects the rows of the
bounds (an int or an index array broadcasting with the leading dimensions); ``cars=None``
uses all rows, so the array is ``(..., n, 2)``. Out-of-range inputs are clipped.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from dsbp_env._util.types import FloatArray
from dsbp_env.envs.action_kernels import CLIP, DENORMALIZE, map_actions
from dsbp_env.vehicle.params import VehicleParams


def physical_bounds(params: Sequence[VehicleParams]) -> tuple[FloatArray, FloatArray]:
    """Per-car ``(n, 2)`` low / high of (steer [rad], speed [m/s]) from ``VehicleParams``."""
    ms = np.array([p.max_steer for p in params], dtype=np.float64)
    mv = np.array([p.max_speed for p in params], dtype=np.float64)
    mr = np.array([p.max_reverse_speed for p in params], dtype=np.float64)
    return np.column_stack((-ms, -mr)), np.column_stack((ms, mv))


_UNIT_LOW = np.full(2, -1.0)
_UNIT_HIGH = np.full(2, 1.0)


def _rows(bounds: FloatArray, shape: tuple[int, ...]) -> FloatArray:
    """``bounds (..., 2)`` as ``(K, 2)`` rows for ``map_actions`` on an array of ``shape``
    (row ``r`` of the flattened array takes row ``r % K``)."""
    if shape[len(shape) - bounds.ndim :] != bounds.shape:
        bounds = np.broadcast_to(bounds, shape)
    return np.ascontiguousarray(bounds.reshape(-1, 2), dtype=np.float64)


def _mapped(kind: int, action: ArrayLike, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """``action (..., 2)`` mapped by ``kind`` (``dsbp_env.envs.action_kernels``) with the
    bounds ``lo`` / ``hi`` broadcasting with it; a new float64 array."""
    x = np.asarray(action, dtype=np.float64)
    shape = np.broadcast_shapes(x.shape, lo.shape)
    if shape[-1:] != (2,):
        raise ValueError(f"actions must have shape (..., 2), got {x.shape}")
    if x.shape != shape:
        x = np.broadcast_to(x, shape)
    out = np.empty(shape)
    map_actions(
        kind,
        np.ascontiguousarray(x).reshape(-1, 2),
        _rows(lo, shape),
        _rows(hi, shape),
        out.reshape(-1, 2),
    )
    return out


class ActionType:
    """Base class: bounds and the normalized <-> physical maps shared by every action type."""

    name: ClassVar[str] = ""
    # ``to_physical`` as a ``dsbp_env.envs.action_kernels`` mapping (for compiled callers)
    kernel_kind: ClassVar[int] = CLIP

    def __init__(self, low: ArrayLike, high: ArrayLike) -> None:
        lo = np.array(low, dtype=np.float64, ndmin=2)
        hi = np.array(high, dtype=np.float64, ndmin=2)
        if lo.shape != hi.shape or lo.ndim != 2 or lo.shape[1] != 2:
            raise ValueError(f"action bounds must both be (n, 2), got {lo.shape} and {hi.shape}")
        if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (hi >= lo).all()):
            raise ValueError(f"action bounds must be finite with high >= low, got {lo}, {hi}")
        self.low, self.high = lo, hi

    @classmethod
    def from_params(cls, params: Sequence[VehicleParams]) -> ActionType:
        """The action type for cars with these ``VehicleParams`` limits."""
        return cls(*physical_bounds(params))

    @property
    def n(self) -> int:
        """Number of cars."""
        return self.low.shape[0]

    def bounds(self, cars: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
        """Physical low / high of ``cars`` (all cars for None)."""
        if cars is None:
            return self.low, self.high
        ix = np.asarray(cars, dtype=np.int64)
        return self.low[ix], self.high[ix]

    def same_bounds(self, other: ActionType) -> bool:
        """Whether ``other`` has exactly these physical bounds."""
        return np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high)

    def _normalize(self, physical: ArrayLike, cars: ArrayLike | None) -> FloatArray:
        lo, hi = self.bounds(cars)
        p = np.clip(np.asarray(physical, dtype=np.float64), lo, hi)
        span = np.where(hi > lo, hi - lo, 1.0)
        return np.clip(2.0 * (p - lo) / span - 1.0, -1.0, 1.0)

    def _denormalize(self, normalized: ArrayLike, cars: ArrayLike | None) -> FloatArray:
        return _mapped(DENORMALIZE, normalized, *self.bounds(cars))

    def space(self, car: int) -> spaces.Box:
        """The float32 action ``Box`` of car ``car``."""
        raise NotImplementedError

    def clip(self, action: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        """``action`` clipped into the action space."""
        raise NotImplementedError

    def to_physical(self, action: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        """Physical (steer [rad], speed [m/s]) of ``action`` (clipped first)."""
        raise NotImplementedError

    def from_physical(self, physical: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        """The action that commands ``physical`` (clipped to the physical bounds first)."""
        raise NotImplementedError

    def from_normalized(self, normalized: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        """The action for a normalized ``[-1, 1]`` action (what a trained policy outputs)."""
        raise NotImplementedError

    def applied(self, physical: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        """The physical command the env applies when sent ``from_physical(physical)`` as the
        float32 action a policy hands over (so that a prediction matches the env exactly)."""
        action = self.from_physical(physical, cars).astype(np.float32).astype(np.float64)
        return self.to_physical(action, cars)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.n})"


class PhysicalAction(ActionType):
    """Actions in physical units: ``Box([-max_steer, -max_reverse_speed], [max_steer,
    max_speed])`` per car."""

    name = "physical"

    def space(self, car: int) -> spaces.Box:
        return spaces.Box(
            self.low[car].astype(np.float32), self.high[car].astype(np.float32), dtype=np.float32
        )

    def clip(self, action: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        return _mapped(CLIP, action, *self.bounds(cars))

    def to_physical(self, action: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        return self.clip(action, cars)

    def from_physical(self, physical: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        return self.clip(physical, cars)

    def from_normalized(self, normalized: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        return self._denormalize(normalized, cars)


class NormalizedAction(ActionType):
    """Actions in ``[-1, 1]^2``, mapped linearly onto each car's physical bounds."""

    name = "normalized"
    kernel_kind = DENORMALIZE

    def space(self, car: int) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def clip(self, action: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        return _mapped(CLIP, action, _UNIT_LOW, _UNIT_HIGH)

    def to_physical(self, action: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        return self._denormalize(action, cars)

    def from_physical(self, physical: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        return self._normalize(physical, cars)

    def from_normalized(self, normalized: ArrayLike, cars: ArrayLike | None = None) -> FloatArray:
        return self.clip(normalized, cars)


ACTION_TYPE_CLASSES: dict[str, type[ActionType]] = {
    PhysicalAction.name: PhysicalAction,
    NormalizedAction.name: NormalizedAction,
}


def make_action_type(name: str, params: Sequence[VehicleParams]) -> ActionType:
    """The action type called ``name`` (``EnvConfig.action_type``) for cars with ``params``."""
    try:
        cls = ACTION_TYPE_CLASSES[name]
    except KeyError:
        raise ValueError(
            f"unknown action type {name!r}; valid: {tuple(ACTION_TYPE_CLASSES)}"
        ) from None
    return cls.from_params(params)
