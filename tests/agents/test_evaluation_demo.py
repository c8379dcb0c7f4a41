"""``dsbp demo`` (the main job) and the DSBP expert inside the evaluation."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.cli import main
from agents.evaluation import (
    EvaluationConfig,
    PolicyEntry,
    resolve_scenario,
    run_evaluation,
)

RL_ROWS = ("ppo", "sac", "bc", "ppo:ppo_4car_vec", "mappo", "ippo")


def test_demo_writes_figure_video_and_metrics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--out", str(tmp_path), "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    folder = tmp_path / "demo"
    figure = folder / "four_panel_narrow_passage.png"
    assert figure.read_bytes()[:4] == b"\x89PNG"
    video = folder / "videos" / "narrow_passage__dsbp.mp4"
    assert video.stat().st_size > 10_000
    rows = {r["policy"]: r for r in json.loads((folder / "summary.json").read_text())["rows"]}
    from agents.demo import shipped_rl_policies
    from agents.policies.registry import MODELS_DIR

    vector = f"ppo={MODELS_DIR / 'ppo_4car_vec.zip'}"
    assert shipped_rl_policies() == ("ppo", "sac", "bc", vector, "mappo", "ippo")
    assert set(rows) == {"dsbp", *RL_ROWS, "naive", "random"}
    assert rows["naive"]["crash_vehicle_rate"] == 1.0
    assert rows["dsbp"]["success_rate"] == 1.0  # the expert's first episode on narrow_passage
    assert rows["ppo"]["success_rate"] == 1.0  # the shipped PPO solves narrow_passage too
    assert "| narrow_passage | dsbp |" in (folder / "summary.md").read_text()
    assert "plan (DSBP expert): exact" in out and str(figure) in out
    assert (
        "ppo, sac, bc, ppo:ppo_4car_vec run by SB3 (torch); mappo, ippo (BenchMARL) by NumPy "
        "(.npz)" in out
    )
    assert f"{folder / 'grid.mp4'}" in out
    assert_grid(folder, rows)


def assert_grid(folder: Path, rows: dict) -> None:
    """grid.mp4: 3 x 3 tiles of half-size frames, as long as the longest first episode."""
    import imageio.v2 as imageio

    from agents.evaluation.video_grid import TITLE_HEIGHT

    reader = imageio.get_reader(str(folder / "grid.mp4"))
    frames = [f for f in reader]
    reader.close()
    assert frames[0].shape == (3 * (300 + TITLE_HEIGHT), 3 * 300, 3)
    episodes = [json.loads(line) for line in (folder / "episodes.jsonl").read_text().splitlines()]
    longest = max(e["steps"] for e in episodes if e["episode"] == 0)
    assert len(frames) == longest + 1 and len(rows) == 9


BLOCKED_DEMO = """
import sys
sys.modules["torch"] = None  # the base install: no torch, no stable-baselines3
sys.modules["stable_baselines3"] = None
from agents.cli import main
sys.exit(main(["demo", "--out", sys.argv[1], "--episodes", "1"]))
"""


def test_demo_drives_the_rl_baselines_without_torch(tmp_path: Path) -> None:
    import subprocess
    import sys

    run = subprocess.run(
        [sys.executable, "-c", BLOCKED_DEMO, str(tmp_path)],
        check=False,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert (
        "RL baselines (ppo, sac, bc, ppo:ppo_4car_vec, mappo, ippo): the shipped models; ppo, "
        "sac, bc, ppo:ppo_4car_vec run by NumPy (.npz); mappo, ippo (BenchMARL) by NumPy (.npz)"
        in run.stdout
    )
    folder = tmp_path / "demo"
    rows = {r["policy"]: r for r in json.loads((folder / "summary.json").read_text())["rows"]}
    assert set(rows) == {"dsbp", *RL_ROWS, "naive", "random"}
    assert rows["ppo"]["success_rate"] == 1.0 and rows["naive"]["success_rate"] == 0.0
    assert_grid(folder, rows)


def test_expert_results_do_not_depend_on_the_workers(tmp_path: Path) -> None:
    groups = (resolve_scenario("narrow_passage"),)
    runs = [
        run_evaluation(
            groups,
            (PolicyEntry("dsbp"),),
            EvaluationConfig(episodes=2, seed=3, workers=w, progress=False),
            tmp_path / str(w),
        ).episodes
        for w in (1, 2)
    ]
    assert [m.deterministic_dict() for m in runs[0]] == [m.deterministic_dict() for m in runs[1]]
    assert all(m.success for m in runs[0])
    assert runs[0][0].reset_ms > 0 and runs[0][0].min_separation_m > 0
