"""Colours of the renderer (RGB 0–255) and the per-vehicle palette."""

from __future__ import annotations

Color = tuple[int, int, int]

BACKGROUND: Color = (246, 246, 242)  # free space inside the bounds
OUTSIDE: Color = (200, 200, 196)  # canvas outside the bounds
GRID: Color = (230, 230, 225)  # 10 m grid lines
BOUNDS: Color = (60, 60, 60)  # bounds border
OBSTACLE: Color = (72, 76, 88)  # obstacle fill
OBSTACLE_EDGE: Color = (40, 42, 50)  # obstacle outline
DEAD: Color = (150, 150, 150)  # crashed car fill
DEAD_MARK: Color = (200, 30, 30)  # cross drawn over a crashed car
CAR_EDGE: Color = (20, 20, 20)  # car outline
HEADING: Color = (255, 255, 255)  # heading marker (windscreen triangle)
TEXT: Color = (20, 20, 20)
CAPTION_BOX: Color = (255, 255, 255)

# Tableau-10-like palette: distinct hues, none close to the obstacle or background colours.
PALETTE: tuple[Color, ...] = (
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (255, 127, 14),
    (148, 103, 189),
    (23, 190, 207),
    (227, 119, 194),
    (188, 189, 34),
    (140, 86, 75),
    (0, 0, 128),
)


def vehicle_color(i: int) -> Color:
    """The colour of vehicle ``i`` (the palette repeats after 10 vehicles)."""
    if isinstance(i, bool) or not isinstance(i, int) or i < 0:
        raise ValueError(f"vehicle index must be an int >= 0, got {i!r}")
    return PALETTE[i % len(PALETTE)]


def blend(color: Color, other: Color, t: float) -> Color:
    """``(1 - t) * color + t * other``, rounded."""
    return tuple(round((1.0 - t) * a + t * b) for a, b in zip(color, other, strict=True))  # type: ignore[return-value]
