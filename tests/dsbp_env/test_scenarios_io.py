"""Loading and saving scenarios: exact round trips, sources, atomic writes, file errors."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

import dsbp_env
from dsbp_env.errors import ScenarioError
from dsbp_env.scenarios import io as scenario_io
from dsbp_env.scenarios.builtin import BUILTIN_SCENARIOS
from dsbp_env.scenarios.io import (
    builtin_scenario,
    load_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_to_dict,
    scenario_to_json,
)
from dsbp_env.scenarios.procedural import procedural_scenario
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from dsbp_env.vehicle.params import VehicleParams

ISSUE_EXAMPLE = """{"name": "crossing", "bounds": [0, 0, 100, 100],
 "obstacles": [[[40, 40], [60, 40], [60, 60], [40, 60]]],
 "vehicles": [{"start": [5, 50, 0.0], "goal": [95, 50], "goal_radius": 5.0,
               "speed": 10.0, "priority": 0}]}"""


def test_issue_example_loads(tmp_path: Path) -> None:
    path = tmp_path / "crossing.json"
    path.write_text(ISSUE_EXAMPLE)
    s = load_scenario(path)
    assert s.name == "crossing" and s.n_vehicles == 1
    assert s.vehicles[0].start == (5.0, 50.0, 0.0) and s.vehicles[0].goal == (95.0, 50.0)
    assert load_scenario(str(path)) == s


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_dict_and_file_round_trip_builtins(name: str, tmp_path: Path) -> None:
    s = builtin_scenario(name)
    assert scenario_from_dict(scenario_to_dict(s)) == s
    path = save_scenario(s, tmp_path / f"{name}.json")
    assert load_scenario(path) == s
    assert json.loads(path.read_text()) == scenario_to_dict(s)


def test_round_trip_keeps_params_and_extreme_floats(tmp_path: Path) -> None:
    params = VehicleParams(length=5.2, width=2.1, max_speed=30.0)
    s = Scenario(
        name="custom",
        bounds=(-10.5, 0.1, 90.25, 77.7),
        obstacles=(((20.0, 20.0), (30.0, 20.0), (25.0, 30.0)),),
        vehicles=(
            VehicleSpec(
                start=(0.123456789012345, 10.0, -3.0000000001),
                goal=(80.0, 70.0),
                goal_radius=4.25,
                speed=25.5,
                priority=-2,
                params=params,
            ),
            VehicleSpec(start=(0.0, 60.0, 0.1), goal=(80.0, 10.0)),
        ),
        description="float and params round trip",
    )
    d = scenario_to_dict(s)
    assert d["vehicles"][0]["params"] == {"length": 5.2, "width": 2.1, "max_speed": 30.0}
    assert "params" not in d["vehicles"][1]
    back = load_scenario(save_scenario(s, tmp_path / "custom.json"))
    assert back == s and back.vehicles[0].params == params


def test_procedural_round_trip(tmp_path: Path) -> None:
    s = procedural_scenario(3, 8, seed=11)
    assert load_scenario(save_scenario(s, tmp_path / "p.json")) == s


def test_sources() -> None:
    assert load_scenario("maze") is builtin_scenario("maze")
    assert dsbp_env.load_scenario("intersection").n_vehicles == 4
    assert dsbp_env.scenario_from_dict is scenario_from_dict
    assert load_scenario("procedural:3:5:2") == procedural_scenario(3, 5, 2)
    s = builtin_scenario("slalom")
    assert load_scenario(s) == s
    with pytest.raises(ValueError, match=r"unknown scenario 'mazee'.*maze"):
        load_scenario("mazee")
    with pytest.raises(ValueError, match="procedural:N_VEHICLES:N_OBSTACLES:SEED"):
        load_scenario("procedural:3:x")
    with pytest.raises(ScenarioError, match="built-in name"):
        load_scenario(42)  # type: ignore[arg-type]
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_scenario("no/such/file.json")


def test_default_name_from_file_stem(tmp_path: Path) -> None:
    d = json.loads(ISSUE_EXAMPLE)
    del d["name"]
    path = tmp_path / "my_map.json"
    path.write_text(json.dumps(d))
    assert load_scenario(path).name == "my_map"


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("{not json", "invalid JSON"),
        (
            '{"name": "a", "name": "b", "bounds": [0, 0, 1, 1], "obstacles": [], "vehicles": []}',
            "duplicate key 'name'",
        ),
        (ISSUE_EXAMPLE.replace('"speed": 10.0', '"speed": NaN'), "vehicles[0].speed: must be"),
        (ISSUE_EXAMPLE.replace('"speed": 10.0', '"speed": -Infinity'), "vehicles[0].speed"),
        (
            ISSUE_EXAMPLE.replace("[5, 50, 0.0]", "[50, 50, 0.0]"),
            "vehicles[0].start: car footprint intersects obstacle 0",
        ),
        ("[]", "scenario: must be an object"),
    ],
)
def test_bad_files_name_the_file_and_field(tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert "scenario file 'bad.json'" in str(info.value)
    assert fragment in str(info.value)


def test_validate_false_loads_a_start_in_collision(tmp_path: Path) -> None:
    path = tmp_path / "in_collision.json"
    path.write_text(ISSUE_EXAMPLE.replace("[5, 50, 0.0]", "[50, 50, 0.0]"))
    assert load_scenario(path, validate=False).vehicles[0].start[:2] == (50.0, 50.0)


def test_json_text_is_readable() -> None:
    text = scenario_to_json(builtin_scenario("obstacle_rich"))
    lines = text.splitlines()
    assert len(lines) == 2 + 4 + 10 + 2 + 2 + 1  # braces, keys, obstacles, vehicles, closers
    assert json.loads(text) == scenario_to_dict(builtin_scenario("obstacle_rich"))


def test_save_rejects_invalid_and_leaves_no_file(tmp_path: Path) -> None:
    bad = Scenario(
        "bad",
        (0.0, 0.0, 50.0, 50.0),
        (((10.0, 0.0), (20.0, 0.0), (15.0, 20.0)),),
        (VehicleSpec(start=(15.0, 5.0, 0.0), goal=(40.0, 40.0)),),
    )
    with pytest.raises(ValueError, match=r"vehicles\[0\].start"):
        save_scenario(bad, tmp_path / "bad.json")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match=r"\.json"):
        save_scenario(builtin_scenario("maze"), tmp_path / "maze.txt")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        save_scenario(builtin_scenario("maze"), tmp_path / "missing_dir" / "maze.json")


def test_save_is_atomic_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "maze.json"
    target.write_text("old contents")

    def broken(_scenario: Scenario) -> str:
        raise RuntimeError("disk full")

    monkeypatch.setattr(scenario_io, "scenario_to_json", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        save_scenario(builtin_scenario("maze"), target)
    assert target.read_text() == "old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["maze.json"]


def test_saved_file_has_normal_permissions(tmp_path: Path) -> None:
    path = save_scenario(builtin_scenario("maze"), tmp_path / "maze.json")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
