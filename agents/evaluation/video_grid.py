"""Tile several episode videos (same scenario and seed) into one labelled grid video.

``write_video_grid([(label, path), ...], out)`` reads the MP4/GIF files frame by frame, puts
each one in a tile of a ``rows x columns`` grid (downscaled by an integer ``scale``) under a
title bar with its label, holds the last frame of the episodes that end first, and writes the
grid (atomically, through ``dsbp_env.render.video.write_video``) at the first video's frame
rate. Needs the video extra (imageio, imageio-ffmpeg).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dsbp_env.render.video import write_video

TITLE_HEIGHT = 26  # [px] the label bar above each tile
_BACKGROUND = (255, 255, 255)
_TEXT = (20, 20, 20)


def write_video_grid(
    videos: Sequence[tuple[str, str | os.PathLike[str]]],
    out: str | os.PathLike[str],
    *,
    columns: int | None = None,
    scale: int = 2,
) -> Path:
    """Write the grid of ``videos`` (``(label, path)`` pairs, in reading order) to ``out``."""
    if not videos:
        raise ValueError("write_video_grid needs at least one (label, video) pair")
    if isinstance(scale, bool) or not isinstance(scale, int) or scale < 1:
        raise ValueError(f"scale must be an int >= 1, got {scale!r}")
    columns = columns or math.ceil(math.sqrt(len(videos)))
    if columns < 1:
        raise ValueError(f"columns must be >= 1, got {columns!r}")
    for _label, path in videos:
        if not Path(path).is_file():
            raise FileNotFoundError(f"video {path} does not exist")
    import imageio.v2 as imageio

    readers = [imageio.get_reader(str(path)) for _label, path in videos]
    try:
        fps = float(readers[0].get_meta_data().get("fps") or 10.0)
        titles = [_title(label) for label, _path in videos]
        frames = _grid_frames(readers, titles, columns, scale)
        return write_video(frames, out, fps=fps)
    finally:
        for reader in readers:
            reader.close()


def _grid_frames(
    readers: Sequence[Any], titles: Sequence[NDArray[np.uint8]], columns: int, scale: int
) -> Iterator[NDArray[np.uint8]]:
    iters = [iter(r) for r in readers]
    last: list[NDArray[np.uint8] | None] = [None] * len(iters)
    while True:
        fresh = False
        for i, it in enumerate(iters):
            frame = next(it, None)
            if frame is not None:
                last[i], fresh = _downscale(np.asarray(frame)[..., :3], scale), True
        if not fresh:
            return
        yield _tile([f for f in last if f is not None], titles, columns)


def _downscale(frame: NDArray[np.uint8], scale: int) -> NDArray[np.uint8]:
    """Average ``scale x scale`` blocks (the edge rows / columns that do not fill one are cut)."""
    if scale == 1:
        return frame
    h, w = (frame.shape[0] // scale) * scale, (frame.shape[1] // scale) * scale
    total = np.zeros((h // scale, w // scale, 3), dtype=np.uint32)
    for dy in range(scale):
        for dx in range(scale):
            total += frame[dy:h:scale, dx:w:scale]
    return ((total + scale * scale // 2) // (scale * scale)).astype(np.uint8)


def _tile(
    frames: Sequence[NDArray[np.uint8]], titles: Sequence[NDArray[np.uint8]], columns: int
) -> NDArray[np.uint8]:
    h = max(f.shape[0] for f in frames) + TITLE_HEIGHT
    w = max(f.shape[1] for f in frames)
    rows = math.ceil(len(titles) / columns)
    grid = np.full((rows * h, columns * w, 3), _BACKGROUND, dtype=np.uint8)
    for k, (frame, title) in enumerate(zip(frames, titles, strict=False)):
        y, x = (k // columns) * h, (k % columns) * w
        th, tw = min(title.shape[0], TITLE_HEIGHT), min(title.shape[1], w)
        grid[
            y + (TITLE_HEIGHT - th) // 2 : y + (TITLE_HEIGHT - th) // 2 + th,
            x + 4 : x + 4 + min(tw, w - 4),
        ] = title[:th, : min(tw, w - 4)]
        grid[y + TITLE_HEIGHT : y + TITLE_HEIGHT + frame.shape[0], x : x + frame.shape[1]] = frame
    return grid


def _title(label: str) -> NDArray[np.uint8]:
    """The label rendered (pygame's default font) as an ``(h, w, 3)`` image on white."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    if not pygame.font.get_init():
        pygame.font.init()
    surface = pygame.font.Font(None, TITLE_HEIGHT - 4).render(str(label), True, _TEXT, _BACKGROUND)
    return np.ascontiguousarray(pygame.surfarray.array3d(surface).transpose(1, 0, 2))
