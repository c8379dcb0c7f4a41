"""Every bad scenario input is rejected with an error that names the offending field."""

from __future__ import annotations

import copy
import math
from typing import Any

import pytest

from dsbp_env.errors import ScenarioError
from dsbp_env.scenarios.io import scenario_from_dict
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from dsbp_env.scenarios.validation import validate_scenario

GOOD: dict[str, Any] = {
    "name": "crossing",
    "bounds": [0, 0, 100, 100],
    "obstacles": [[[40, 40], [60, 40], [60, 60], [40, 60]]],
    "vehicles": [
        {"start": [5, 50, 0.0], "goal": [95, 50], "goal_radius": 5.0, "speed": 10.0, "priority": 0},
        {
            "start": [50, 5, 1.5708],
            "goal": [50, 95],
            "goal_radius": 5.0,
            "speed": 10.0,
            "priority": 1,
        },
    ],
}


def edited(path: str, value: Any) -> dict[str, Any]:
    """GOOD with the value at ``path`` ("vehicles.1.start") replaced (``...`` deletes it)."""
    d = copy.deepcopy(GOOD)
    keys: list[Any] = [int(k) if k.isdigit() else k for k in path.split(".")]
    node: Any = d
    for k in keys[:-1]:
        node = node[k]
    if value is ...:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


def test_good_document_loads() -> None:
    s = scenario_from_dict(GOOD)
    assert s.n_vehicles == 2 and s.obstacles[0][2] == (60.0, 60.0)
    assert isinstance(s.vehicles[1].priority, int)


BAD_CASES: list[tuple[str, dict[str, Any], type[Exception], tuple[str, ...]]] = [
    ("missing name", edited("name", ...), ValueError, ("scenario", "'name'")),
    ("missing vehicles", edited("vehicles", ...), ValueError, ("'vehicles'",)),
    ("unknown top key", {**GOOD, "obstacle": []}, ValueError, ("'obstacle'", "did you mean")),
    ("name not str", edited("name", 3), ScenarioError, ("name",)),
    ("empty name", edited("name", "  "), ValueError, ("name",)),
    ("bounds short", edited("bounds", [0, 0, 100]), ValueError, ("bounds",)),
    ("bounds str", edited("bounds", "0 0 1 1"), ScenarioError, ("bounds",)),
    ("bounds inverted", edited("bounds", [0, 0, -5, 100]), ValueError, ("bounds", "x_max")),
    ("bounds nan", edited("bounds", [0, 0, math.nan, 100]), ValueError, ("bounds[2]", "finite")),
    ("bounds bool", edited("bounds", [0, 0, True, 100]), ScenarioError, ("bounds[2]",)),
    ("obstacles not list", edited("obstacles", {"a": 1}), ScenarioError, ("obstacles",)),
    (
        "polygon 2 vertices",
        edited("obstacles.0", [[0, 0], [1, 1]]),
        ValueError,
        ("obstacles[0]", "at least 3"),
    ),
    (
        "closed 3-ring is 2 vertices",
        edited("obstacles.0", [[0, 0], [1, 1], [0, 0]]),
        ValueError,
        ("obstacles[0]", "at least 3"),
    ),
    ("vertex wrong size", edited("obstacles.0.2", [60, 60, 1]), ValueError, ("obstacles[0][2]",)),
    (
        "vertex inf",
        edited("obstacles.0.1", [math.inf, 40]),
        ValueError,
        ("obstacles[0][1][0]", "finite"),
    ),
    (
        "self-intersecting",
        edited("obstacles.0", [[40, 40], [60, 60], [60, 40], [40, 60]]),
        ValueError,
        ("obstacles[0]", "not simple", "Self-intersection"),
    ),
    (
        "zero area",
        edited("obstacles.0", [[10, 10], [20, 20], [30, 30]]),
        ValueError,
        ("obstacles[0]",),
    ),
    ("no vehicles", edited("vehicles", []), ValueError, ("vehicles", "at least one")),
    ("vehicle not object", edited("vehicles.1", [1, 2]), ScenarioError, ("vehicles[1]",)),
    ("missing start", edited("vehicles.1.start", ...), ValueError, ("vehicles[1]", "'start'")),
    ("missing goal", edited("vehicles.0.goal", ...), ValueError, ("vehicles[0]", "'goal'")),
    (
        "unknown vehicle key",
        edited("vehicles.1.goal_radus", 4.0),
        ValueError,
        ("vehicles[1]", "'goal_radus'", "goal_radius"),
    ),
    (
        "start 2 numbers",
        edited("vehicles.1.start", [50, 5]),
        ValueError,
        ("vehicles[1].start", "[x, y, heading]"),
    ),
    (
        "start str",
        edited("vehicles.0.start", [5, "50", 0]),
        ScenarioError,
        ("vehicles[0].start[1]",),
    ),
    (
        "heading nan",
        edited("vehicles.0.start", [5, 50, math.nan]),
        ValueError,
        ("vehicles[0].start[2]", "finite"),
    ),
    ("goal 3 numbers", edited("vehicles.0.goal", [1, 2, 3]), ValueError, ("vehicles[0].goal",)),
    (
        "goal radius 0",
        edited("vehicles.0.goal_radius", 0),
        ValueError,
        ("vehicles[0].goal_radius", "> 0"),
    ),
    (
        "goal radius str",
        edited("vehicles.0.goal_radius", "5"),
        ScenarioError,
        ("vehicles[0].goal_radius",),
    ),
    ("speed negative", edited("vehicles.1.speed", -1.0), ValueError, ("vehicles[1].speed",)),
    (
        "speed too high",
        edited("vehicles.1.speed", 25.0),
        ValueError,
        ("vehicles[1].speed", "max_speed"),
    ),
    (
        "priority float",
        edited("vehicles.1.priority", 1.0),
        ScenarioError,
        ("vehicles[1].priority", "integer"),
    ),
    (
        "priority bool",
        edited("vehicles.1.priority", True),
        ScenarioError,
        ("vehicles[1].priority",),
    ),
    (
        "params unknown",
        edited("vehicles.0.params", {"mas": 1.0}),
        ValueError,
        ("vehicles[0].params", "mas"),
    ),
    (
        "params bad value",
        edited("vehicles.0.params", {"mass": -1.0}),
        ValueError,
        ("vehicles[0].params", "mass"),
    ),
    ("params not object", edited("vehicles.0.params", 3), ScenarioError, ("vehicles[0].params",)),
    (
        "start inside obstacle",
        edited("vehicles.0.start", [50, 50, 0.0]),
        ValueError,
        ("vehicles[0].start", "obstacle 0"),
    ),
    (
        "start footprint grazes obstacle",
        edited("vehicles.0.start", [38.0, 50, 0.0]),
        ValueError,
        ("vehicles[0].start", "intersects obstacle 0"),
    ),
    (
        "start footprint leaves bounds",
        edited("vehicles.0.start", [1.0, 50, 0.0]),
        ValueError,
        ("vehicles[0].start", "bounds"),
    ),
    (
        "start outside bounds",
        edited("vehicles.1.start", [150, 50, 0.0]),
        ValueError,
        ("vehicles[1].start", "bounds"),
    ),
    (
        "starts overlap",
        edited("vehicles.1.start", [7, 51, 0.3]),
        ValueError,
        ("vehicles[1].start", "vehicles[0]", "overlap"),
    ),
    (
        "goal outside bounds",
        edited("vehicles.0.goal", [105, 50]),
        ValueError,
        ("vehicles[0].goal", "bounds"),
    ),
    (
        "goal inside obstacle",
        edited("vehicles.1.goal", [50, 50]),
        ValueError,
        ("vehicles[1].goal", "obstacle 0"),
    ),
    (
        "goal on obstacle edge",
        edited("vehicles.1.goal", [50, 40]),
        ValueError,
        ("vehicles[1].goal", "obstacle 0"),
    ),
]


@pytest.mark.parametrize(
    ("data", "exc", "fragments"), [c[1:] for c in BAD_CASES], ids=[c[0] for c in BAD_CASES]
)
def test_bad_input_is_rejected_with_field_name(
    data: dict[str, Any], exc: type[Exception], fragments: tuple[str, ...]
) -> None:
    with pytest.raises(exc) as info:
        scenario_from_dict(data)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


def test_not_a_mapping() -> None:
    with pytest.raises(ScenarioError, match="scenario: must be an object"):
        scenario_from_dict([1, 2, 3])  # type: ignore[arg-type]


def test_geometry_checks_can_be_skipped_but_structure_cannot() -> None:
    s = scenario_from_dict(edited("vehicles.0.start", [50, 50, 0.0]), validate=False)
    assert s.vehicles[0].start == (50.0, 50.0, 0.0)
    with pytest.raises(ScenarioError, match=r"vehicles\[0\].start\[1\]"):
        scenario_from_dict(edited("vehicles.0.start", [5, None, 0]), validate=False)


def test_closing_vertex_is_dropped() -> None:
    ring = [[40, 40], [60, 40], [60, 60], [40, 60], [40, 40]]
    s = scenario_from_dict(edited("obstacles.0", ring))
    assert len(s.obstacles[0]) == 4


def test_non_convex_polygon_is_valid_and_its_pocket_is_free() -> None:
    u_shape = [[40, 30], [70, 30], [70, 70], [40, 70], [40, 65], [65, 65], [65, 35], [40, 35]]
    data = edited("obstacles.0", u_shape)
    data["vehicles"] = [{"start": [50, 50, 0.0], "goal": [90, 90]}]  # inside the U's pocket
    s = scenario_from_dict(data)
    assert len(s.obstacles[0]) == 8


def test_validate_scenario_object() -> None:
    good = Scenario(
        "ok",
        (0, 0, 50, 50),
        ([(20, 20), (30, 20), (25, 30)],),  # type: ignore[arg-type]
        (VehicleSpec(start=(5, 5, 0), goal=(45, 45)),),
    )  # type: ignore[arg-type]
    out = validate_scenario(good)
    assert out.obstacles == (((20.0, 20.0), (30.0, 20.0), (25.0, 30.0)),)
    assert isinstance(out.bounds[0], float)
    bad = Scenario(
        "bad",
        (0, 0, 50, 50),
        (),
        (VehicleSpec(start=(5, 5, 0), goal=(45, 45), speed=float("nan")),),
    )  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"vehicles\[0\].speed: must be finite"):
        validate_scenario(bad)
    wrong = Scenario("bad", (0, 0, 50, 50), (), ("car",))  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]: must be a VehicleSpec"):
        validate_scenario(wrong)
    with pytest.raises(ScenarioError, match="expected a Scenario"):
        validate_scenario({"name": "x"})  # type: ignore[arg-type]
