"""The throughput benchmark's harness (not its figures): required peers, steady-state render."""

from __future__ import annotations

import os

import pytest
from helpers.scripts import load_benchmark

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("env_throughput")


def test_missing_peer_stops_the_script_loudly(bench) -> None:
    with pytest.raises(SystemExit) as info:
        bench.require_peer("no_such_peer_env", "no-such-peer-env", "1.0")
    assert "no-such-peer-env==1.0 is missing" in str(info.value.code)  # a message: exit 1
    with pytest.raises(SystemExit, match=r"the README quotes pytest==0\.0\.1"):
        bench.require_peer("pytest", "pytest", "0.0.1")  # another version is refused too


def test_render_is_timed_with_long_trails(bench) -> None:
    _, _, points = bench.render_fps(10, lidar=False)
    assert points == 151
