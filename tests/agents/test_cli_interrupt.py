"""Ctrl-C (SIGINT) during any ``dsbp`` command: one line on stderr and exit 130."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.cli import EXIT_INTERRUPTED, run_command
from planners.experiments.benchmark_set import make_instance


def _commands(tmp: Path) -> dict[str, list[str]]:
    # 30 cars in the open, step-aside mode, cars parked: about 12 s of planning on an idle
    # machine (a map the planner gives up on would end before the interrupt)
    open30 = tmp / "open30.json"
    make_instance("open30", 0).save(open30)
    return {
        "plan": [
            "plan",
            "--scenario",
            str(open30),
            "--mode",
            "alternatives",
            "--goal-policy",
            "park",
            "--budget",
            "120",
            "--out",
            str(tmp / "plan"),
        ],
        "scenarios validate": ["scenarios", "validate", *["obstacle_rich"] * 20000],
        "integrators": ["integrators", "--repeats", "200", "--out", str(tmp / "int")],
        "experiments irrt": [
            "experiments",
            "irrt",
            "--seeds",
            "1000",
            "--no-progress",
            "--out",
            str(tmp / "irrt"),
        ],
        "train": [
            "train",
            "--out",
            str(tmp / "m"),
            "--timesteps",
            "10000000",
            "--no-progress",
            "--checkpoint-every",
            "0",
        ],
        "evaluate": [
            "evaluate",
            "--scenario",
            "narrow_passage",
            "--policy",
            "naive",
            "--episodes",
            "1000000",
            "--no-progress",
            "--out",
            str(tmp / "e"),
        ],
    }


def _env() -> dict[str, str]:
    return {
        **os.environ,
        "PYGAME_HIDE_SUPPORT_PROMPT": "1",
        "SDL_VIDEODRIVER": "dummy",
        "MPLBACKEND": "Agg",
        "OMP_NUM_THREADS": "1",
    }


@pytest.fixture(scope="module")
def startup_wait(tmp_path_factory: pytest.TempPathFactory) -> float:
    """Seconds to wait before the interrupt: past the time ``dsbp --help`` takes here (the
    start-up imports every package; a loaded machine can take many seconds), and well before
    the commands below end (each runs for over 4x that time). The planner's and the env's
    kernels are compiled into numba's cache first: a Ctrl-C that lands inside LLVM's compile
    callbacks cannot be turned into the one-line message (a known limitation)."""
    out = tmp_path_factory.mktemp("warm")
    for warm_up in (
        _commands(out)["plan"],  # the same plan in full: every kernel it runs is cached
        ["plan", "--scenario", "intersection", "--budget", "2", "--json"],
        [
            "evaluate",
            "--scenario",
            "intersection",
            "--policy",
            "naive",
            "--episodes",
            "1",
            "--no-progress",
            "--out",
            str(out),
        ],
    ):
        subprocess.run(
            [sys.executable, "-m", "agents.cli", *warm_up],
            env=_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=600,
        )
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "agents.cli", "--help"],
        env=_env(),
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        timeout=120,
    )
    return min(60.0, max(4.0, 1.5 * (time.perf_counter() - t0)))


@pytest.mark.parametrize(
    "name", ["plan", "scenarios validate", "integrators", "experiments irrt", "train", "evaluate"]
)
def test_sigint_prints_one_line_and_exits_130(
    tmp_path: Path, name: str, startup_wait: float
) -> None:
    env = _env()
    proc = subprocess.Popen(
        [sys.executable, "-m", "agents.cli", *_commands(tmp_path)[name]],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    time.sleep(startup_wait)
    assert proc.poll() is None, f"dsbp {name} ended before the interrupt"
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == EXIT_INTERRUPTED, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err
    assert len(lines) == 1 and lines[0].startswith(f"dsbp {name}: interrupted"), err


def _raise_system_error(cause: BaseException) -> None:
    try:
        raise cause
    except BaseException as exc:
        raise SystemError("returned a result with an exception set") from exc


def test_interrupt_reported_by_compiled_code_is_an_interrupt(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # compiled (numba) code that calls back into Python turns a Ctrl-C there into a
    # SystemError caused by the KeyboardInterrupt
    args = argparse.Namespace(
        command="plan", func=lambda a: _raise_system_error(KeyboardInterrupt())
    )
    assert run_command(args) == EXIT_INTERRUPTED
    assert capsys.readouterr().err.strip() == "dsbp plan: interrupted"
    other = argparse.Namespace(command="plan", func=lambda a: _raise_system_error(ValueError()))
    with pytest.raises(SystemError):
        run_command(other)
