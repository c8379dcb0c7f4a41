"""The benchmark categories build valid instances, and the independent verification catches
collisions (obstacles, cars, cars parked)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers.vt_synthetic import straight_path

from dsbp_env.scenarios.validation import validate_scenario
from planners.experiments.benchmark_set import CATEGORIES, make_instance, run_one, verify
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
    row = run_one("goals_starts", 0, "alternatives", "park", 120.0)  # ~2 s when idle
    assert row["success"] and row["verified"], row
    assert row["makespan_s"] > 0 and row["cars_apart_parked"]


def test_the_cpu_clock_budgets_process_time_and_is_restored() -> None:
    import time

    from planners.experiments.benchmark_set import planner_clock

    wall = time.perf_counter
    with planner_clock("cpu"):
        assert time.perf_counter is time.process_time
        time.sleep(0.2)  # sleeping takes no CPU time
    assert time.perf_counter is wall
    with pytest.raises(ValueError, match="unknown benchmark clock 'gpu'"):
        with planner_clock("gpu"):
            pass
    row = run_one("forest2", 0, "paper", "leave", 60.0, clock="cpu")
    assert row["clock"] == "cpu" and row["success"] and time.perf_counter is wall


def test_a_witness_round_trips_and_a_tampered_one_fails(tmp_path) -> None:
    from planners.experiments import witness

    row = run_one("goals_starts", 1, "alternatives", "park", 120.0)
    assert row["success"] and "_plan" in row  # verified with every car parked: a witness
    witness.save(tmp_path, "goals_starts", {1: row["_plan"]})
    stored = witness.load(tmp_path, "goals_starts")
    assert witness.check(make_instance("goals_starts", 1), stored[1])
    assert not witness.check(make_instance("goals_starts", 2), stored[1])  # other starts
    bad = dict(stored[1])
    car = dict(bad["cars"][0])
    car["pose"] = [[x, y + 1.5, th] for x, y, th in car["pose"]]  # through another car
    bad["cars"] = [car, *bad["cars"][1:]]
    assert witness.from_record(bad)[0].path.length > 0 and not witness.check(
        make_instance("goals_starts", 1), bad
    )  # it no longer starts at its start
    assert witness.load(tmp_path, "swap2") == {}


def test_runs_saved_as_csv_read_back_and_counted_once(tmp_path) -> None:
    from planners.experiments.benchmark_set import _csv_text, _first_of_each, read_rows

    rows = [
        {
            "category": "swap2",
            "seed": 0,
            "mode": "alternatives",
            "goal_policy": "park",
            "status": "exact",
            "success": True,
            "seconds": 1.5,
            "makespan_s": 14.0,
            "obstacle_clear": True,
            "cars_apart": True,
            "cars_apart_parked": True,
            "verified": True,
            "_plan": {"not": "written"},
        },
        {
            "category": "swap2",
            "seed": 1,
            "mode": "paper",
            "goal_policy": "park",
            "status": "infeasible",
            "success": False,
            "seconds": 9.0,
        },
    ]
    path = tmp_path / "runs.csv"
    path.write_text(_csv_text(rows))
    back = read_rows(path)
    assert back[0]["success"] is True and back[0]["makespan_s"] == 14.0 and "_plan" not in back[0]
    assert back[1]["success"] is False and "makespan_s" not in back[1]
    assert _first_of_each(back + back) == back
    assert back[0]["clock"] == "wall"
    old = "\n".join(  # a file from before the clock column reads as wall-clock runs
        ",".join(line.split(",")[:-1]) for line in path.read_text().splitlines()
    )
    (tmp_path / "old.csv").write_text(old + "\n")
    assert read_rows(tmp_path / "old.csv") == back
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match=r"is not a benchmark_runs\.csv"):
        read_rows(tmp_path / "other.csv")


def test_only_seeds_runs_just_those_instances_and_refuses_others() -> None:
    from planners.experiments.benchmark_set import run_benchmark

    rows = run_benchmark(
        ["goals_starts"], 3, 10.0, ["paper"], ["park"], progress=False, only_seeds=[2, 0]
    )
    assert [r["seed"] for r in rows] == [0, 2] and all(r["verified"] for r in rows)
    for bad in ([3], [-1], []):
        with pytest.raises(ValueError, match=r"only_seeds must be a non-empty subset of 0\.\.2"):
            run_benchmark(["goals_starts"], 3, 10.0, ["paper"], ["park"], only_seeds=bad)


@pytest.mark.parametrize(
    "category", ["swap2", "swap3", "swap4", "alcove", "window4", "wall_start_reverse"]
)
def test_the_committed_witnesses_solve_their_instances(category: str) -> None:
    from pathlib import Path

    from planners.experiments import witness

    folder = Path(__file__).resolve().parents[2] / "benchmarks/results/dsbp/witnesses"
    stored = witness.load(folder, category)
    assert len(stored) >= 8
    for seed in sorted(stored)[:2]:
        assert witness.check(make_instance(category, seed), stored[seed])


def test_wall_start_reverse_is_wall_start_with_the_reverse_gear() -> None:
    for seed in range(3):
        fwd, rev = make_instance("wall_start", seed), make_instance("wall_start_reverse", seed)
        assert fwd.obstacles == rev.obstacles and fwd.bounds == rev.bounds
        for a, b in zip(fwd.vehicles, rev.vehicles, strict=True):
            assert (a.start, a.goal, a.goal_radius, a.speed) == (
                b.start,
                b.goal,
                b.goal_radius,
                b.speed,
            )
            assert a.params.max_reverse_speed == 0.0 and b.params.max_reverse_speed == 2.0
