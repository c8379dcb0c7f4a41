"""MP4/GIF writing (frame counts read back), atomicity, and ``record_episode`` on a fake env."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import imageio.v2 as imageio_v2
import imageio.v3 as iio
import numpy as np
import pytest

from dsbp_env.render.renderer import Renderer
from dsbp_env.render.video import record_episode, write_video
from dsbp_env.scenarios.io import builtin_scenario


def frames(n: int, h: int = 48, w: int = 64) -> list[np.ndarray]:
    out = []
    for i in range(n):
        f = np.zeros((h, w, 3), dtype=np.uint8)
        f[:, : (i + 1) * w // n] = (200, 40, 40)
        out.append(f)
    return out


def mp4_frame_count(path: Path) -> int:
    reader = imageio_v2.get_reader(path, format="FFMPEG")
    try:
        return int(reader.count_frames())
    finally:
        reader.close()


def test_mp4_frame_count_fps_and_even_padding(tmp_path: Path) -> None:
    path = write_video(iter(frames(15, 47, 63)), tmp_path / "clip.mp4", fps=10)
    assert path == tmp_path / "clip.mp4"
    assert mp4_frame_count(path) == 15
    reader = imageio_v2.get_reader(path, format="FFMPEG")
    meta = reader.get_meta_data()
    first = reader.get_data(0)
    reader.close()
    assert meta["fps"] == pytest.approx(10.0)
    assert first.shape == (48, 64, 3)  # odd sizes padded to even for libx264/yuv420p
    assert [p.name for p in tmp_path.iterdir()] == ["clip.mp4"]


def test_gif_frame_count_and_duration(tmp_path: Path) -> None:
    src = frames(7)
    path = write_video(src, tmp_path / "clip.gif", fps=5)
    back = iio.imread(path, index=None)
    assert back.shape == (7, 48, 64, 3)
    assert iio.immeta(path)["duration"] == pytest.approx(200)
    np.testing.assert_array_equal(back[3], src[3])  # two-colour frames survive the palette


def test_unknown_suffix_and_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"suffix must be one of \('.mp4', '.gif'\)"):
        write_video(frames(2), tmp_path / "clip.avi", fps=10)
    with pytest.raises(ValueError, match="fps"):
        write_video(frames(2), tmp_path / "clip.mp4", fps=0)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        write_video(frames(2), tmp_path / "nope" / "clip.mp4", fps=10)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
@pytest.mark.parametrize(
    ("bad", "fragment"),
    [
        (np.zeros((48, 64), dtype=np.uint8), "frame 2 must have shape (H, W, 3)"),
        (np.zeros((48, 64, 3), dtype=np.float32), "frame 2 must be uint8"),
        (np.zeros((40, 64, 3), dtype=np.uint8), "frame 2 has shape (40, 64, 3)"),
    ],
)
def test_bad_frame_leaves_no_file(
    tmp_path: Path, suffix: str, bad: np.ndarray, fragment: str
) -> None:
    target = tmp_path / f"clip{suffix}"
    with pytest.raises(ValueError) as info:
        write_video([*frames(2), bad, *frames(2)], target, fps=10)
    assert fragment in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_error_mid_stream_keeps_old_file_and_removes_temp(tmp_path: Path) -> None:
    target = tmp_path / "clip.mp4"
    target.write_bytes(b"old")

    def broken() -> Any:
        yield from frames(3)
        raise RuntimeError("simulation crashed")

    with pytest.raises(RuntimeError, match="simulation crashed"):
        write_video(broken(), target, fps=10)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["clip.mp4"]
    with pytest.raises(ValueError, match="no frames"):
        write_video([], tmp_path / "empty.gif", fps=10)
    assert [p.name for p in tmp_path.iterdir()] == ["clip.mp4"]


# --- record_episode on a tiny fake PettingZoo ParallelEnv -----------------------------------
@dataclass(frozen=True)
class FakeConfig:
    control_period: float = 0.2


class FakeParallelEnv:
    """Two cars driving east at their speed commands; car_1 finishes after 3 steps."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"]}

    def __init__(self, render_mode: str | None = "rgb_array", horizon: int = 5) -> None:
        self.render_mode = render_mode
        self.config = FakeConfig()
        self.scenario = builtin_scenario("narrow_passage")
        self.possible_agents = ["car_0", "car_1"]
        self.agents: list[str] = []
        self.horizon = horizon
        self.renderer = Renderer(self.scenario, 120, 100)
        self.seen_seed: int | None = None

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        self.seen_seed = seed
        self.t = 0
        self.poses = np.array([v.start for v in self.scenario.vehicles], dtype=np.float64)
        self.agents = list(self.possible_agents)
        return {a: np.zeros(2, np.float32) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        assert set(actions) == set(self.agents)
        self.t += 1
        for a, (_steer, speed) in actions.items():
            k = self.possible_agents.index(a)
            self.poses[k, 0] += speed * self.config.control_period
        done = {a: (a == "car_1" and self.t >= 3) for a in self.agents}
        trunc = {a: self.t >= self.horizon for a in self.agents}
        rewards = {a: 1.0 for a in self.agents}
        infos = {a: {"t": self.t} for a in self.agents}
        obs = {a: np.zeros(2, np.float32) for a in self.agents}
        self.agents = [a for a in self.agents if not (done[a] or trunc[a])]
        return obs, rewards, done, trunc, infos

    def render(self) -> np.ndarray:
        alive = np.array([a in self.agents for a in self.possible_agents])
        return self.renderer.draw(self.poses, alive=alive, caption=f"step {self.t}")


def policy(observations: dict[str, Any], env: Any) -> dict[str, Any]:
    return {a: (0.0, 5.0) for a in env.agents}  # observations also hold agents just done


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_record_episode(tmp_path: Path, suffix: str) -> None:
    env = FakeParallelEnv()
    stats = record_episode(env, policy, tmp_path / f"ep{suffix}", seed=3)
    assert env.seen_seed == 3
    assert stats["steps"] == 5 and stats["frames"] == 6  # reset frame + one per step
    assert stats["fps"] == pytest.approx(5.0)  # 1 / control_period
    assert stats["returns"] == {"car_0": 5.0, "car_1": 3.0}
    assert stats["final_infos"]["car_0"] == {"t": 5}
    path = Path(stats["path"])
    count = mp4_frame_count(path) if suffix == ".mp4" else len(iio.imread(path, index=None))
    assert count == 6


def test_record_episode_max_steps_and_errors(tmp_path: Path) -> None:
    stats = record_episode(FakeParallelEnv(), policy, tmp_path / "short.gif", max_steps=2)
    assert stats["steps"] == 2 and stats["frames"] == 3
    with pytest.raises(ValueError, match="render_mode='rgb_array'"):
        record_episode(FakeParallelEnv(render_mode=None), policy, tmp_path / "x.gif")
    with pytest.raises(ValueError, match="max_steps"):
        record_episode(FakeParallelEnv(), policy, tmp_path / "x.gif", max_steps=-1)

    def bad_policy(observations: dict[str, Any], env: Any) -> dict[str, Any]:
        if env.renderer is not None and env.t == 2:
            raise ValueError("action for car_0 is NaN")
        return policy(observations, env)

    with pytest.raises(ValueError, match="NaN"):
        record_episode(FakeParallelEnv(), bad_policy, tmp_path / "x.mp4")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.gif"]
