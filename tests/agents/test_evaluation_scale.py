"""No up-front work in ``dsbp evaluate``: lazy procedural sets and task lists, capped workers."""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.cli import EXIT_INTERRUPTED, main
from agents.evaluation.runner import available_cpus, iter_tasks, local_workers
from agents.evaluation.scenarios import resolve_scenario
from dsbp_env.scenarios.procedural import procedural_scenario


def test_procedural_set_is_made_lazily() -> None:
    t0 = time.perf_counter()
    group = resolve_scenario("procedural:100000:seed=7")
    assert time.perf_counter() - t0 < 1.0
    assert len(group.scenarios) == 100000
    assert group.scenarios[3].to_dict() == procedural_scenario(2, 10, 10).to_dict()
    assert group.scenarios[-1].name == procedural_scenario(2, 10, 100006).name
    with pytest.raises(IndexError):
        group.scenarios[100000]
    copy = pickle.loads(pickle.dumps(group))
    assert copy.scenarios[3].to_dict() == group.scenarios[3].to_dict()


def test_procedural_set_counts_its_cars_as_n_cars() -> None:
    scenarios = resolve_scenario("procedural:5:cars=3:obstacles=2").scenarios
    assert scenarios.n_cars == 3 and scenarios[0].n_vehicles == 3
    with pytest.warns(DeprecationWarning, match="use n_cars"):
        assert scenarios.cars == 3


def test_tasks_are_made_one_at_a_time(tmp_path: Path) -> None:
    from agents.evaluation.runner import EvaluationConfig

    groups = (resolve_scenario("procedural:100000"),)
    tasks = iter_tasks(groups, ("naive",), EvaluationConfig(episodes=10**9), tmp_path)
    first = [next(tasks) for _ in range(3)]
    assert [t.episode for t in first] == [0, 1, 2] and first[2].scenario == 2


def _start(tmp_path: Path, *argv: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PYGAME_HIDE_SUPPORT_PROMPT": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "agents.cli",
            "evaluate",
            "--policy",
            "naive",
            "--max-steps",
            "2",
            "--out",
            str(tmp_path),
            *argv,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _records_within(path: Path, seconds: float) -> int:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if path.is_file() and path.read_text().count("\n") >= 1:
            return path.read_text().count("\n")
        time.sleep(0.2)
    return 0


@pytest.mark.parametrize(
    "argv",
    [
        ("--scenario", "procedural:100000", "--episodes", "100000", "--no-progress"),
        ("--scenario", "open_field", "--episodes", "1000000000"),
    ],
)
def test_huge_evaluations_start_at_once(tmp_path: Path, argv: tuple[str, ...]) -> None:
    proc = _start(tmp_path, *argv)
    try:
        # all the episodes would take hours: the first record comes after one episode
        # (plus imports and a cold numba cache, slow on a loaded machine)
        assert _records_within(tmp_path / "episodes.jsonl", 120.0) >= 1
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED, err
    if "--no-progress" not in argv:  # the progress bar counts the whole evaluation
        assert "/1000000000" in err


def test_workers_are_capped_at_the_cpus(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cpus = available_cpus()
    assert local_workers(1000, 10**9) == cpus and local_workers(1000, 1) == 1
    code = main(
        [
            "evaluate",
            "--scenario",
            "open_field",
            "--policy",
            "naive",
            "--episodes",
            "2",
            "--max-steps",
            "3",
            "--workers",
            "1000",
            "--no-progress",
            "--no-figures",
            "--out",
            str(tmp_path),
        ]
    )
    err = capsys.readouterr().err
    assert code == 0
    assert f"note: --workers 1000 capped at {cpus}, the number of CPUs" in err
