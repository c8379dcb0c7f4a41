"""The all-algorithms learning-curve figure reads both curve formats."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.cli import main
from agents.figures.marl_curves import read_series

CURVE = """iteration,frames,samples,wall_s,train_return,eval_return,goal_rate,collision_rate,\
alive_fraction
0,100,400,1.50,-3,-2,0.25,0.75,0.7
1,200,800,3.00,-1,,,0.5,0.6
2,300,1200,4.50,2,,0.75,0.25,0.5
"""
MONITOR = """#{"t_start": 0}
r,l,t,success,collision,total_steps,env_index,car
1.0,10,0.5,1,none,40,0,car_0
-1.0,12,0.9,0,vehicle,80,0,car_1
"""


def test_series_and_figure(tmp_path: Path) -> None:
    curve, monitor = tmp_path / "curve.csv", tmp_path / "m.monitor.csv"
    curve.write_text(CURVE)
    monitor.write_text(MONITOR)
    x, t, y = read_series(curve, window=1)
    np.testing.assert_array_equal(x, [400, 1200])  # the row without ended cars is skipped
    np.testing.assert_array_equal(t, [1.5, 4.5])
    np.testing.assert_array_equal(y, [0.25, 0.75])
    x, t, y = read_series(monitor, window=1)
    np.testing.assert_array_equal(x, [40, 80])
    np.testing.assert_allclose(y, [1.0, 0.5])  # rolling mean over 20 car episodes
    out = tmp_path / "c.png"
    assert main(["marl", "curves", "--out", str(out), f"mappo={curve}", f"ppo={monitor}"]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
