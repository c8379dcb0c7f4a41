"""``dsbp scenarios`` subcommands, driven through their own parser."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import imageio.v3 as iio
import pytest

from agents.cli import scenarios as cli
from dsbp_env.scenarios.builtin import BUILTIN_SCENARIOS
from dsbp_env.scenarios.io import load_scenario
from dsbp_env.scenarios.procedural import procedural_scenario


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="dsbp")
    sub = parser.add_subparsers(dest="command")
    cli.add_parser(sub)
    args = parser.parse_args(argv)
    return int(args.func(args))


def test_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["scenarios", "list"]) == 0
    out = capsys.readouterr().out
    for name in BUILTIN_SCENARIOS:
        assert name in out
    assert run(["scenarios", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == list(BUILTIN_SCENARIOS)
    assert {r["name"]: r["cars"] for r in rows}["intersection"] == 4


def test_show_writes_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "np.png"
    assert run(["scenarios", "show", "narrow_passage", "--out", str(out), "--size", "240"]) == 0
    text = capsys.readouterr().out
    assert "car_1: start" in text and "priority=1" in text
    assert iio.imread(out).shape == (240, 240, 3)
    with pytest.raises(ValueError, match="unknown scenario"):
        run(["scenarios", "show", "nowhere"])


def test_gallery(tmp_path: Path) -> None:
    assert run(["scenarios", "gallery", "--out", str(tmp_path / "g"), "--size", "100"]) == 0
    names = sorted(p.name for p in (tmp_path / "g").iterdir())
    assert names == sorted([f"{n}.png" for n in BUILTIN_SCENARIOS] + ["gallery.png"])
    assert iio.imread(tmp_path / "g" / "gallery.png").shape == (2 * 100 + 4, 4 * 100 + 12, 3)


def test_generate_and_validate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "p.json"
    assert (
        run(
            [
                "scenarios",
                "generate",
                "--vehicles",
                "3",
                "--obstacles",
                "6",
                "--seed",
                "5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert load_scenario(out) == procedural_scenario(3, 6, 5)
    bad = tmp_path / "bad.json"
    bad.write_text(out.read_text().replace('"goal_radius": 4.5', '"goal_radius": -1', 1))
    assert run(["scenarios", "validate", str(out), "maze", str(bad)]) == 1
    captured = capsys.readouterr()
    assert f"OK   {out}" in captured.out and "OK   maze" in captured.out
    assert "FAIL" in captured.err and "vehicles[0].goal_radius" in captured.err


def test_validate_warns_of_starts_inside_the_planners_margin(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import dataclasses

    from dsbp_env.scenarios.validation import PLANNER_MARGIN, start_clearances

    sc = load_scenario("obstacle_rich")
    x, y1 = sc.vehicles[1].start[0], sc.bounds[3]
    near = dataclasses.replace(sc.vehicles[1], start=(x, y1 - 0.9 - 0.2, 0.0))  # 0.2 m off
    tight = dataclasses.replace(sc, vehicles=(sc.vehicles[0], near))
    clear = start_clearances(tight)
    assert clear[1] == pytest.approx(0.2, abs=1e-9) and clear[0] >= PLANNER_MARGIN
    tight.save(tmp_path / "tight.json")
    assert run(["scenarios", "validate", str(tmp_path / "tight.json"), "obstacle_rich"]) == 0
    out = capsys.readouterr().out
    assert "car(s) [1] start closer than the planners' 0.3 m margin" in out
    assert out.count("margin") == 1  # obstacle_rich's starts are clear
