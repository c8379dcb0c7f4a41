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


def test_demo_writes_figure_video_and_metrics(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path), "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    folder = tmp_path / "demo"
    figure = folder / "four_panel_narrow_passage.png"
    assert figure.read_bytes()[:4] == b"\x89PNG"
    video = folder / "videos" / "narrow_passage__dsbp.mp4"
    assert video.stat().st_size > 10_000
    rows = {r["policy"]: r for r in json.loads((folder / "summary.json").read_text())["rows"]}
    from agents.demo import shipped_rl_policies

    assert set(rows) == {"dsbp", "naive", "random", *shipped_rl_policies()}
    assert rows["naive"]["crash_vehicle_rate"] == 1.0
    assert rows["dsbp"]["success_rate"] == 1.0  # the expert's first episode on narrow_passage
    assert "| narrow_passage | dsbp |" in (folder / "summary.md").read_text()
    assert "plan (DSBP expert): exact" in out and str(figure) in out


def test_expert_results_do_not_depend_on_the_workers(tmp_path: Path) -> None:
    groups = (resolve_scenario("narrow_passage"),)
    runs = [run_evaluation(groups, (PolicyEntry("dsbp"),), EvaluationConfig(
        episodes=2, seed=3, workers=w, progress=False), tmp_path / str(w)).episodes
        for w in (1, 2)]
    assert [m.deterministic_dict() for m in runs[0]] == [m.deterministic_dict() for m in runs[1]]
    assert all(m.success for m in runs[0])
    assert runs[0][0].reset_ms > 0 and runs[0][0].min_separation_m > 0
