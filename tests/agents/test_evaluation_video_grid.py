"""write_video_grid: labelled tiles of several episode videos, the shorter ones held."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agents.evaluation.video_grid import TITLE_HEIGHT, write_video_grid
from dsbp_env.render.video import write_video


def solid_video(path: Path, value: int, n: int) -> Path:
    frames = (np.full((40, 60, 3), value, dtype=np.uint8) for _ in range(n))
    return write_video(frames, path, fps=10.0)


def read(path: Path) -> list[np.ndarray]:
    import imageio.v2 as imageio

    reader = imageio.get_reader(str(path))
    try:
        return [np.asarray(f) for f in reader]
    finally:
        reader.close()


def test_grid_tiles_labels_and_holds_the_last_frame(tmp_path: Path) -> None:
    videos = [
        ("dark", solid_video(tmp_path / "a.mp4", 40, 5)),
        ("light", solid_video(tmp_path / "b.mp4", 200, 12)),
        ("mid", solid_video(tmp_path / "c.mp4", 120, 3)),
    ]
    out = write_video_grid(videos, tmp_path / "grid.mp4", columns=2, scale=2)
    frames = read(out)
    assert len(frames) == 12  # the longest video; the others hold their last frame
    h = 20 + TITLE_HEIGHT
    assert frames[-1].shape == (2 * h, 2 * 30, 3)
    for k, (_label, _path) in enumerate(videos):
        y, x = (k // 2) * h, (k % 2) * 30
        tile = frames[-1][y + TITLE_HEIGHT + 3 : y + h - 3, x + 3 : x + 27].astype(int)
        assert abs(tile.mean() - (40, 200, 120)[k]) < 6
        title = frames[0][y + 2 : y + TITLE_HEIGHT - 2, x : x + 30].astype(int)
        assert title.min() < 128 < title.max()  # dark text on the white label bar
    assert not list(tmp_path.glob(".grid*"))  # written atomically


def test_grid_errors_name_the_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="at least one"):
        write_video_grid([], tmp_path / "g.mp4")
    with pytest.raises(FileNotFoundError, match=r"missing\.mp4"):
        write_video_grid([("x", tmp_path / "missing.mp4")], tmp_path / "g.mp4")
    video = solid_video(tmp_path / "a.mp4", 10, 2)
    with pytest.raises(ValueError, match="scale"):
        write_video_grid([("x", video)], tmp_path / "g.mp4", scale=0)
    assert not (tmp_path / "g.mp4").exists()
