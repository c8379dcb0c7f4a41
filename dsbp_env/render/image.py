"""Still pictures: a scenario's overview frame, tile montages, atomic PNG writing."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.atomic_io import atomic_path
from dsbp_env.render.overlays import PathOverlay
from dsbp_env.render.renderer import Renderer, _import_pygame
from dsbp_env.scenarios.scenario import Scenario


def scenario_picture(
    scenario: Scenario,
    width: int = 600,
    height: int = 600,
    *,
    routes: bool = True,
    caption: str | None = None,
) -> NDArray[np.uint8]:
    """The scenario with every car at its start and (optionally) its straight start-goal line."""
    renderer = Renderer(scenario, width, height)
    poses = np.array([v.start for v in scenario.vehicles], dtype=np.float64)
    overlays = (
        [
            PathOverlay(np.array([v.start[:2], v.goal], dtype=np.float64), vehicle=i, width=1)
            for i, v in enumerate(scenario.vehicles)
        ]
        if routes
        else []
    )
    frame = renderer.draw(
        poses, overlays=overlays, caption=scenario.name if caption is None else caption
    )
    renderer.close()
    return frame


def montage(
    tiles: Sequence[NDArray[np.uint8]], columns: int, gap: int = 4, fill: int = 255
) -> NDArray[np.uint8]:
    """Arrange equally sized ``(H, W, 3)`` tiles in a grid, ``gap`` pixels apart."""
    if not tiles:
        raise ValueError("montage needs at least one tile")
    h, w = tiles[0].shape[:2]
    if any(t.shape != tiles[0].shape for t in tiles):
        raise ValueError("montage tiles must all have the same shape")
    columns = max(1, min(columns, len(tiles)))
    rows = -(-len(tiles) // columns)
    out = np.full(
        (rows * h + (rows - 1) * gap, columns * w + (columns - 1) * gap, 3), fill, dtype=np.uint8
    )
    for k, tile in enumerate(tiles):
        r, c = divmod(k, columns)
        out[r * (h + gap) : r * (h + gap) + h, c * (w + gap) : c * (w + gap) + w] = tile
    return out


def write_png(frame: NDArray[np.uint8], path: str | os.PathLike[str]) -> Path:
    """Write an ``(H, W, 3)`` uint8 image to ``path`` (.png) with pygame, atomically."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"image files must end in .png, got {str(path)!r}")
    arr = np.asarray(frame)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise ValueError(f"image must be (H, W, 3) uint8, got {arr.shape} {arr.dtype}")
    pg = _import_pygame()
    h, w = arr.shape[:2]
    surface = pg.image.frombuffer(np.ascontiguousarray(arr).tobytes(), (w, h), "RGB")
    with atomic_path(path, make_parents=False) as tmp:
        pg.image.save(surface, str(tmp))  # PNG chosen by the .png suffix of the temp file
    return path
