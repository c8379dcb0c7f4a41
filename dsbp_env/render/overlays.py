"""Extra drawings a policy or planner can hand to the renderer (planned paths, RRT trees).

``color=None`` means the colour of ``vehicle`` (``vehicle_color(vehicle)``), or black when
``vehicle`` is also ``None``. Coordinates are world metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.render.colors import Color, vehicle_color

__all__ = ["Overlay", "PathOverlay", "TreeOverlay", "overlay_color", "vehicle_color"]


def _as_array(value: ArrayLike, shape_tail: tuple[int, ...], what: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, *shape_tail), dtype=np.float64)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        tail = ", ".join(map(str, shape_tail))
        raise ValueError(f"{what} must have shape (n, {tail}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} contains non-finite values")
    return arr


def _check_style(color: Color | None, width: int, vehicle: int | None, what: str) -> None:
    if color is not None and (
        len(color) != 3 or not all(isinstance(c, int) and 0 <= c <= 255 for c in color)
    ):
        raise ValueError(f"{what}.color must be None or three ints in 0..255, got {color!r}")
    if isinstance(width, bool) or not isinstance(width, int) or width < 1:
        raise ValueError(f"{what}.width must be an int >= 1 pixel, got {width!r}")
    if vehicle is not None and (
        isinstance(vehicle, bool) or not isinstance(vehicle, int) or vehicle < 0
    ):
        raise ValueError(f"{what}.vehicle must be None or an int >= 0, got {vehicle!r}")


@dataclass(frozen=True, eq=False)
class PathOverlay:
    """A polyline through ``points`` (M, 2) [m], e.g. a planned path."""

    points: NDArray[np.float64]
    color: Color | None = None
    width: int = 2  # [px]
    vehicle: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", _as_array(self.points, (2,), "PathOverlay.points"))
        _check_style(self.color, self.width, self.vehicle, "PathOverlay")


@dataclass(frozen=True, eq=False)
class TreeOverlay:
    """Line segments ``segments`` (E, 2, 2) [m], e.g. the edges of an RRT."""

    segments: NDArray[np.float64]
    color: Color | None = None
    width: int = 1  # [px]
    vehicle: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "segments", _as_array(self.segments, (2, 2), "TreeOverlay.segments")
        )
        _check_style(self.color, self.width, self.vehicle, "TreeOverlay")


Overlay = PathOverlay | TreeOverlay


def overlay_color(overlay: Overlay) -> Color:
    """The colour an overlay is drawn in."""
    if overlay.color is not None:
        return overlay.color
    if overlay.vehicle is not None:
        return vehicle_color(overlay.vehicle)
    return (0, 0, 0)
