"""Micro-benchmark of the exact geometry the environment runs at every step.

Prints microseconds per call of ``ObstacleSet.rects_hit_obstacles``, ``rect_pairs_overlap``
and ``lidar_scan`` for 4 and 8 cars (32 beams, 50 m range, 20 obstacles of 4-8 vertices,
many non-convex, in a 100 m x 100 m world), with the cars placed at random or next to
obstacles (so that the exact narrow phase runs), and compares each with shapely 2 / GEOS
doing the same job on the same cases:

- obstacles: ``STRtree.query(rects, predicate="intersects")`` (vectorized GEOS);
- car pairs: ``STRtree`` self-query with ``predicate="intersects"``;
- lidar: ``shapely.intersection`` of all beam segments with the union of all edges.

Times are CPU time of this process (``time.process_time``), best of 5 repeats, so that
other load on a shared machine inflates them less.

    python benchmarks/geometry.py [--out results/geometry/benchmark.md]

The table is also written as Markdown to ``--out`` (atomically).
"""

from __future__ import annotations

import argparse
import time
import timeit
from collections.abc import Callable

import numpy as np
import shapely

from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.machine_info import machine_summary
from dsbp_env.geometry import (
    ObstacleSet,
    beam_angles,
    footprint_corners,
    lidar_scan,
    rect_pairs_overlap,
)

N_OBSTACLES = 20
N_BEAMS = 32
MAX_RANGE = 50.0
BOUNDS = (0.0, 0.0, 100.0, 100.0)
LENGTH, WIDTH = 4.5, 1.8


def make_obstacles(rng: np.random.Generator) -> list[np.ndarray]:
    """20 simple star-shaped polygons with 4-8 vertices (many non-convex)."""
    polys: list[np.ndarray] = []
    while len(polys) < N_OBSTACLES:
        n = int(rng.integers(4, 9))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        rad = rng.uniform(2.0, 6.0, n)
        p = rng.uniform(8, 92, 2) + np.column_stack((rad * np.cos(ang), rad * np.sin(ang)))
        if shapely.Polygon(p).is_valid:
            polys.append(p)
    return polys


def make_poses(rng: np.random.Generator, polys: list[np.ndarray], n: int, near: bool) -> np.ndarray:
    """``n`` poses whose footprints avoid the obstacles and each other (so every lidar origin
    is in free space); with ``near`` each car is 3-7 m from an obstacle's centre."""
    free = (
        shapely.box(*BOUNDS)
        .buffer(-1.0)
        .difference(shapely.union_all([shapely.Polygon(p) for p in polys]))
    )
    centres = np.array([p.mean(axis=0) for p in polys])
    poses: list[np.ndarray] = []
    while len(poses) < n:
        if near:
            a = rng.uniform(0, 2 * np.pi)
            xy = centres[rng.integers(len(polys))] + rng.uniform(3, 7) * np.array(
                [np.cos(a), np.sin(a)]
            )
        else:
            xy = rng.uniform(5, 95, 2)
        pose = np.array([xy[0], xy[1], rng.uniform(-np.pi, np.pi)])
        rect = shapely.Polygon(footprint_corners(pose[None], LENGTH, WIDTH)[0])
        if free.contains(rect):
            poses.append(pose)
            free = free.difference(rect)
    return np.array(poses)


def per_call_us(fn: Callable[[], object], number: int) -> float:
    """Best of 5 repeats, CPU microseconds per call."""
    runs = timeit.repeat(fn, number=number, repeat=5, timer=time.process_time)
    return min(runs) / number * 1e6


def shapely_lidar(
    poses: np.ndarray, world: shapely.Geometry, n_beams: int, max_range: float
) -> np.ndarray:
    """Reference scan: all beam segments intersected with the union of all edges at once."""
    n = poses.shape[0]
    ang = poses[:, 2:3] + beam_angles(n_beams)[None, :]
    start = np.repeat(poses[:, :2], n_beams, axis=0)
    end = start + max_range * np.stack((np.cos(ang), np.sin(ang)), axis=-1).reshape(-1, 2)
    beams = shapely.linestrings(np.stack((start, end), axis=1))
    pts, idx = shapely.get_coordinates(shapely.intersection(beams, world), return_index=True)
    out = np.full(n * n_beams, max_range)
    np.minimum.at(out, idx, np.linalg.norm(pts - start[idx], axis=1))
    return out.reshape(n, n_beams)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/geometry/benchmark.md", help="Markdown table")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    polys = make_obstacles(rng)
    obs = ObstacleSet(polys, BOUNDS)
    shp_polys = [shapely.Polygon(p) for p in polys]
    tree = shapely.STRtree(shp_polys)
    machine = machine_summary({"shapely": shapely.__version__})
    print(f"machine: {machine}")
    print(
        f"world: {N_OBSTACLES} obstacles ({len(obs.segments)} static segments incl. bounds), "
        f"{N_BEAMS} beams, range {MAX_RANGE:g} m; CPU us per call, best of 5"
    )
    print(
        f"{'cars':>4} {'placement':>9} | {'hit_obstacles':>13} {'shapely':>8} {'ratio':>6} | "
        f"{'pairs_overlap':>13} {'shapely':>8} {'ratio':>6} | "
        f"{'lidar_scan':>10} {'shapely':>8} {'ratio':>6} | {'sum':>6}"
    )
    rows = [
        "| cars | placement | rects_hit_obstacles | shapely | ratio | rect_pairs_overlap "
        "| shapely | ratio | lidar_scan | shapely | ratio |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n in (4, 8):
        for placement in ("random", "near"):
            poses = make_poses(rng, polys, n, near=placement == "near")
            corners = footprint_corners(poses, LENGTH, WIDTH)
            self_index = np.arange(n)
            edges = [shapely.Polygon(p).exterior for p in polys]
            edges += [shapely.Polygon(c).exterior for c in corners]
            world = shapely.union_all([*edges, shapely.box(*BOUNDS).exterior])

            def shp_hit(c: np.ndarray = corners) -> np.ndarray:
                hit = np.zeros(len(c), dtype=bool)
                hit[tree.query(shapely.polygons(c), predicate="intersects")[0]] = True
                return hit

            def shp_pairs(c: np.ndarray = corners) -> np.ndarray:
                rects = shapely.polygons(c)
                i, j = shapely.STRtree(rects).query(rects, predicate="intersects")
                out = np.zeros((len(c), len(c)), dtype=bool)
                out[i, j] = True
                np.fill_diagonal(out, False)
                return out

            def ours_lidar(
                p: np.ndarray = poses, c: np.ndarray = corners, s: np.ndarray = self_index
            ) -> np.ndarray:
                return lidar_scan(p[:, :2], p[:, 2], N_BEAMS, MAX_RANGE, obs, c, s)

            def shp_lidar(p: np.ndarray = poses, w: shapely.Geometry = world) -> np.ndarray:
                # Other cars are part of ``world``; the own car's edges would be hit at once,
                # so the oracle is only asserted for equality, timed as is.
                return shapely_lidar(p, w, N_BEAMS, MAX_RANGE)

            assert np.array_equal(shp_hit(), obs.rects_hit_obstacles(corners))
            assert np.array_equal(shp_pairs(), rect_pairs_overlap(corners))
            t_hit = per_call_us(lambda c=corners: obs.rects_hit_obstacles(c), 2000)
            t_hit_s = per_call_us(shp_hit, 2000)
            t_pair = per_call_us(lambda c=corners: rect_pairs_overlap(c), 2000)
            t_pair_s = per_call_us(shp_pairs, 1000)
            t_lidar = per_call_us(ours_lidar, 1000)
            t_lidar_s = per_call_us(shp_lidar, 20)
            print(
                f"{n:>4} {placement:>9} | "
                f"{t_hit:>13.1f} {t_hit_s:>8.1f} {t_hit_s / t_hit:>5.2f}x | "
                f"{t_pair:>13.1f} {t_pair_s:>8.1f} {t_pair_s / t_pair:>5.2f}x | "
                f"{t_lidar:>10.1f} {t_lidar_s:>8.0f} {t_lidar_s / t_lidar:>5.0f}x | "
                f"{t_hit + t_pair + t_lidar:>6.1f}"
            )
            rows.append(
                f"| {n} | {placement} | {t_hit:.1f} | {t_hit_s:.1f} | {t_hit_s / t_hit:.2f}x "
                f"| {t_pair:.1f} | {t_pair_s:.1f} | {t_pair_s / t_pair:.2f}x "
                f"| {t_lidar:.1f} | {t_lidar_s:.0f} | {t_lidar_s / t_lidar:.0f}x |"
            )
    print("ratio = shapely time / dsbp time for the same result (> 1: dsbp is faster)")
    err = check_lidar_against_shapely(rng, polys, obs)
    text = (
        f"CPU microseconds per call (best of 5), {N_OBSTACLES} obstacles, {N_BEAMS} beams, "
        f"{MAX_RANGE:g} m range; ratio = shapely time / dsbp time.\n"
        f"Machine: {machine}. Lidar vs shapely reference: max |difference| {err:.1e} m.\n\n"
        + "\n".join(rows)
        + "\n"
    )
    write_text_atomic(args.out, text)
    print(f"wrote {args.out}")


def check_lidar_against_shapely(
    rng: np.random.Generator, polys: list[np.ndarray], obs: ObstacleSet
) -> float:
    """Assert that the scan equals the shapely reference (cars excluded) on random poses."""
    poses = make_poses(rng, polys, 8, near=True)
    world = shapely.union_all(
        [shapely.Polygon(p).exterior for p in polys] + [shapely.box(*BOUNDS).exterior]
    )
    ours = lidar_scan(poses[:, :2], poses[:, 2], N_BEAMS, MAX_RANGE, obs)
    ref = shapely_lidar(poses, world, N_BEAMS, MAX_RANGE)
    err = float(np.abs(ours - ref).max())
    assert err < 1e-9, err
    print(f"lidar vs shapely reference (8 cars x {N_BEAMS} beams): max |difference| = {err:.1e} m")
    return err


if __name__ == "__main__":
    main()
