"""The RL throughput benchmark's harness (not its figures): rows per baseline revision and the
baseline's warm-up outside the timed region."""

from __future__ import annotations

import pytest
from helpers.scripts import load_benchmark


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("rl_throughput")


def _result(rate: float) -> tuple:
    """(samples/s wall, samples/s CPU, samples, CPU seconds per phase) as ``ppo_rate``."""
    n = 8192
    per = {"env": 20e-6, "sb3": 40e-6, "train": 1.0 / rate - 60e-6}  # CPU s per sample
    return rate, rate, n, {k: v * n for k, v in per.items()}


def test_each_baseline_revision_gets_its_rows(bench) -> None:
    best = {"new": _result(6000.0), "base:A": _result(2000.0), "base:B": _result(5000.0)}
    low = {k: {p: 1e6 * v / r[2] for p, v in r[3].items()} for k, r in best.items()}
    rows: list[str] = []
    bench._emit_baselines(rows.append, ["A", "B"], best, low, "4 worlds", 3)
    assert len(rows) == 4  # per revision: its row and its per-phase minimum
    assert "revision A" in rows[0] and "new / baseline = 3.00x" in rows[0]
    assert "bound with a free env" in rows[0]  # the first revision is the target's reference
    assert "per-phase minimum" in rows[1] and "revision A" in rows[1]
    assert "revision B" in rows[2] and "new / baseline = 1.20x" in rows[2]
    assert "bound" not in rows[2]
    rows.clear()
    bench._emit_baselines(rows.append, ["A"], best, low, "4 worlds", 1)
    assert len(rows) == 1  # no minimum row without repeats


def test_baseline_warms_up_before_the_timed_learn(bench) -> None:
    code = bench._BASELINE_SNIPPET
    timed = code.index("w, c = time.perf_counter(), time.process_time()")
    assert 0 < code.index(".learn(2048)") < timed
    compile(code, "<baseline>", "exec")
