"""``dsbp plan`` and the DSBP experiments: JSON fields, figures and outputs."""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path

import pytest

from agents.cli import main


def test_dsbp_plan_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["plan", "--scenario", "narrow_passage", "--seed", "0", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["success"] is True
    assert doc["planning_time_s"] > 0 and doc["min_separation_m"] >= 0.5 - 1e-6
    assert len(doc["vehicles"]) == 2
    for v in doc["vehicles"]:
        traj = v["trajectory"]
        assert v["path_length_m"] > 0
        assert v["maneuver_time_s"] == pytest.approx(traj[-1][0], abs=1e-3)
        assert all(len(row) == 5 for row in traj) and traj[0][0] == 0.0
        assert all(b[0] > a[0] for a, b in itertools.pairwise(traj))


def test_dsbp_plan_park_alternatives_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(
        [
            "plan",
            "--scenario",
            "obstacle_rich",
            "--seed",
            "1",
            "--json",
            "--budget",
            "30",
            "--mode",
            "alternatives",
            "--goal-policy",
            "park",
        ]
    )
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["success"] is True and doc["min_separation_m"] >= 0.5 - 1e-6


def test_dsbp_plan_figure_and_bad_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plan", "--scenario", "obstacle_rich", "--seed", "1", "--out", str(tmp_path)]) == 0
    png = tmp_path / "plan_obstacle_rich_seed1.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plan", "--scenario", "no_such_map", "--seed", "0"]) == 2
    assert "no_such_map" in capsys.readouterr().err
    assert main(["plan", "--scenario", "obstacle_rich", "--dt", "0", "--json"]) == 2


def test_dsbp_experiments_scaling_writes_outputs(tmp_path: Path) -> None:
    rc = main(
        [
            "experiments",
            "scaling",
            "--max-vehicles",
            "2",
            "--seeds",
            "1",
            "--obstacles",
            "4",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    rows = list(csv.DictReader((tmp_path / "scaling_runs.csv").open()))
    assert {(r["n_vehicles"], r["planner"]) for r in rows} == {
        ("1", "irrt"),
        ("1", "rrt"),
        ("2", "irrt"),
        ("2", "rrt"),
    }
    assert "| 2 | RRT |" in (tmp_path / "scaling.md").read_text()
    assert (tmp_path / "scaling.png").stat().st_size > 1000
