"""The offscreen renderer: frame format, what the pixels show, transforms and bad input."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from dsbp_env.render import colors
from dsbp_env.render.image import montage, scenario_picture, write_png
from dsbp_env.render.overlays import PathOverlay, TreeOverlay, overlay_color, vehicle_color
from dsbp_env.render.renderer import Renderer, car_corners
from dsbp_env.scenarios.io import builtin_scenario
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec

U_SHAPE = (
    (40.0, 30.0),
    (70.0, 30.0),
    (70.0, 70.0),
    (40.0, 70.0),
    (40.0, 65.0),
    (65.0, 65.0),
    (65.0, 35.0),
    (40.0, 35.0),
)
SCENE = Scenario(
    "scene",
    (0.0, 0.0, 100.0, 100.0),
    (U_SHAPE,),
    (
        VehicleSpec(start=(10.0, 80.0, 0.0), goal=(90.0, 90.0)),
        VehicleSpec(start=(10.0, 20.0, 0.5), goal=(90.0, 10.0)),
        VehicleSpec(start=(50.0, 90.0, -1.0), goal=(20.0, 50.0)),
    ),
)
POSES = np.array([[20.0, 80.0, 0.3], [20.0, 20.0, 1.2], [77.0, 84.0, -2.0]])


def pixel(r: Renderer, frame: np.ndarray, x: float, y: float) -> tuple[int, ...]:
    col, row = r.world_to_pixel([x, y])
    return tuple(int(c) for c in frame[row, col])


def test_frame_shape_dtype_and_no_display_needed() -> None:
    r = Renderer(SCENE, 600, 400)
    frame = r.draw(POSES)
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    assert frame.flags.writeable and frame.flags.c_contiguous
    r.close()


def test_obstacle_car_goal_and_background_pixels() -> None:
    r = Renderer(SCENE)
    frame = r.draw(POSES)
    assert pixel(r, frame, 67.5, 50.0) == colors.OBSTACLE  # the U's right wall
    assert pixel(r, frame, 50.0, 32.5) == colors.OBSTACLE  # its bottom arm
    assert pixel(r, frame, 52.5, 47.5) == colors.BACKGROUND  # inside the non-convex pocket
    for k in range(3):
        assert pixel(r, frame, POSES[k, 0], POSES[k, 1]) == vehicle_color(k)
    goal_fill = colors.blend(vehicle_color(1), colors.BACKGROUND, 0.75)
    assert pixel(r, frame, 90.0 + 3.0, 10.0) == goal_fill
    assert pixel(r, frame, 5.0, 47.0) == colors.BACKGROUND
    assert tuple(frame[0, 0]) == colors.OUTSIDE or tuple(frame[2, 2]) == colors.OUTSIDE


def test_heading_marker_sits_at_the_front() -> None:
    r = Renderer(SCENE)
    frame = r.draw(POSES)
    x, y, th = POSES[0]
    front = (x + 1.9 * np.cos(th), y + 1.9 * np.sin(th))
    back = (x - 1.9 * np.cos(th), y - 1.9 * np.sin(th))
    assert pixel(r, frame, *front) == colors.HEADING
    assert pixel(r, frame, *back) == vehicle_color(0)


def test_dead_cars_grey_and_reached_cars_gone() -> None:
    r = Renderer(SCENE)
    frame = r.draw(POSES, alive=[True, False, True], reached=[False, False, True])
    x, y, th = POSES[1]
    off = (x + 1.5 * np.cos(th), y + 1.5 * np.sin(th))  # between the cross's two strokes
    assert pixel(r, frame, *off) == colors.DEAD
    assert pixel(r, frame, x, y) == colors.DEAD_MARK  # the cross passes through the centre
    assert pixel(r, frame, POSES[2, 0], POSES[2, 1]) == colors.BACKGROUND
    assert pixel(r, frame, POSES[0, 0], POSES[0, 1]) == vehicle_color(0)


def test_trails_rays_overlays_and_caption() -> None:
    r = Renderer(SCENE)
    blank = r.draw(POSES)
    trails = [np.array([[10.0, 80.0], [20.0, 80.0]]), None, np.zeros((1, 2))]
    ends = np.repeat(POSES[:, None, :2], 4, axis=1)
    ends[0] = [[20.0, 95.0], [35.0, 80.0], [20.0, 60.0], [5.0, 80.0]]
    tree = TreeOverlay(np.array([[[5.0, 5.0], [5.0, 40.0]]]), color=(255, 0, 255))
    path = PathOverlay(np.array([[30.0, 5.0], [30.0, 25.0], [35.0, 25.0]]), vehicle=2, width=3)
    frame = r.draw(
        POSES, trails=trails, lidar_endpoints=ends, overlays=[tree, path], caption="t = 1.0 s"
    )
    assert pixel(r, frame, 14.0, 80.0) == vehicle_color(0)  # trail behind car 0
    ray = colors.blend(vehicle_color(0), colors.BACKGROUND, 0.6)
    assert pixel(r, frame, 20.0, 90.0) == ray  # beam going up from car 0
    assert pixel(r, frame, 30.0, 80.0) == ray  # beam going right
    assert pixel(r, frame, 5.0, 20.0) == (255, 0, 255)
    assert pixel(r, frame, 30.0, 15.0) == vehicle_color(2)
    assert (frame[:30, :150] != blank[:30, :150]).any()  # caption drawn top-left
    assert (frame != blank).sum() < 0.1 * frame.size  # the rest is unchanged


def test_frames_are_reproducible_and_static_layer_is_reused() -> None:
    r = Renderer(SCENE)
    a = r.draw(POSES, caption="x")
    static = r._static
    b = r.draw(POSES, caption="x")
    assert r._static is static
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, Renderer(SCENE).draw(POSES, caption="x"))


def test_aspect_ratio_is_kept() -> None:
    wide = Scenario(
        "wide",
        (0.0, 0.0, 200.0, 50.0),
        (),
        (VehicleSpec(start=(10.0, 25.0, 0.0), goal=(190.0, 25.0)),),
    )
    r = Renderer(wide, 600, 600)
    (c0, r0), (c1, r1) = r.world_to_pixel([[0.0, 50.0], [200.0, 0.0]])
    assert abs((c1 - c0) / (r1 - r0) - 4.0) < 0.05
    assert abs((r0 + r1) / 2 - 300) <= 1  # centred vertically
    frame = r.draw([[10.0, 25.0, 0.0]])
    assert tuple(frame[100, 300]) == colors.OUTSIDE


def test_car_corners_counter_clockwise() -> None:
    c = car_corners(np.array([[1.0, 2.0, np.pi / 2]]), np.array([4.0]), np.array([2.0]))
    np.testing.assert_allclose(c[0], [[0.0, 4.0], [0.0, 0.0], [2.0, 0.0], [2.0, 4.0]], atol=1e-12)
    x, y = c[0, :, 0], c[0, :, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


@pytest.mark.parametrize(
    ("kwargs", "exc", "fragment"),
    [
        ({"poses": np.zeros((2, 3))}, ValueError, "poses must have shape (3, 3)"),
        ({"poses": np.full((3, 3), np.nan)}, ValueError, "non-finite"),
        ({"poses": POSES, "alive": [True]}, ValueError, "alive must have shape (3,)"),
        ({"poses": POSES, "reached": np.zeros(4)}, ValueError, "reached"),
        ({"poses": POSES, "trails": [None]}, ValueError, "one polyline per car"),
        ({"poses": POSES, "lidar_endpoints": np.zeros((3, 4))}, ValueError, "lidar_endpoints"),
        ({"poses": POSES, "overlays": ["path"]}, TypeError, "PathOverlay or TreeOverlay"),
    ],
)
def test_draw_bad_input(kwargs: dict, exc: type[Exception], fragment: str) -> None:
    with pytest.raises(exc) as info:
        Renderer(SCENE).draw(**kwargs)
    assert fragment in str(info.value)


def test_constructor_and_overlay_bad_input() -> None:
    with pytest.raises(ValueError, match="width"):
        Renderer(SCENE, width=10)
    with pytest.raises(ValueError, match="height"):
        Renderer(SCENE, height=600.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="grid"):
        Renderer(SCENE, grid=-1.0)
    with pytest.raises(ValueError, match=r"PathOverlay.points must have shape \(n, 2\)"):
        PathOverlay(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"TreeOverlay.segments must have shape \(n, 2, 2\)"):
        TreeOverlay(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        PathOverlay(np.array([[0.0, np.inf], [1.0, 1.0]]))
    with pytest.raises(ValueError, match="color"):
        PathOverlay(np.zeros((2, 2)), color=(0, 0, 300))
    with pytest.raises(ValueError, match="width"):
        TreeOverlay(np.zeros((1, 2, 2)), width=0)
    with pytest.raises(ValueError, match="vehicle"):
        PathOverlay(np.zeros((2, 2)), vehicle=-1)
    with pytest.raises(ValueError, match="vehicle index"):
        vehicle_color(-1)
    assert PathOverlay([]).points.shape == (0, 2)
    assert overlay_color(PathOverlay([], vehicle=11)) == vehicle_color(1)
    assert overlay_color(TreeOverlay([])) == (0, 0, 0)


def test_palette_colours_are_distinct_from_scene_colours() -> None:
    palette = {vehicle_color(i) for i in range(10)}
    assert len(palette) == 10
    assert not palette & {colors.OBSTACLE, colors.BACKGROUND, colors.DEAD, colors.OUTSIDE}


def test_import_is_lazy() -> None:
    code = (
        "import sys, dsbp_env.render, dsbp_env.render.renderer, dsbp_env.render.video; "
        "print('pygame' in sys.modules, 'imageio' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_show_opens_a_window_with_the_dummy_driver(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(os.environ, "SDL_VIDEODRIVER", "dummy")
    r = Renderer(SCENE, 200, 160)
    frame = r.draw(POSES)
    r.show(frame)
    assert r._window is not None and r._window.get_size() == (200, 160)
    with pytest.raises(ValueError, match="frame must have shape"):
        r.show(frame[:10])
    r.close()
    assert r._window is None


def test_scenario_picture_montage_png(tmp_path) -> None:
    s = builtin_scenario("narrow_passage")
    pic = scenario_picture(s, 300, 300)
    assert pic.shape == (300, 300, 3)
    grid = montage([pic, pic, pic], columns=2, gap=4)
    assert grid.shape == (604, 604, 3) and tuple(grid[-1, -1]) == (255, 255, 255)
    path = write_png(grid, tmp_path / "grid.png")
    import imageio.v3 as iio

    np.testing.assert_array_equal(iio.imread(path), grid)
    with pytest.raises(ValueError, match=r"\.png"):
        write_png(grid, tmp_path / "grid.jpg")
    with pytest.raises(ValueError, match="uint8"):
        write_png(grid.astype(float), tmp_path / "f.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.png"]
