"""The benchmark categories build valid instances, and the independent verification catches
collisions (obstacles, cars, cars parked)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers.vt_synthetic import straight_path

from dsbp_env.scenarios.validation import validate_scenario
from planners.experiments.benchmark_set import (
    CATEGORIES,
    check_witness,
    make_instance,
    run_one,
    verify,
)
from planners.timed_trajectory import TimedTrajectory


@pytest.mark.parametrize("category", list(CATEGORIES))
def test_every_category_builds_valid_instances(category: str) -> None:
    for seed in range(2):
        sc = validate_scenario(make_instance(category, seed))
        assert sc.n_vehicles >= 1
    with pytest.raises(ValueError, match="unknown benchmark category"):
        make_instance("swap9", 0)


def test_verify_catches_obstacle_car_and_parked_car_collisions() -> None:
    sc = make_instance("goals_starts", 0)  # an 8 m block in the middle of an 80 m map
    through = TimedTrajectory.constant_speed(straight_path((20.0, 40.0), 0.0, 40.0), 10.0)
    assert not verify(sc, [through])["obstacle_clear"]
    a = TimedTrajectory.constant_speed(straight_path((5.0, 10.0), 0.0, 20.0), 10.0)
    b = TimedTrajectory.constant_speed(straight_path((45.0, 10.0), np.pi, 20.0), 10.0)
    assert not verify(sc, [a, b])["cars_apart"]  # they meet at x = 25, t = 2 s
    c = TimedTrajectory.constant_speed(straight_path((5.0, 70.0), 0.0, 20.0), 10.0)
    d = TimedTrajectory.constant_speed(straight_path((25.0, 40.0), np.pi / 2, 36.0), 10.0)
    checks = verify(sc, [c, d])  # d passes (25, 70) at t = 3 s; c arrived there at 2 s
    assert checks["cars_apart"] and not checks["cars_apart_parked"]
    assert verify(sc, [dataclasses.replace(c, parks=True), d])["cars_apart"] is False


def test_a_benchmark_run_is_planned_and_verified() -> None:
    row = run_one("goals_starts", 0, "alternatives", "park", 20.0)
    assert row["success"] and row["verified"], row
    assert row["makespan_s"] > 0 and row["cars_apart_parked"]


def test_a_witness_round_trips_and_a_tampered_one_fails(tmp_path) -> None:
    from planners.experiments import witness

    row = run_one("goals_starts", 1, "alternatives", "park", 20.0)
    assert row["success"] and "_plan" in row  # verified with every car parked: a witness
    witness.save(tmp_path, "goals_starts", {1: row["_plan"]})
    stored = witness.load(tmp_path, "goals_starts")
    assert check_witness("goals_starts", 1, stored[1])
    assert not check_witness("goals_starts", 2, stored[1])  # another instance's starts
    bad = dict(stored[1])
    car = dict(bad["cars"][0])
    car["pose"] = [[x, y + 1.5, th] for x, y, th in car["pose"]]  # through another car
    bad["cars"] = [car, *bad["cars"][1:]]
    assert witness.from_record(bad)[0].path.length > 0 and not check_witness(
        "goals_starts", 1, bad)  # it no longer starts at its start
    assert witness.load(tmp_path, "swap2") == {}
