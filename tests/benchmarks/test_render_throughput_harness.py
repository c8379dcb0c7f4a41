"""The render benchmark times steady-state frames: long trails, as after 150 control steps."""

from __future__ import annotations

import numpy as np
from helpers.scripts import load_benchmark


def _module():
    return load_benchmark("render_throughput")


def test_trails_are_long_and_end_at_the_car() -> None:
    bench = _module()
    pose = np.array([50.0, 40.0, 0.3])
    trail = bench.steady_trail(pose, 151)
    assert trail.shape == (151, 2)
    np.testing.assert_allclose(trail[-1], pose[:2], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(np.diff(trail, axis=0), axis=1), 1.0, rtol=1e-3)
    assert bench.STEADY_TRAIL == 151  # --trail's default: the trail after 150 control steps
