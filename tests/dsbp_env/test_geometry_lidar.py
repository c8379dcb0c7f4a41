"""Lidar distances against analytic cases and a shapely ray-casting oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from helpers.geometry_oracles import (
    _own_columns,
    _scan_dense,
    _scan_sparse,
    _segment_table,
    lidar_scan_numpy,
)

from dsbp_env.geometry import (
    ObstacleSet,
    beam_angles,
    footprint_corners,
    lidar_endpoints,
    lidar_scan,
)

WALL = [(10, -20), (11, -20), (11, 20), (10, 20)]  # a wall whose face is x = 10
BIG = (-100.0, -100.0, 100.0, 100.0)


def scan(origins, headings, n_beams=8, max_range=50.0, polys=(WALL,), bounds=BIG, **kw):
    obs = ObstacleSet(list(polys), bounds)
    return lidar_scan(
        np.asarray(origins, float), np.asarray(headings, float), n_beams, max_range, obs, **kw
    )


@pytest.mark.parametrize("x0", [-30.0, 0.0, 3.5, 9.0])
def test_wall_at_x10(x0: float) -> None:
    d = scan([[x0, 0.0]], [0.0])
    assert d[0, 0] == pytest.approx(10.0 - x0)
    # Beam 1 is at 45 degrees: it hits the face while |y| <= 20.
    assert d[0, 1] == pytest.approx(min((10.0 - x0) * math.sqrt(2), 50.0))


def test_heading_rotates_beams() -> None:
    d = scan([[0.0, 0.0]], [math.pi / 2])  # beam 6 (270 deg CCW from north) points east
    assert d[0, 6] == pytest.approx(10.0)
    assert d[0, 0] == pytest.approx(50.0)


def test_miss_everything_returns_max_range() -> None:
    d = scan([[0.0, 0.0]], [0.0], n_beams=16, max_range=5.0, polys=())
    np.testing.assert_array_equal(d, 5.0)
    assert d.shape == (1, 16)


def test_bounds_are_seen() -> None:
    d = scan([[2.0, 3.0]], [0.0], n_beams=4, polys=(), bounds=(0, 0, 20, 10))
    np.testing.assert_allclose(d[0], [18.0, 7.0, 2.0, 3.0])


def test_other_cars_seen_own_car_ignored() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [5.0, 0.0, math.pi / 2]])
    cars = footprint_corners(poses, 4.5, 1.8)
    d = scan(poses[:, :2], poses[:, 2], car_corners=cars, self_index=np.array([0, 1]))
    assert d[0, 0] == pytest.approx(5.0 - 0.9)  # car 1 is across the beam, 1.8 wide
    assert d[1, 2] == pytest.approx(5.0 - 2.25)  # car 1's beam 2 points west (car 0's front)
    assert d[1, 6] == pytest.approx(5.0)  # car 1's beam 6 points east: wall at x = 10
    # Edges are one-sided: from inside its own footprint a car never sees itself.
    d_self = scan(poses[:, :2], poses[:, 2], car_corners=cars, self_index=np.array([-1, -1]))
    np.testing.assert_array_equal(d_self, d)
    # An origin outside its own car still ignores it through self_index.
    d_out = scan([[-5.0, 0.0]], [0.0], car_corners=cars, self_index=np.array([0]))
    assert d_out[0, 0] == pytest.approx(5.0 + 5.0 - 0.9)
    # An external origin (self_index -1) sees both cars.
    d_ext = scan([[-10.0, 0.0]], [0.0], car_corners=cars, self_index=np.array([-1]))
    assert d_ext[0, 0] == pytest.approx(10.0 - 2.25)


def test_rays_parallel_to_edges_and_origin_on_segment_no_nan() -> None:
    box = [(5, 0), (6, 0), (6, 1), (5, 1)]  # bottom edge on the ray y = 0
    d = scan([[0.0, 0.0]], [0.0], n_beams=4, polys=(box,))
    assert np.isfinite(d).all()
    assert d[0, 0] == pytest.approx(5.0)  # reaches the box's corner (5, 0)
    # Origin exactly on an edge or inside an obstacle: no NaN (one-sided edges are seen from
    # outside only, so the wall is transparent from within).
    for x in (10.0, 10.5):
        d2 = scan([[x, 0.0]], [0.0], n_beams=4)
        assert np.isfinite(d2).all()
        assert (d2 >= 0).all()
    assert scan([[10.5, 0.0]], [0.0], n_beams=4)[0, 0] == pytest.approx(50.0)
    # Beams along the lines through the bounds' edges (origin on the boundary).
    d3 = scan([[0.0, 0.0]], [0.0], n_beams=8, polys=(), bounds=(0, 0, 10, 10))
    assert np.isfinite(d3).all()
    assert (d3 >= 0).all()


def test_fov_and_beam_angles() -> None:
    np.testing.assert_allclose(beam_angles(4), [0, math.pi / 2, math.pi, 3 * math.pi / 2])
    np.testing.assert_allclose(beam_angles(3, math.pi), [-math.pi / 2, 0, math.pi / 2])
    d = scan([[0.0, 0.0]], [0.0], n_beams=3, fov=math.pi / 2)
    np.testing.assert_allclose(d[0], [10 * math.sqrt(2), 10.0, 10 * math.sqrt(2)])


def test_endpoints_lie_on_hits() -> None:
    d = scan([[0.0, 0.0]], [0.0])
    ends = lidar_endpoints(np.zeros((1, 2)), np.zeros(1), d)
    np.testing.assert_allclose(ends[0, 0], [10.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(ends[0], axis=1), d[0])


def oracle(origin, heading, n_beams, max_range, polys, bounds, cars):
    x0, y0, x1, y1 = bounds
    lines = [shapely.Polygon(p).exterior for p in polys]
    lines += [shapely.Polygon(c).exterior for c in cars]
    lines.append(shapely.box(x0, y0, x1, y1).exterior)
    world = shapely.union_all(lines)
    out = []
    for a in heading + beam_angles(n_beams):
        end = origin + max_range * np.array([math.cos(a), math.sin(a)])
        hit = world.intersection(shapely.LineString([origin, end]))
        pts = shapely.get_coordinates(hit)
        out.append(
            min(max_range, float(np.min(np.linalg.norm(pts - origin, axis=1))))
            if len(pts)
            else max_range
        )
    return np.array(out)


def free_poses(rng: np.random.Generator, polys: list, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n car poses whose footprints avoid the polygons and each other."""
    taken = shapely.union_all([shapely.Polygon(p) for p in polys])
    poses = []
    while len(poses) < n:
        pose = np.array([rng.uniform(5, 55), rng.uniform(5, 55), rng.uniform(-3, 3)])
        rect = shapely.Polygon(footprint_corners(pose[None], 4.5, 1.8)[0])
        if not rect.intersects(taken):
            poses.append(pose)
            taken = taken.union(rect)
    p = np.array(poses)
    return p, footprint_corners(p, 4.5, 1.8)


def test_sparse_and_dense_paths_agree() -> None:
    rng = np.random.default_rng(11)
    polys = [
        c + np.column_stack((np.cos(t), np.sin(t))) * rng.uniform(1, 5, t.size)[:, None]
        for c, t in (
            (rng.uniform(5, 55, 2), np.sort(rng.uniform(0, 2 * np.pi, 7))) for _ in range(8)
        )
    ]
    polys = [p for p in polys if shapely.Polygon(p).is_valid]
    obs = ObstacleSet(polys, (0.0, 0.0, 60.0, 60.0))
    poses, cars = free_poses(rng, polys, 5)
    seg = _segment_table(obs, cars)
    own = _own_columns(np.arange(5), len(obs.lidar_table), len(seg))
    sparse = _scan_sparse(poses[:, :2], poses[:, 2], 64, 40.0, seg, own)
    dense = _scan_dense(poses[:, :2], poses[:, 2], beam_angles(64), 40.0, seg, own)
    np.testing.assert_allclose(sparse, dense, atol=1e-9)
    assert sparse.min() < 40.0


@pytest.mark.parametrize("fov", [2 * math.pi, 2.0])
def test_compiled_scan_matches_the_numpy_oracle(fov: float) -> None:
    """The public lidar_scan (compiled kernel) against the previous NumPy implementation on
    random scenes with other cars, own cars excluded (one a -1: it sees every car)."""
    rng = np.random.default_rng(12)
    for _ in range(20):
        polys = [
            c + np.column_stack((np.cos(t), np.sin(t))) * rng.uniform(1, 5, t.size)[:, None]
            for c, t in (
                (rng.uniform(5, 55, 2), np.sort(rng.uniform(0, 2 * np.pi, 7))) for _ in range(6)
            )
        ]
        polys = [p for p in polys if shapely.Polygon(p).is_valid]
        obs = ObstacleSet(polys, (0.0, 0.0, 60.0, 60.0))
        poses, cars = free_poses(rng, polys, 4)
        own = np.array([0, 1, 2, -1])
        got = lidar_scan(poses[:, :2], poses[:, 2], 32, 40.0, obs, cars, own, fov=fov)
        want = lidar_scan_numpy(poses[:, :2], poses[:, 2], 32, 40.0, obs, cars, own, fov=fov)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


def test_lidar_matches_shapely_on_random_scenes() -> None:
    rng = np.random.default_rng(3)
    bounds = (0.0, 0.0, 60.0, 60.0)
    for _ in range(8):
        polys = []
        for _ in range(6):
            c = rng.uniform(5, 55, 2)
            ang = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 9))))
            rad = rng.uniform(1, 6, ang.size)
            p = c + np.column_stack((rad * np.cos(ang), rad * np.sin(ang)))
            if shapely.Polygon(p).is_valid:
                polys.append(p)
        poses, cars = free_poses(rng, polys, 3)
        obs = ObstacleSet(polys, bounds)
        d = lidar_scan(poses[:, :2], poses[:, 2], 24, 30.0, obs, cars, np.arange(3))
        for i in range(3):
            others = [cars[j] for j in range(3) if j != i]
            expected = oracle(poses[i, :2], poses[i, 2], 24, 30.0, polys, bounds, others)
            np.testing.assert_allclose(d[i], expected, atol=1e-9)


def test_bad_lidar_input() -> None:
    obs = ObstacleSet([WALL], BIG)
    o, h = np.zeros((2, 2)), np.zeros(2)
    with pytest.raises(ValueError, match=r"origins must have shape \(N, 2\)"):
        lidar_scan(np.zeros((2, 3)), h, 8, 10.0, obs)
    with pytest.raises(ValueError, match=r"headings must have shape \(2,\)"):
        lidar_scan(o, np.zeros(3), 8, 10.0, obs)
    with pytest.raises(ValueError, match="NaN"):
        lidar_scan(o, np.array([0.0, np.nan]), 8, 10.0, obs)
    with pytest.raises(ValueError, match="n_beams"):
        lidar_scan(o, h, 0, 10.0, obs)
    with pytest.raises(ValueError, match="max_range"):
        lidar_scan(o, h, 8, -1.0, obs)
    with pytest.raises(ValueError, match="fov"):
        lidar_scan(o, h, 8, 10.0, obs, fov=7.0)
    with pytest.raises(TypeError, match="ObstacleSet"):
        lidar_scan(o, h, 8, 10.0, [WALL])  # type: ignore[arg-type]
    cars = footprint_corners(np.zeros((2, 3)), 4.5, 1.8)
    with pytest.raises(ValueError, match="self_index"):
        lidar_scan(o, h, 8, 10.0, obs, cars, np.array([0, 2]))
    with pytest.raises(ValueError, match="self_index"):
        lidar_scan(o, h, 8, 10.0, obs, cars, np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="car_corners"):
        lidar_scan(o, h, 8, 10.0, obs, np.zeros((2, 3, 2)))


def test_repeated_vertex_and_beam_through_vertex() -> None:
    square = [(10, -2), (10, -2), (12, -2), (12, 2), (10, 2), (10, 0)]  # (10, 0) splits a face
    d = scan([[0.0, 0.0]], [0.0], n_beams=8, polys=(square,))
    assert np.isfinite(d).all()
    assert d[0, 0] == pytest.approx(10.0)  # beam 0 hits the face exactly at the vertex (10, 0)
    d2 = scan([[0.0, -2.0]], [0.0], n_beams=8, polys=(square,))
    assert np.isfinite(d2).all()


def test_scan_is_invariant_under_rigid_motion() -> None:
    """Rotating and translating the scene (and the headings) leaves the scan unchanged; the
    bounds are far out of range so that only obstacles and cars are seen."""
    rng = np.random.default_rng(8)
    polys = [
        c + np.column_stack((np.cos(t), np.sin(t))) * rng.uniform(2, 6, t.size)[:, None]
        for c, t in ((rng.uniform(-30, 30, 2), np.sort(rng.uniform(0, 6.28, 6))) for _ in range(6))
    ]
    polys = [p for p in polys if shapely.Polygon(p).is_valid]
    rng2 = np.random.default_rng(9)
    poses, cars = free_poses(rng2, [p + 30.0 for p in polys], 3)
    poses[:, :2] -= 30.0
    cars = cars - 30.0
    world = (-1e4, -1e4, 1e4, 1e4)
    base = lidar_scan(
        poses[:, :2], poses[:, 2], 32, 40.0, ObstacleSet(polys, world), cars, np.arange(3)
    )
    phi, shift = 0.7, np.array([500.0, -300.0])
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])

    def move(p: np.ndarray) -> np.ndarray:
        return p @ rot.T + shift

    moved = lidar_scan(
        move(poses[:, :2]),
        poses[:, 2] + phi,
        32,
        40.0,
        ObstacleSet([move(p) for p in polys], world),
        move(cars),
        np.arange(3),
    )
    np.testing.assert_allclose(moved, base, atol=1e-9)
    assert (base < 40.0).sum() > 10  # the scene is actually seen


def test_beams_aimed_at_vertices_never_slip_through() -> None:
    """A beam aimed exactly at a vertex where two front faces meet hits it (no gap between
    the two faces' wedges)."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        v = rng.uniform(-30, 30, 2)
        if np.linalg.norm(v) < 5:
            continue
        u = v / np.linalg.norm(v)
        side = np.array([-u[1], u[0]]) * rng.uniform(0.5, 3)
        depth = u * rng.uniform(0.5, 3)
        diamond = [v, v + depth - side, v + 2 * depth, v + depth + side]  # tip v faces the origin
        obs = ObstacleSet([diamond], (-100, -100, 100, 100))
        heading = math.atan2(v[1], v[0])
        d = lidar_scan(np.zeros((1, 2)), np.array([heading]), 8, 80.0, obs)
        assert d[0, 0] == pytest.approx(np.linalg.norm(v), abs=1e-9)
