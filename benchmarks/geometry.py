"""Micro-benchmark of the exact geometry used at every environment step.

Prints microseconds per call of ``ObstacleSet.rects_hit_obstacles``, ``rect_pairs_overlap``
and ``lidar_scan`` for 4 and 8 cars (32 beams, 20 obstacles of 4-8 vertices, some
non-convex, in a 100 m x 100 m world), and compares the obstacle check with shapely 2
(GEOS ``STRtree.query(..., predicate="intersects")`` on the same rectangles).

    python benchmarks/geometry.py
"""

from __future__ import annotations

import os
import platform
import timeit

import numpy as np
import shapely

from dsbp_env.geometry import ObstacleSet, footprint_corners, lidar_scan, rect_pairs_overlap

N_OBSTACLES = 20
N_BEAMS = 32
MAX_RANGE = 50.0
BOUNDS = (0.0, 0.0, 100.0, 100.0)


def machine() -> str:
    """CPU model, cores and library versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"NumPy {np.__version__}, shapely {shapely.__version__}"
    )


def make_obstacles(rng: np.random.Generator) -> list[np.ndarray]:
    """20 simple polygons: star-shaped with 4-8 vertices (many non-convex)."""
    polys: list[np.ndarray] = []
    while len(polys) < N_OBSTACLES:
        n = int(rng.integers(4, 9))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        rad = rng.uniform(2.0, 6.0, n)
        p = rng.uniform(8, 92, 2) + np.column_stack((rad * np.cos(ang), rad * np.sin(ang)))
        if shapely.Polygon(p).is_valid:
            polys.append(p)
    return polys


def make_poses(rng: np.random.Generator, n: int, near: bool) -> np.ndarray:
    """Random poses; with ``near`` each car sits next to an obstacle (exact test runs)."""
    xy = rng.uniform(5, 95, (n, 2))
    if near:
        xy = rng.uniform(8, 92, (n, 2)) * 0.0 + rng.uniform(-4, 4, (n, 2))
    return np.column_stack((xy, rng.uniform(-np.pi, np.pi, n)))


def per_call_us(fn, number: int) -> float:
    """Best of 5 repeats, microseconds per call."""
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def main() -> None:
    rng = np.random.default_rng(0)
    polys = make_obstacles(rng)
    obs = ObstacleSet(polys, BOUNDS)
    tree = shapely.STRtree([shapely.Polygon(p) for p in polys])
    centres = np.array([p.mean(axis=0) for p in polys])
    print(f"machine: {machine()}")
    print(
        f"world: {N_OBSTACLES} obstacles ({len(obs.segments)} static segments incl. bounds), "
        f"{N_BEAMS} beams, range {MAX_RANGE:g} m"
    )
    header = (
        f"{'cars':>4} {'placement':>9} {'hit_obstacles':>14} {'shapely':>9} {'ratio':>6} "
        f"{'pairs_overlap':>14} {'lidar_scan':>11} {'total':>8}  [us per call]"
    )
    print(header)
    for n in (4, 8):
        for placement in ("random", "near"):
            xy = rng.uniform(5, 95, (n, 2))
            if placement == "near":  # car centres 3-7 m from obstacle centres
                pick = centres[rng.integers(0, len(polys), n)]
                off = rng.uniform(3, 7, n)
                a = rng.uniform(0, 2 * np.pi, n)
                xy = pick + off[:, None] * np.column_stack((np.cos(a), np.sin(a)))
            poses = np.column_stack((xy, rng.uniform(-np.pi, np.pi, n)))
            corners = footprint_corners(poses, 4.5, 1.8)
            self_index = np.arange(n)

            def shapely_check(c: np.ndarray = corners) -> np.ndarray:
                rects = shapely.polygons(c)
                hit = np.zeros(len(c), dtype=bool)
                hit[tree.query(rects, predicate="intersects")[0]] = True
                return hit

            assert np.array_equal(shapely_check(), obs.rects_hit_obstacles(corners))
            t_hit = per_call_us(lambda c=corners: obs.rects_hit_obstacles(c), 2000)
            t_shp = per_call_us(shapely_check, 2000)
            t_pair = per_call_us(lambda c=corners: rect_pairs_overlap(c), 2000)
            t_lidar = per_call_us(
                lambda p=poses, c=corners, s=self_index: lidar_scan(
                    p[:, :2], p[:, 2], N_BEAMS, MAX_RANGE, obs, c, s
                ),
                500,
            )
            total = t_hit + t_pair + t_lidar
            print(
                f"{n:>4} {placement:>9} {t_hit:>14.1f} {t_shp:>9.1f} {t_shp / t_hit:>5.1f}x "
                f"{t_pair:>14.1f} {t_lidar:>11.1f} {total:>8.1f}"
            )
    print("ratio = shapely time / dsbp time for the same obstacle check (higher is better)")


if __name__ == "__main__":
    main()
