"""Scenario input the validator used to accept or crash on: one ScenarioError, naming the field."""

from __future__ import annotations

import json
import resource
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import dsbp_env
from dsbp_env.errors import ScenarioError
from dsbp_env.geometry.collision import ObstacleSet, rects_out_of_bounds
from dsbp_env.scenarios.io import load_scenario, scenario_from_dict
from dsbp_env.scenarios.validation import start_corners

BASE: dict[str, Any] = {
    "name": "t",
    "bounds": [0, 0, 100, 100],
    "obstacles": [[[40, 40], [60, 40], [60, 60], [40, 60]]],
    "vehicles": [{"start": [10, 20, 0.0], "goal": [90, 80]}],
}


def _with(**changes: Any) -> dict[str, Any]:
    return json.loads(json.dumps({**BASE, **changes}))


def _raises(data: Any, *fragments: str) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    msg = str(info.value)
    assert "\n" not in msg
    for f in fragments:
        assert f in msg, (f, msg)
    return msg


def test_errors_are_value_errors_exported_at_top_level() -> None:
    assert issubclass(dsbp_env.ScenarioError, ValueError)
    assert issubclass(dsbp_env.ConfigError, ValueError)
    _raises(_with(name=3), "name")  # a wrong type is a ScenarioError too (was TypeError)
    _raises(_with(vehicles=[{"start": "a", "goal": [1, 1]}]), "vehicles[0].start")


def test_start_touching_the_bounds_fails_validation_like_the_env_crash() -> None:
    # a 4.5 m car with its rear edge exactly on x = 0 (heading 0: its corners are exact)
    data = _with(vehicles=[{"start": [2.25, 20, 0.0], "goal": [90, 80]}])
    s = scenario_from_dict(data, validate=False)
    assert rects_out_of_bounds(start_corners(s.vehicles[0]), s.bounds)[0]  # the env's rule
    _raises(data, "vehicles[0].start", "strictly inside the bounds")
    scenario_from_dict(_with(vehicles=[{"start": [2.26, 20, 0.0], "goal": [90, 80]}]))


def test_sliver_obstacle_fails_validation_like_the_env() -> None:
    sliver = [[10, 10], [50, 10], [50, 10 + 1e-12], [10, 10 + 1e-12]]
    with pytest.raises(ScenarioError, match="zero area"):
        ObstacleSet([np.array(sliver)], (0, 0, 100, 100))
    _raises(_with(obstacles=[sliver]), "obstacles[0]", "zero area")


@pytest.mark.parametrize("value", [1e308, -1e7, 1e6 + 1])
def test_coordinates_are_bounded(value: float) -> None:
    _raises(
        _with(bounds=[0, 0, value, 100]) if value > 0 else _with(bounds=[value, 0, 100, 100]),
        "bounds[",
        "out of range",
    )
    _raises(_with(vehicles=[{"start": [10, 20, value], "goal": [90, 80]}]), "vehicles[0].start[2]")


def _load_text(tmp_path: Path, text: str | bytes) -> str:
    path = tmp_path / "bad.json"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith("scenario file 'bad.json': ") and "\n" not in msg
    return msg


def test_huge_integer_literal(tmp_path: Path) -> None:
    text = json.dumps(BASE).replace("[0, 0, 100, 100]", "[0, 0, 1" + "0" * 320 + ", 100]")
    assert "bounds[2]" in _load_text(tmp_path, text)
    assert "invalid JSON" in _load_text(tmp_path, '{"name": ' + "9" * 5000 + "}")


def test_deep_nesting(tmp_path: Path) -> None:
    assert "nested too deeply" in _load_text(tmp_path, "[" * 100_000 + "]" * 100_000)
    assert "obstacles" in _load_text(tmp_path, json.dumps({**BASE, "obstacles": [[[[[[]]]]]]}))


@pytest.mark.parametrize(
    ("literal", "field"),
    [
        ("NaN", "vehicles[0].speed"),
        ("Infinity", "vehicles[0].speed"),
        ("-Infinity", "vehicles[0].speed"),
    ],
)
def test_non_finite_literals_name_the_field(tmp_path: Path, literal: str, field: str) -> None:
    d = json.loads(json.dumps(BASE))
    d["vehicles"][0]["speed"] = "@"
    msg = _load_text(tmp_path, json.dumps(d).replace('"@"', literal))
    assert f"{field}: must be finite" in msg


@pytest.mark.parametrize(
    ("encoded", "fragment"),
    [
        (json.dumps({**BASE, "name": "café"}, ensure_ascii=False).encode("latin-1"), "not UTF-8"),
        (json.dumps(BASE).encode("utf-16"), "UTF-16"),
        (json.dumps(BASE).encode("utf-16-le"), "NUL bytes"),
        (
            bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8)),
            "save it as UTF-8",
        ),
    ],
)
def test_non_utf8_files(tmp_path: Path, encoded: bytes, fragment: str) -> None:
    assert fragment in _load_text(tmp_path, encoded)


def test_utf8_with_bom_loads(tmp_path: Path) -> None:
    path = tmp_path / "bom.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(BASE).encode())
    assert load_scenario(path).name == "t"


def _ring(n: int, wiggle: float = 0.0) -> list[list[float]]:
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 10 + wiggle * (np.arange(n) % 2)
    return np.c_[50 + r * np.cos(th), 70 + r * np.sin(th)].tolist()


def test_huge_polygon_is_refused_quickly_with_little_memory() -> None:
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.process_time()  # CPU time: a loaded machine cannot fail it
    _raises(_with(obstacles=[_ring(10_000)]), "obstacles[0]", "10000 vertices", "at most 1000")
    assert time.process_time() - t < 1.0
    # the simplicity check is GEOS's (n log n): a 1000-vertex crossing ring is found at once
    bad = _ring(1000)
    bad[10], bad[500] = bad[500], bad[10]
    _raises(_with(obstacles=[bad]), "obstacles[0]", "not simple")
    scenario_from_dict(_with(obstacles=[_ring(1000, wiggle=1.0)]))  # a star at the cap is valid
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 200_000  # kB


def test_many_cars_and_obstacles_validate_in_n_log_n_or_are_capped() -> None:
    cars = [
        {"start": [10.0 + 8 * (i % 100), 10.0 + 6 * (i // 100), 0.0], "goal": [5, 5]}
        for i in range(1000)
    ]
    blocks = [[[x, 70], [x + 1, 70], [x + 1, 71]] for x in np.arange(5.0, 805.0, 0.4)]
    t = time.process_time()
    scenario_from_dict(_with(bounds=[0, 0, 820, 80], vehicles=cars, obstacles=blocks))
    assert time.process_time() - t < 5.0  # was O(cars x (cars + obstacles)) shapely calls
    _raises(_with(vehicles=cars * 2), "vehicles", "at most 1000")
    _raises(_with(obstacles=blocks * 2), "obstacles", "at most 2000")
