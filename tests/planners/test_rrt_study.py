"""The IRRT-vs-RRT study: a one-seed run writes consistent CSV, markdown and PNG files."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import pytest

from agents.cli import experiments
from planners.experiments import irrt_study


def test_one_seed_study_writes_its_outputs(tmp_path: Path) -> None:
    md = irrt_study.write_irrt_study(
        tmp_path, maps=["corridor"], seeds=1, budget_s=3.0, literal_seeds=0, progress=False
    )
    assert md == (tmp_path / "summary.md").read_text()
    rows = list(csv.DictReader((tmp_path / "runs.csv").open()))
    assert {r["planner"] for r in rows} == {"IRRT", "RRT"}
    assert all(r["status"] == "EXACT" for r in rows)
    summary = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert len(summary) == 2 and all(float(s["success_rate"]) == 1.0 for s in summary)
    md = (tmp_path / "summary.md").read_text()
    assert "| corridor | IRRT |" in md and "Machine:" in md
    for png in ("distributions.png", "examples.png"):
        assert (tmp_path / png).stat().st_size > 1000


def test_cli_registration_and_bad_arguments() -> None:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="study")
    experiments.add_parser(sub)
    args = parser.parse_args(
        ["experiments", "irrt", "--seeds", "3", "--budget", "1.5", "--out", "x"]
    )
    assert args.seeds == 3 and args.budget == 1.5 and args.func is experiments._run_irrt
    with pytest.raises(ValueError, match="seeds must be an int >= 1"):
        irrt_study.run_study(("corridor",), seeds=0, progress=False)
    with pytest.raises(ValueError, match="budget_s must be > 0"):
        irrt_study.run_study(("corridor",), seeds=1, budget_s=-1.0, progress=False)
