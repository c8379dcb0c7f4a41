"""Witness plans of the benchmark instances: a verified plan shows that an instance is solvable.

A witness is one plan of one instance (category, seed) that passed the exact checks of
:func:`planners.experiments.benchmark_set.verify` every 0.02 s, *including* the check with every
car parked at its goal, so it is a solution under both goal policies. It is stored as JSON
(one file per category, ``{seed: record}``): per car the path poses ``(t, x, y, theta)``
rounded to 0.1 mm / 1e-5 rad and the timing knots ``(t, s, v)``; :func:`from_record` rebuilds
the timed trajectories exactly as stored, and :func:`check` re-verifies them, so the stored
plan itself is the witness (not the plan before rounding).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env.geometry import footprint_corners
from dsbp_env.scenarios.scenario import Scenario
from planners.separation import min_separation
from planners.timed_trajectory import TimedTrajectory
from planners.trajectory import Trajectory


def to_record(trajectories: list[TimedTrajectory], mode: str, policy: str) -> dict[str, Any]:
    """A JSON-able record of a plan (poses rounded as documented above)."""
    cars = []
    for tr in trajectories:
        p = tr.path
        cars.append(
            {
                "t": np.round(p.t, 4).tolist(),
                "pose": np.column_stack(
                    [np.round(p.states[:, :2], 4), np.round(p.states[:, 2], 5)]
                ).tolist(),
                "knots": np.round(
                    np.column_stack([tr.t_knots, tr.s_knots, tr.v_knots]), 6
                ).tolist(),
                "length": tr.length,
                "width": tr.width,
                "vehicle": tr.vehicle,
                "parks": tr.parks,
            }
        )
    return {"mode": mode, "goal_policy": policy, "cars": cars}


def from_record(record: dict[str, Any]) -> list[TimedTrajectory]:
    """The timed trajectories of a record (as stored, after rounding)."""
    out = []
    for car in record["cars"]:
        pose = np.asarray(car["pose"], dtype=np.float64)
        states = np.zeros((pose.shape[0], 6))
        states[:, :3] = pose
        path = Trajectory(np.asarray(car["t"], dtype=np.float64), states, np.zeros(pose.shape[0]))
        knots = np.asarray(car["knots"], dtype=np.float64)
        s = np.clip(knots[:, 1], 0.0, path.length)
        t, v = knots[:, 0], knots[:, 2]
        if t.size > 1:  # rounding moves the knots a little: keep them consistent
            s = np.concatenate([[s[0]], s[0] + np.cumsum(0.5 * (v[:-1] + v[1:]) * np.diff(t))])
            s = np.minimum(s, path.length)
        out.append(
            TimedTrajectory(
                path,
                t,
                s,
                v,
                length=car["length"],
                width=car["width"],
                vehicle=car["vehicle"],
                parks=car["parks"],
            )
        )
    return out


def check(scenario: Scenario, record: dict[str, Any]) -> bool:
    """True if the stored plan solves ``scenario``: one trajectory per car, from its start
    pose (within 1 mm / 1 mrad) into its goal disc, passing every exact check, cars parked too.
    """
    trajs = from_record(record)
    if len(trajs) != scenario.n_vehicles:
        return False
    for tr, spec in zip(trajs, scenario.vehicles, strict=True):
        start, end = tr.pose_at(0.0), tr.pose_at(tr.t_end)
        dth = (start[2] - spec.start[2] + np.pi) % (2 * np.pi) - np.pi
        if np.hypot(*(start[:2] - spec.start[:2])) > 1e-3 or abs(dth) > 1e-3:
            return False
        if np.hypot(*(end[:2] - np.asarray(spec.goal))) > spec.goal_radius:
            return False
    return all(verify(scenario, trajs).values())


def verify(scenario: Scenario, trajectories: list, dt: float = 0.02) -> dict[str, bool]:
    """Exact checks every ``dt`` [s]: obstacles and bounds, pairs, pairs with cars parked."""
    t_end = max(tr.t_end for tr in trajectories)
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    box = shapely.box(*scenario.bounds)
    walls = shapely.union_all(
        [shapely.Polygon(p) for p in scenario.obstacle_arrays()] or [shapely.Point(-1e9, -1e9)]
    )
    clear = True
    for tr in trajectories:
        polys = shapely.polygons(footprint_corners(tr.pose_at(t), tr.length, tr.width))
        seen = tr.is_present(t)
        clear &= bool(np.all(shapely.within(polys[seen], box)))
        clear &= not bool(np.any(shapely.intersects(polys[seen], walls)))
    apart = min_separation(trajectories, dt) > 0.0
    parked = [dataclasses.replace(tr, parks=True) for tr in trajectories]
    apart_parked = min_separation(parked, dt) > 0.0
    return {"obstacle_clear": clear, "cars_apart": apart, "cars_apart_parked": apart_parked}


def load(folder: Path, category: str) -> dict[int, dict[str, Any]]:
    """The witnesses of ``category`` in ``folder`` ({} if there is no file)."""
    path = Path(folder) / f"{category}.json"
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"cannot read witnesses {path}: {exc}") from exc
    return {int(k): v for k, v in data.items()}


def save(folder: Path, category: str, witnesses: dict[int, dict[str, Any]]) -> Path:
    """Write the witnesses of ``category`` (atomically) and return the file."""
    path = Path(folder) / f"{category}.json"
    text = json.dumps({str(k): witnesses[k] for k in sorted(witnesses)}, separators=(",", ":"))
    write_text_atomic(path, text + "\n")
    return path
