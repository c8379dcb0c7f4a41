"""Exact collision geometry: hand-computed cases and shapely as an oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from helpers.geometry_oracles import convex_pieces as python_convex_pieces

from dsbp_env.geometry import (
    ObstacleSet,
    footprint_corners,
    points_in_polygon,
    rect_pairs_overlap,
    segments_intersect,
)
from dsbp_env.geometry.convex import convex_pieces, is_convex

L, W = 4.5, 1.8
BOUNDS = (-100.0, -100.0, 100.0, 100.0)
# U-shaped obstacle: the notch is x in (3, 7), y > 3.
U_SHAPE = [(0, 0), (10, 0), (10, 10), (7, 10), (7, 3), (3, 3), (3, 10), (0, 10)]
# L-shaped obstacle: the inner corner is at (2, 2).
L_SHAPE = [(0, 0), (8, 0), (8, 2), (2, 2), (2, 8), (0, 8)]


def corners_of(*poses: tuple[float, float, float]) -> np.ndarray:
    return footprint_corners(np.array(poses, dtype=float), L, W)


def hits(polys: list, *poses: tuple[float, float, float]) -> np.ndarray:
    return ObstacleSet(polys, BOUNDS).rects_hit_obstacles(corners_of(*poses))


def test_footprint_corners_are_ccw_and_sized() -> None:
    c = footprint_corners(np.array([[1.0, 2.0, 0.0], [0.0, 0.0, 0.7]]), L, W)
    assert c.shape == (2, 4, 2)
    np.testing.assert_allclose(c[0], [[-1.25, 1.1], [3.25, 1.1], [3.25, 2.9], [-1.25, 2.9]])
    for rect in c:
        e = np.roll(rect, -1, axis=0) - rect
        np.testing.assert_allclose(np.linalg.norm(e, axis=1), [L, W, L, W])
        area = 0.5 * np.sum(
            rect[:, 0] * np.roll(rect[:, 1], -1) - np.roll(rect[:, 0], -1) * rect[:, 1]
        )
        assert area == pytest.approx(L * W)  # positive: counter-clockwise
    heading = c[1, 1] - c[1, 0]
    assert math.atan2(heading[1], heading[0]) == pytest.approx(0.7)


def test_footprint_per_car_dimensions() -> None:
    c = footprint_corners(np.zeros((2, 3)), np.array([2.0, 4.0]), np.array([1.0, 2.0]))
    np.testing.assert_allclose(c[:, 2], [[1.0, 0.5], [2.0, 1.0]])


def test_u_shape_notch_without_touching_is_free() -> None:
    # Car upright in the notch: x in [4.1, 5.9], y in [4.75, 9.25]; AABBs overlap.
    assert not hits([U_SHAPE], (5.0, 7.0, math.pi / 2))[0]


def test_u_shape_arm_overlap_collides() -> None:
    assert hits([U_SHAPE], (6.5, 7.0, math.pi / 2))[0]  # right side at x = 7.4 > 7


def test_u_shape_notch_floor_touching_and_1mm() -> None:
    assert hits([U_SHAPE], (5.0, 3.0 + L / 2, math.pi / 2))[0]  # rear edge on the floor
    assert not hits([U_SHAPE], (5.0, 3.001 + L / 2, math.pi / 2))[0]


def test_l_shape_inner_corner() -> None:
    # Car in the L's concave region, 1 mm from both inner faces: free.
    assert not hits([L_SHAPE], (2.001 + L / 2, 2.001 + W / 2, 0.0))[0]
    # Rotated 45 degrees, centred on the diagonal inside the concave region: the corner
    # pokes into the L.
    assert hits([L_SHAPE], (3.5, 3.5, math.pi / 4))[0]
    assert not hits([L_SHAPE], (5.0, 5.0, math.pi / 4))[0]


def test_grazing_a_corner_exactly_and_1mm_away() -> None:
    square = [(0, 0), (2, 0), (2, 2), (0, 2)]
    # Car's rear-right corner exactly on the square's corner (2, 2).
    assert hits([square], (2.0 + L / 2, 2.0 + W / 2, 0.0))[0]
    assert not hits([square], (2.001 + L / 2, 2.0 + W / 2, 0.0))[0]
    assert not hits([square], (2.001 + L / 2, 2.001 + W / 2, 0.0))[0]


def test_obstacle_vertex_touching_car_side() -> None:
    diamond = [(0, -2), (1, -1), (0, 0), (-1, -1)]  # top vertex at the origin
    assert hits([diamond], (0.0, W / 2, 0.0))[0]
    assert not hits([diamond], (0.0, W / 2 + 0.001, 0.0))[0]
    assert hits([diamond], (0.0, W / 2 - 0.001, 0.0))[0]


def test_rotated_car_corner_near_edge() -> None:
    square = [(0, 0), (10, 0), (10, 10), (0, 10)]
    c = corners_of((0.0, 0.0, 0.3))
    for gap, expected in ((0.001, False), (-0.001, True)):
        shifted = c + np.array([5.0, 10.0 + gap - c[..., 1].min()])
        assert ObstacleSet([square], BOUNDS).rects_hit_obstacles(shifted)[0] == expected


def test_containment_both_ways() -> None:
    big = [(-50, -50), (50, -50), (50, 50), (-50, 50)]
    tiny = [(0.1, 0.1), (0.3, 0.1), (0.2, 0.3)]
    assert hits([big], (0.0, 0.0, 0.4))[0]
    assert hits([tiny], (0.0, 0.0, 0.1))[0]
    # A car inside the U's hollow would not be "inside": containment is by crossing number.
    assert hits([U_SHAPE], (1.5, 5.0, math.pi / 2))[0]


def test_obstacle_index_first_hit_and_minus_one() -> None:
    square = [(4, 4), (6, 4), (6, 6), (4, 6)]
    far = [(40, 40), (42, 40), (42, 42), (40, 42)]
    polys = [[(20, 20), (30, 20), (30, 30)], U_SHAPE, square, far]
    obs = ObstacleSet(polys, BOUNDS)
    c = corners_of((5.0, 5.0, 0.0), (41.0, 41.0, 0.0), (-50.0, 0.0, 0.0), (25, 22, 0.0))
    np.testing.assert_array_equal(obs.obstacle_index(c), [1, 3, -1, 0])
    idx, oob = obs.check(c)
    np.testing.assert_array_equal(idx, [1, 3, -1, 0])
    assert not oob.any()


def test_bounds() -> None:
    obs = ObstacleSet([], (0.0, 0.0, 100.0, 50.0))
    c = corners_of(
        (50.0, 25.0, 0.0),
        (L / 2, 25.0, 0.0),  # rear edge on x = 0: contact counts
        (L / 2 + 0.001, 25.0, 0.0),
        (99.0, 25.0, 0.0),
        (50.0, 49.5, 0.2),
        (-20.0, -20.0, 0.0),
    )
    np.testing.assert_array_equal(obs.rects_out_of_bounds(c), [0, 1, 0, 1, 1, 1])
    assert not obs.rects_hit_obstacles(c).any()


def test_static_segments_and_aabbs() -> None:
    obs = ObstacleSet([U_SHAPE, np.array([(0, 0), (1, 0), (0, 1), (0, 0)])], BOUNDS)
    assert obs.segments.shape == (8 + 3 + 4, 2, 2)
    np.testing.assert_array_equal(obs.segment_polygon, [0] * 8 + [1] * 3 + [-1] * 4)
    np.testing.assert_allclose(obs.aabbs[0], [0, 0, 10, 10])
    # Bounds run clockwise (free side on the right), polygons counter-clockwise.
    np.testing.assert_allclose(
        obs.segments[-4:, 0], [(-100, -100), (-100, 100), (100, 100), (100, -100)]
    )
    cw = ObstacleSet([[(0, 0), (0, 1), (1, 0)]], BOUNDS)
    np.testing.assert_allclose(cw.polygons[0], [(1, 0), (0, 1), (0, 0)])


def test_points_in_obstacles_and_polygon() -> None:
    obs = ObstacleSet([U_SHAPE], BOUNDS)
    pts = np.array([[5.0, 7.0], [1.0, 5.0], [5.0, 1.0], [-1.0, 5.0]])
    np.testing.assert_array_equal(obs.points_in_obstacles(pts), [False, True, True, False])
    np.testing.assert_array_equal(points_in_polygon(pts, U_SHAPE), [False, True, True, False])


def test_segments_intersect_cases() -> None:
    p0, p1 = np.array([0.0, 0.0]), np.array([2.0, 0.0])
    assert segments_intersect(p0, p1, [1, -1], [1, 1])
    assert segments_intersect(p0, p1, [2, 0], [3, 1])  # touching endpoint
    assert segments_intersect(p0, p1, [1, 0], [3, 0])  # collinear overlap
    assert not segments_intersect(p0, p1, [2.001, 0], [3, 0])  # collinear disjoint
    assert not segments_intersect(p0, p1, [0, 0.001], [2, 0.001])  # parallel


# ---- car-car SAT ---------------------------------------------------------------------------


def test_sat_touching_separated_and_rotated() -> None:
    touching = corners_of((0.0, 0.0, 0.0), (L, 0.0, 0.0))
    gap = corners_of((0.0, 0.0, 0.0), (L + 0.001, 0.0, 0.0))
    cross = corners_of((0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2))
    assert rect_pairs_overlap(touching)[0, 1]
    assert not rect_pairs_overlap(gap)[0, 1]
    assert rect_pairs_overlap(cross)[0, 1]
    # B rotated 45 degrees; its lowest corner 1 mm above / below A's top side.
    b = corners_of((0.0, 0.0, math.pi / 4))[0]
    low = b[np.argmin(b[:, 1])]
    a = corners_of((0.0, 0.0, 0.0))[0]
    for dy, expected in ((0.001, False), (-0.001, True)):
        moved = b - low + np.array([0.0, W / 2 + dy])
        assert rect_pairs_overlap(np.stack((a, moved)))[0, 1] == expected
    # Corner-to-corner diagonal near-miss that an AABB test would call overlapping.
    near = corners_of((0.0, 0.0, math.pi / 4), (3.0, 3.0, math.pi / 4 + math.pi / 2))
    assert not rect_pairs_overlap(near)[0, 1]


def test_sat_matrix_properties_and_batch() -> None:
    rng = np.random.default_rng(0)
    poses = np.column_stack((rng.uniform(0, 12, 8), rng.uniform(0, 12, 8), rng.uniform(-3, 3, 8)))
    c = corners_of(*map(tuple, poses))
    m = rect_pairs_overlap(c)
    assert m.shape == (8, 8)
    assert not m.diagonal().any()
    np.testing.assert_array_equal(m, m.T)
    batch = rect_pairs_overlap(np.stack((c, c[::-1])))
    np.testing.assert_array_equal(batch[0], m)
    np.testing.assert_array_equal(batch[1], m[::-1, ::-1])


# ---- shapely oracle ------------------------------------------------------------------------


def random_star_polygon(rng: np.random.Generator, n: int, centre: np.ndarray) -> np.ndarray:
    """Simple, usually non-convex polygon: radii vary around sorted angles."""
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    rad = rng.uniform(0.5, 6.0, n)
    return centre + np.column_stack((rad * np.cos(ang), rad * np.sin(ang)))


def test_obstacles_match_shapely_on_random_cases() -> None:
    rng = np.random.default_rng(12345)
    n_disagree = 0
    for _ in range(40):
        polys = []
        for _ in range(rng.integers(1, 8)):
            p = random_star_polygon(rng, int(rng.integers(3, 12)), rng.uniform(0, 30, 2))
            if shapely.Polygon(p).is_valid:
                polys.append(p)
        if not polys:
            continue
        obs = ObstacleSet(polys, (-20, -20, 50, 50))
        poses = np.column_stack(
            (rng.uniform(-5, 35, 30), rng.uniform(-5, 35, 30), rng.uniform(-4, 4, 30))
        )
        dims = rng.uniform(0.3, 6.0, (2, 30))
        c = footprint_corners(poses, dims[0], dims[1])
        got = obs.obstacle_index(c)
        shp = [shapely.Polygon(p) for p in polys]
        for k in range(30):
            rect = shapely.Polygon(c[k])
            expected = next((i for i, s in enumerate(shp) if s.intersects(rect)), -1)
            n_disagree += got[k] != expected
    assert n_disagree == 0


def test_sat_matches_shapely_on_random_cases() -> None:
    rng = np.random.default_rng(7)
    for _ in range(30):
        poses = np.column_stack(
            (rng.uniform(0, 10, 6), rng.uniform(0, 10, 6), rng.uniform(-4, 4, 6))
        )
        c = footprint_corners(poses, rng.uniform(0.5, 5, 6), rng.uniform(0.5, 3, 6))
        m = rect_pairs_overlap(c)
        shp = [shapely.Polygon(r) for r in c]
        for i in range(6):
            for j in range(6):
                if i != j:
                    assert m[i, j] == shp[i].intersects(shp[j])


# ---- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("polys", "match"),
    [
        ([[(0, 0), (1, 0)]], r"polygons\[0\] needs at least 3 vertices"),
        ([[(0, 0), (1, 0), (2, 0)]], r"polygons\[0\]: polygon has zero area"),
        ([[(0, 0), (1, 0), (1, np.nan)]], r"polygons\[0\] has NaN"),
        ([[(0, 0), (1, 0), (1, 1)], [[0, 1, 2]]], r"polygons\[1\] must have shape"),
        (np.zeros((4, 2)), "sequence of"),
    ],
)
def test_bad_polygons(polys: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ObstacleSet(polys, BOUNDS)  # type: ignore[arg-type]


@pytest.mark.parametrize("bounds", [(0, 0, 1), (0, 0, -1, 1), (0, 0, np.inf, 1), "abcd"])
def test_bad_bounds(bounds: object) -> None:
    with pytest.raises(ValueError, match="bounds"):
        ObstacleSet([], bounds)  # type: ignore[arg-type]


def test_bad_corners_and_poses() -> None:
    obs = ObstacleSet([U_SHAPE], BOUNDS)
    with pytest.raises(ValueError, match=r"corners must have shape \(N, 4, 2\)"):
        obs.rects_hit_obstacles(np.zeros((2, 3, 2)))
    bad = corners_of((0.0, 0.0, 0.0))
    bad[0, 1, 0] = np.nan
    for fn in (
        obs.rects_hit_obstacles,
        obs.rects_out_of_bounds,
        obs.obstacle_index,
        rect_pairs_overlap,
    ):
        with pytest.raises(ValueError, match="NaN"):
            fn(bad)
    with pytest.raises(ValueError, match=r"poses must have shape \(N, 3\)"):
        footprint_corners(np.zeros((2, 2)), L, W)
    with pytest.raises(ValueError, match="poses contain NaN"):
        footprint_corners(np.array([[0.0, np.nan, 0.0]]), L, W)
    with pytest.raises(ValueError, match="length must be finite and > 0"):
        footprint_corners(np.zeros((1, 3)), -1.0, W)
    with pytest.raises(ValueError, match=r"width must be a scalar or have shape \(2,\)"):
        footprint_corners(np.zeros((2, 3)), L, np.ones(3))
    with pytest.raises(ValueError, match="corners must have shape"):
        rect_pairs_overlap(np.zeros((3, 4)))


def test_empty_inputs() -> None:
    obs = ObstacleSet([], BOUNDS)
    assert obs.rects_hit_obstacles(np.zeros((0, 4, 2))).shape == (0,)
    assert rect_pairs_overlap(np.zeros((0, 4, 2))).shape == (0, 0)
    assert not obs.rects_hit_obstacles(corners_of((0.0, 0.0, 0.0))).any()


def test_grid_aligned_contacts_match_shapely() -> None:
    """Integer-grid polygons and half-metre-grid cars: many exact touches and collinear edges
    (computed exactly in float64 by both implementations)."""
    rng = np.random.default_rng(2024)
    shapes = [
        U_SHAPE,
        L_SHAPE,
        [(0, 0), (4, 0), (4, 4), (0, 4)],
        [(0, 0), (6, 0), (6, 1), (1, 1), (1, 5), (0, 5)],
        [(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)],
    ]
    n_cases = 0
    for _ in range(60):
        polys = [np.asarray(shapes[j], float) + rng.integers(-6, 6, 2) for j in rng.choice(5, 3)]
        obs = ObstacleSet(polys, BOUNDS)
        n = 40
        poses = np.column_stack(
            (
                rng.integers(-20, 21, n) * 0.5,
                rng.integers(-20, 21, n) * 0.5,
                rng.integers(0, 4, n) * (math.pi / 2),
            )
        )
        c = np.round(footprint_corners(poses, rng.integers(1, 9, n) * 0.5, 1.0), 12)
        got = obs.obstacle_index(c)
        shp = [shapely.Polygon(p) for p in polys]
        for k in range(n):
            rect = shapely.Polygon(c[k])
            expected = next((i for i, s in enumerate(shp) if s.intersects(rect)), -1)
            assert got[k] == expected, (polys, c[k])
            n_cases += rect.touches(shapely.union_all(shp))
    assert n_cases > 50  # the sample really contains many exact contacts


def test_clockwise_corners_rejected() -> None:
    obs = ObstacleSet([U_SHAPE], BOUNDS)
    c = corners_of((5.0, 5.0, 0.0))[:, ::-1]
    with pytest.raises(ValueError, match="counter-clockwise"):
        obs.rects_hit_obstacles(c)


def test_sat_grid_aligned_contacts_match_shapely() -> None:
    rng = np.random.default_rng(5)
    touching = 0
    for _ in range(40):
        n = 8
        poses = np.column_stack(
            (
                rng.integers(0, 12, n) * 0.5,
                rng.integers(0, 12, n) * 0.5,
                rng.integers(0, 4, n) * (math.pi / 2),
            )
        )
        c = np.round(footprint_corners(poses, rng.integers(1, 7, n) * 0.5, 1.0), 12)
        m = rect_pairs_overlap(c)
        shp = [shapely.Polygon(r) for r in c]
        for i in range(n):
            for j in range(i + 1, n):
                assert m[i, j] == shp[i].intersects(shp[j])
                touching += shp[i].touches(shp[j])
    assert touching > 20


def test_repeated_and_collinear_vertices() -> None:
    """Zero-length edges and chains of collinear edges: contacts along them are still seen."""
    square = [(0, 0), (2, 0), (2, 0), (4, 0), (4, 4), (2, 4), (0, 4), (0, 2)]
    obs = ObstacleSet([square], BOUNDS)
    cases = {
        (1.0 + L / 2, -W / 2, 0.0): True,  # top edge lies along the split bottom edge
        (1.0 + L / 2, -W / 2 - 0.001, 0.0): False,
        (-W / 2, 2.0, math.pi / 2): True,  # right side on x = 0 across the vertex (0, 2)
        (-W / 2 - 0.001, 2.0, math.pi / 2): False,
        (2.0, 2.0, 0.3): True,  # inside
    }
    got = obs.rects_hit_obstacles(corners_of(*cases))
    np.testing.assert_array_equal(got, list(cases.values()))
    shp = shapely.Polygon(square)
    for pose, hit in zip(cases, got, strict=True):
        assert shp.intersects(shapely.Polygon(corners_of(pose)[0])) == hit


def test_convex_pieces_partition_random_polygons() -> None:
    rng = np.random.default_rng(21)
    n_done = 0
    for _ in range(300):
        p = random_star_polygon(rng, int(rng.integers(3, 14)), np.zeros(2))
        if not shapely.Polygon(p).is_valid:
            continue
        obs = ObstacleSet([p], BOUNDS)
        poly = obs.polygons[0]
        pieces = convex_pieces(poly)
        assert all(is_convex(q) for q in pieces)
        areas = sum(shapely.Polygon(q).area for q in pieces)
        assert areas == pytest.approx(shapely.Polygon(poly).area, rel=1e-9)
        union = shapely.union_all([shapely.Polygon(q) for q in pieces])
        assert union.symmetric_difference(shapely.Polygon(poly)).area < 1e-9
        n_done += 1
    assert n_done > 100
    assert len(convex_pieces(ObstacleSet([U_SHAPE], BOUNDS).polygons[0])) == 3


def test_compiled_partition_equals_the_python_oracle() -> None:
    """The compiled ear clipping + Hertel-Mehlhorn merging gives exactly the pieces of the
    previous plain-Python implementation (same vertices, same order), also on rounded
    coordinates (collinear and repeated-coordinate cases)."""
    rng = np.random.default_rng(5)
    n_done = 0
    for k in range(600):
        p = random_star_polygon(rng, int(rng.integers(3, 25)), np.zeros(2))
        if k % 3 == 0:
            p = np.round(p, 1)
        if not shapely.Polygon(p).is_valid:
            continue
        obs = ObstacleSet([p], BOUNDS)
        want = python_convex_pieces(obs.polygons[0])
        assert len(obs.pieces) == len(want)
        for got, ref in zip(obs.pieces, want, strict=True):
            np.testing.assert_array_equal(got, ref)
        n_done += 1
    assert n_done > 300


def test_self_intersecting_polygon_rejected() -> None:
    spiky = [(0, 0), (4, 0), (4, 4), (2, -2), (0, 4)]
    with pytest.raises(ValueError, match=r"polygons\[1\]: polygon is not simple"):
        ObstacleSet([U_SHAPE, spiky], BOUNDS)
    touching = [(0, 0), (4, 0), (2, 2), (4, 4), (0, 4), (2, 2)]  # pinched at (2, 2)
    with pytest.raises(ValueError, match=r"polygons\[0\]: polygon is not simple"):
        ObstacleSet([touching], BOUNDS)
