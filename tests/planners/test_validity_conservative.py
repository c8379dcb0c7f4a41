"""The distance-field checker is conservative against exact shapely geometry, and not useless."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from helpers.planning_worlds import BOUNDS, OBSTACLES, exact_clearance, slalom_problem

from planners.validity import DistanceFieldChecker, build_distance_field, disc_cover


@pytest.fixture(scope="module")
def checker() -> DistanceFieldChecker:
    return DistanceFieldChecker(slalom_problem(), margin=0.3, resolution=0.1)


def test_disc_cover_covers_the_rectangle() -> None:
    offsets, radius = disc_cover(4.5, 1.8, 5)
    assert radius == pytest.approx(math.hypot(0.45, 0.9))
    rng = np.random.default_rng(0)
    pts = rng.uniform([-2.25, -0.9], [2.25, 0.9], (5000, 2))
    d = np.hypot(pts[:, None, 0] - offsets[None], pts[:, None, 1]).min(axis=1)
    assert np.all(d <= radius + 1e-12)


def test_clearance_is_a_lower_bound_of_the_exact_distance(checker: DistanceFieldChecker) -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform([-1, -1], [61, 41], (4000, 2))
    box = shapely.box(*BOUNDS)
    world = shapely.union_all([shapely.Polygon(p) for p in OBSTACLES])
    exact = np.minimum(
        shapely.distance(shapely.points(pts), world),
        shapely.distance(shapely.points(pts), box.exterior),
    )
    inside = shapely.contains_xy(box, pts[:, 0], pts[:, 1]) & ~shapely.intersects_xy(
        world, pts[:, 0], pts[:, 1]
    )
    clr = checker.clearance(pts)
    assert np.all(clr[inside] <= exact[inside] + 1e-9)
    assert np.all(clr[~inside] <= 0.0)
    # and tight to within two raster errors (below the cap of the tiled field)
    capped = np.minimum(exact[inside], checker.cap)
    assert np.max(capped - clr[inside]) <= 2 * checker.raster_error + 1e-9


def test_tiled_field_equals_the_whole_field_below_its_cap(checker: DistanceFieldChecker) -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform([-0.05, -0.05], [60.05, 40.05], (20000, 2))
    tiled, inside_t = checker.tiles.lookup(pts)
    whole, inside_w = checker.field.lookup(pts)
    np.testing.assert_array_equal(inside_t, inside_w)
    np.testing.assert_array_equal(tiled[inside_t], np.minimum(whole, checker.cap)[inside_t])


def test_accepted_poses_clear_every_obstacle_by_the_margin(checker: DistanceFieldChecker) -> None:
    rng = np.random.default_rng(2)
    poses = np.column_stack(
        [rng.uniform(0, 60, 20000), rng.uniform(0, 40, 20000), rng.uniform(-np.pi, np.pi, 20000)]
    )
    ok = checker.is_valid(poses)
    exact = exact_clearance(poses, checker.params, BOUNDS, OBSTACLES)
    assert ok.sum() > 5000
    assert np.all(exact[ok] >= checker.margin - 1e-9)
    # not uselessly conservative: nearly all poses with 0.6 m more clearance are accepted
    roomy = exact >= checker.margin + 0.6
    assert ok[roomy].mean() > 0.97


def test_thin_obstacles_are_not_lost_in_the_raster() -> None:
    field = build_distance_field(BOUNDS, OBSTACLES, resolution=0.5)
    ch = DistanceFieldChecker(slalom_problem(), margin=0.0, resolution=0.5)
    assert ch.field.values.shape == field.values.shape
    assert ch.clearance(np.array([[28.07, 7.0]]))[0] <= 0.0  # on the 0.15 m post


def test_reachability_and_bad_arguments(checker: DistanceFieldChecker) -> None:
    assert checker.goal_reachable((5.0, 5.0), (55.0, 30.0), 3.0)
    with pytest.raises(ValueError, match="margin"):
        DistanceFieldChecker(slalom_problem(), margin=-1.0)
    with pytest.raises(ValueError, match="resolution"):
        DistanceFieldChecker(slalom_problem(), resolution=0.0)
    with pytest.raises(ValueError, match="n_discs"):
        DistanceFieldChecker(slalom_problem(), n_discs=0)
    with pytest.raises(TypeError, match="PlanningSpace, a Scenario or a PlanningProblem"):
        DistanceFieldChecker("map")  # type: ignore[arg-type]


def test_tile_stack_of_large_worlds_equals_the_dense_form(monkeypatch: pytest.MonkeyPatch) -> None:
    from planners import distance_field as df

    dense = df.TiledDistanceField(BOUNDS, slalom_problem().world_hint[1], 0.1, 4.0)
    monkeypatch.setattr(df, "DENSE_MAX_CELLS", 0)
    stacked = df.TiledDistanceField(BOUNDS, slalom_problem().world_hint[1], 0.1, 4.0)
    assert dense._dense is not None and stacked._dense is None
    pts = np.random.default_rng(4).uniform([-1, -1], [61, 41], (5000, 2))
    a, ina = dense.lookup(pts)
    b, inb = stacked.lookup(pts)
    np.testing.assert_array_equal(ina, inb)
    np.testing.assert_array_equal(a[ina], b[inb])
    assert stacked.tiles_built == dense.tiles_built
