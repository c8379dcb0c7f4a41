"""The procedural generator's compiled predicates against shapely on random polygons."""

from __future__ import annotations

import math

import numpy as np
import shapely

from dsbp_env.scenarios import procedural_kernels as k


def _polygon(rng: np.random.Generator, convex: bool, centre=(0.0, 0.0), radius=5.0):
    out, scratch = np.zeros((k.MAX_VERTICES, 2)), np.zeros((k.MAX_VERTICES, 2))
    n = int(rng.integers(5, 10))
    m = k.draw_polygon(
        centre[0],
        centre[1],
        radius,
        n,
        rng.uniform(-0.3, 0.3, 9),
        rng.uniform(0, 2 * math.pi),
        rng.random(9),
        convex,
        out,
        scratch,
    )
    return out, m


def test_drawn_polygons_are_simple_and_sized() -> None:
    rng = np.random.default_rng(0)
    for i in range(400):
        convex = i % 2 == 0
        pts, m = _polygon(rng, convex, (10.0, -3.0), 4.0)
        poly = shapely.Polygon(pts[:m])
        assert poly.is_valid and poly.area > 0.0 and m >= 3
        assert np.all(np.hypot(pts[:m, 0] - 10.0, pts[:m, 1] + 3.0) <= 4.0 + 1e-3)
        assert np.all(np.abs(pts[:m] * 1000 - np.round(pts[:m] * 1000)) < 1e-6)  # 1 mm grid
        if convex:
            assert abs(poly.convex_hull.area - poly.area) < 1e-9
        assert poly.exterior.is_ccw


def test_convex_hull_matches_shapely() -> None:
    rng = np.random.default_rng(1)
    out = np.zeros((k.MAX_VERTICES, 2))
    for _ in range(300):
        pts = rng.uniform(-5, 5, (k.MAX_VERTICES, 2))
        m = int(rng.integers(3, 10))
        h = k.convex_hull(pts, m, out)
        ref = shapely.MultiPoint(pts[:m]).convex_hull
        assert shapely.Polygon(out[:h]).equals_exact(ref.normalize(), 1e-12) or math.isclose(
            shapely.Polygon(out[:h]).symmetric_difference(ref).area, 0.0, abs_tol=1e-12
        )
        assert h == len(ref.exterior.coords) - 1


def test_point_and_polygon_distances_match_shapely() -> None:
    rng = np.random.default_rng(2)
    for i in range(300):
        p, m = _polygon(rng, i % 2 == 0)
        q, n = _polygon(rng, i % 3 == 0, tuple(rng.uniform(-14, 14, 2)))
        sp, sq = shapely.Polygon(p[:m]), shapely.Polygon(q[:n])
        x, y = rng.uniform(-9, 9, 2)
        assert math.isclose(
            k.point_polygon_distance(x, y, p, m), sp.distance(shapely.Point(x, y)), abs_tol=1e-9
        )
        d = sp.distance(sq)
        for gap in (0.5 * d, d - 1e-6, d + 1e-6, 2.0 * d + 1.0):
            if gap > 0.0:
                assert k.polygons_closer(p, m, q, n, gap) == (d < gap)


def test_nested_polygons_are_at_distance_zero() -> None:
    rng = np.random.default_rng(3)
    big, m = _polygon(rng, True, radius=10.0)
    small, n = _polygon(rng, False, radius=1.0)
    assert k.polygons_closer(big, m, small, n, 1e-9)
    assert k.polygons_closer(small, n, big, m, 1e-9)
    assert k.point_polygon_distance(0.0, 0.0, big, m) == 0.0
