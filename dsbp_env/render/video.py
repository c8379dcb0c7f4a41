"""Write frames to MP4 (imageio + imageio-ffmpeg, libx264) or GIF, and record env episodes.

Files are written atomically: frames go to a temporary file next to the target, which is moved
into place with ``os.replace`` only once complete; on any error it is removed and no partial
file is left behind.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dsbp_env._util.atomic_io import atomic_path
from dsbp_env.episode import EpisodeStats, check_max_steps, episode_frames

VIDEO_SUFFIXES: tuple[str, ...] = (".mp4", ".gif")


def _check_frame(frame: Any, index: int, shape: tuple[int, ...] | None) -> NDArray[np.uint8]:
    arr = np.asarray(frame)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"frame {index} must have shape (H, W, 3), got {arr.shape}")
    if arr.dtype != np.uint8:
        raise ValueError(f"frame {index} must be uint8, got {arr.dtype}")
    if shape is not None and arr.shape != shape:
        raise ValueError(f"frame {index} has shape {arr.shape}, but frame 0 has {shape}")
    return arr


def _pad_even(frame: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """libx264 with yuv420p needs even dimensions: repeat the last row/column if odd."""
    h, w = frame.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return frame
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


def _checked(frames: Iterable[Any]) -> Iterator[NDArray[np.uint8]]:
    shape: tuple[int, ...] | None = None
    for i, frame in enumerate(frames):
        arr = _check_frame(frame, i, shape)
        shape = arr.shape
        yield arr


def write_video(
    frames: Iterable[NDArray[np.uint8]], path: str | os.PathLike[str], fps: float
) -> Path:
    """Write ``(H, W, 3)`` uint8 frames to ``path`` (.mp4 or .gif) at ``fps`` frames/s.

    ``frames`` may be a generator (MP4 frames are streamed). Returns the path written.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(
            f"unsupported video file {str(path)!r}: the suffix must be one of {VIDEO_SUFFIXES}"
        )
    if (
        isinstance(fps, bool)
        or not isinstance(fps, int | float)
        or not (math.isfinite(fps) and fps > 0)
    ):
        raise ValueError(f"fps must be a finite number > 0, got {fps!r}")
    try:
        import imageio.v2 as imageio
    except ImportError:
        raise ImportError(
            "write_video needs imageio and imageio-ffmpeg: pip install 'dsbp[video]'"
        ) from None

    with atomic_path(path, make_parents=False) as tmp:
        if suffix == ".mp4":
            count = _write_mp4(imageio, frames, tmp, float(fps))
        else:
            count = _write_gif(frames, tmp, float(fps))
        if count == 0:
            raise ValueError("write_video got no frames")
    return path


def _write_mp4(imageio: Any, frames: Iterable[Any], tmp: Path, fps: float) -> int:
    """Stream ``frames`` into an H.264 MP4 at ``tmp``; returns how many were written."""
    count = 0
    writer = imageio.get_writer(
        str(tmp),
        format="FFMPEG",
        mode="I",
        fps=fps,
        codec="libx264",
        quality=7,
        pixelformat="yuv420p",
        macro_block_size=1,
        ffmpeg_log_level="error",
    )
    try:
        for frame in _checked(frames):
            writer.append_data(_pad_even(frame))
            count += 1
    finally:
        writer.close()
    return count


def _write_gif(frames: Iterable[Any], tmp: Path, fps: float) -> int:
    """Write ``frames`` as a looping GIF at ``tmp`` (nothing without frames); returns how
    many there were."""
    all_frames = list(_checked(frames))
    if all_frames:
        import imageio.v3 as iio

        # GIF frame durations are in milliseconds (multiples of 10 ms in the format).
        iio.imwrite(
            str(tmp),
            np.stack(all_frames),
            extension=".gif",
            plugin="pillow",
            duration=1000.0 / fps,
            loop=0,
        )
    return len(all_frames)


def record_episode(
    env: Any,
    policy: Callable[[dict[str, Any], Any], dict[str, Any]],
    path: str | os.PathLike[str],
    seed: int | None = None,
    max_steps: int | None = None,
) -> dict[str, Any]:
    """Run one episode of a PettingZoo ``ParallelEnv`` and save its frames as a video.

    ``env`` must have ``render_mode="rgb_array"``; ``policy(observations, env)`` returns the
    actions dict of the live agents ``env.agents`` (the loop is
    :func:`dsbp_env.episode.episode_frames`). The frame rate is
    ``1 / env.config.control_period``. The episode ends when no agent is left or after
    ``max_steps`` steps. Returns ``{"path", "steps", "frames", "fps", "returns" (per agent),
    "final_infos"}``.
    """
    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError(
            f"record_episode needs an env made with render_mode='rgb_array', got "
            f"{getattr(env, 'render_mode', None)!r}"
        )
    check_max_steps(max_steps)
    period = float(env.config.control_period)
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"env.config.control_period must be > 0 s, got {period}")
    fps = 1.0 / period
    done: dict[str, EpisodeStats] = {}
    count = 0

    def frames() -> Iterator[NDArray[np.uint8]]:
        nonlocal count
        loop = episode_frames(
            env, policy, seed, max_steps=10_000_000 if max_steps is None else max_steps
        )
        while True:
            try:
                frame = next(loop)
            except StopIteration as stop:
                done["stats"] = stop.value
                return
            count += 1
            yield frame

    out = write_video(frames(), path, fps)
    stats = done["stats"]
    return {
        "path": str(out),
        "frames": count,
        "fps": fps,
        "steps": stats.steps,
        "returns": stats.returns,
        "final_infos": stats.final_infos,
    }
