"""Offscreen pygame renderer of a scenario: bounds, obstacles, goals, cars, trails, lidar.

``Renderer.draw`` returns an ``(height, width, 3)`` uint8 RGB frame and needs no display (it
draws on a plain ``pygame.Surface``; only ``pygame.font`` is initialised). ``Renderer.show``
opens a window lazily for ``render_mode="human"``. The static layer (background, 10 m grid,
obstacles, bounds, goals) is drawn once and blitted every frame; surfaces are 24-bit with the
bytes in R, G, B order, so the blit and the read-out of the frame are plain memory copies.

World coordinates are metres with y up; the bounds are fitted into the canvas keeping the
aspect ratio, centred, with ``padding`` pixels of margin.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dsbp_env.geometry.footprint import footprint_corners
from dsbp_env.render import colors
from dsbp_env.render.overlays import Overlay, PathOverlay, TreeOverlay, overlay_color
from dsbp_env.scenarios.scenario import Scenario

_RGB_MASKS = (
    (0x0000FF, 0x00FF00, 0xFF0000, 0) if np.little_endian else (0xFF0000, 0x00FF00, 0x0000FF, 0)
)


def _import_pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    if not pygame.font.get_init():
        pygame.font.init()
    return pygame


_FRONT_LEFT_FIRST = np.array([2, 3, 0, 1])


def car_corners(
    poses: NDArray[np.float64], length: NDArray[np.float64], width: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Footprint corners ``(N, 4, 2)``, counter-clockwise from the front-left one, of cars at
    ``poses`` (N, 3) (:func:`~dsbp_env.geometry.footprint_corners`, which starts rear-right)."""
    return footprint_corners(poses, length, width)[:, _FRONT_LEFT_FIRST]


class Renderer:
    """Draws frames of one scenario; create one per env and reuse it.

    Args:
        scenario: the scenario whose bounds, obstacles and goals form the static layer.
        width, height: canvas size [px].
        padding: margin around the bounds [px].
        grid: spacing of the faint grid lines [m]; ``None`` for no grid.
    """

    def __init__(
        self,
        scenario: Scenario,
        width: int = 600,
        height: int = 600,
        *,
        padding: int = 8,
        grid: float | None = 10.0,
    ) -> None:
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 32:
                raise ValueError(f"Renderer {name} must be an int >= 32 px, got {value!r}")
        if (
            isinstance(padding, bool)
            or not isinstance(padding, int)
            or not (0 <= padding < min(width, height) // 4)
        ):
            raise ValueError(f"Renderer padding must be an int in [0, min(size)/4), got {padding}")
        if grid is not None and not (math.isfinite(grid) and grid > 0):
            raise ValueError(f"Renderer grid must be None or > 0 m, got {grid}")
        self.scenario = scenario
        self.width, self.height, self.padding, self.grid = width, height, padding, grid
        x0, y0, x1, y1 = scenario.bounds
        self.scale = min((width - 2 * padding) / (x1 - x0), (height - 2 * padding) / (y1 - y0))
        self._ox = 0.5 * (width - self.scale * (x1 - x0)) - self.scale * x0
        self._oy = 0.5 * (height - self.scale * (y1 - y0)) + self.scale * y1
        n = scenario.n_vehicles
        self._lengths = np.array([v.params.length for v in scenario.vehicles], dtype=np.float64)
        self._widths = np.array([v.params.width for v in scenario.vehicles], dtype=np.float64)
        self._colors = [colors.vehicle_color(i) for i in range(n)]
        self._ray_colors = [colors.blend(c, colors.BACKGROUND, 0.6) for c in self._colors]
        self._pg: Any = None
        self._static: Any = None
        self._canvas: Any = None
        self._font: Any = None
        self._window: Any = None

    _PYGAME_FIELDS = ("_pg", "_static", "_canvas", "_font", "_small_font", "_window")

    def __getstate__(self) -> dict[str, Any]:
        """Picklable state: the pygame module, surfaces, fonts and window are dropped and
        rebuilt lazily by the next ``draw`` / ``show`` (a copy has no window open)."""
        state = self.__dict__.copy()
        for name in self._PYGAME_FIELDS:
            if name in state:
                state[name] = None
        return state

    # --- coordinates -------------------------------------------------------------------
    def world_to_pixel(self, points: ArrayLike) -> NDArray[np.int64]:
        """Pixel coordinates (column, row) of world points (..., 2) [m]."""
        p = np.asarray(points, dtype=np.float64)
        px = np.empty(p.shape, dtype=np.float64)
        px[..., 0] = self._ox + self.scale * p[..., 0]
        px[..., 1] = self._oy - self.scale * p[..., 1]
        return np.rint(px).astype(np.int64)

    # --- static layer ------------------------------------------------------------------
    def _setup(self) -> None:
        pg = self._pg = _import_pygame()
        self._font = pg.font.Font(None, max(14, self.height // 32))
        self._small_font = pg.font.Font(None, max(12, self.height // 45))
        surf = self._new_surface()
        surf.fill(colors.OUTSIDE)
        x0, y0, x1, y1 = self.scenario.bounds
        (c0, r0), (c1, r1) = self.world_to_pixel([[x0, y1], [x1, y0]]).tolist()
        rect = pg.Rect(c0, r0, c1 - c0 + 1, r1 - r0 + 1)
        surf.fill(colors.BACKGROUND, rect)
        surf.set_clip(rect)
        if self.grid is not None and self.scale * self.grid >= 4:
            g = self.grid
            for x in np.arange(math.ceil(x0 / g) * g, x1, g):
                c = int(self.world_to_pixel([x, 0.0])[0])
                pg.draw.line(surf, colors.GRID, (c, r0), (c, r1))
            for y in np.arange(math.ceil(y0 / g) * g, y1, g):
                r = int(self.world_to_pixel([0.0, y])[1])
                pg.draw.line(surf, colors.GRID, (c0, r), (c1, r))
        for k, spec in enumerate(self.scenario.vehicles):
            centre = self.world_to_pixel(spec.goal).tolist()
            radius = max(2, round(spec.goal_radius * self.scale))
            pg.draw.circle(
                surf, colors.blend(self._colors[k], colors.BACKGROUND, 0.75), centre, radius
            )
            pg.draw.circle(surf, self._colors[k], centre, radius, width=2)
            label = self._small_font.render(str(k), True, self._colors[k])
            surf.blit(label, label.get_rect(center=centre))
        for poly in self.scenario.obstacles:
            pts = self.world_to_pixel(poly).tolist()
            pg.draw.polygon(surf, colors.OBSTACLE, pts)
            pg.draw.polygon(surf, colors.OBSTACLE_EDGE, pts, width=1)
        surf.set_clip(None)
        pg.draw.rect(surf, colors.BOUNDS, rect, width=2)
        self._static = surf
        self._canvas = self._new_surface()

    def _new_surface(self) -> Any:
        # 24-bit surfaces whose bytes are R, G, B in memory: blits between them are copies and
        # the frame is read out with one memcpy (no per-pixel conversion).
        return self._pg.Surface((self.width, self.height), 0, 24, _RGB_MASKS)

    # --- frames ------------------------------------------------------------------------
    def draw(
        self,
        poses: ArrayLike,
        alive: ArrayLike | None = None,
        trails: Sequence[ArrayLike | None] | None = None,
        lidar_endpoints: ArrayLike | None = None,
        overlays: Sequence[Overlay] = (),
        caption: str = "",
        reached: ArrayLike | None = None,
    ) -> NDArray[np.uint8]:
        """Draw one frame and return it as ``(height, width, 3)`` uint8 RGB.

        Args:
            poses: ``(N, 3)`` car poses (x [m], y [m], heading [rad]), N = scenario cars.
            alive: ``(N,)`` bool; cars not alive are drawn grey with a red cross.
            trails: per car an ``(M, 2)`` polyline [m] (or None), drawn in the car's colour.
            lidar_endpoints: ``(N, B, 2)`` beam end points [m], drawn from each live car.
            overlays: ``PathOverlay`` / ``TreeOverlay`` drawings, under the cars.
            (Drawing order: overlays, lidar rays, trails, cars, caption.)
            caption: text in the top-left corner.
            reached: ``(N,)`` bool; cars that reached their goal left the world and are not
                drawn (their trails are).
        """
        n = self.scenario.n_vehicles
        poses_arr = np.asarray(poses, dtype=np.float64)
        if poses_arr.shape != (n, 3):
            raise ValueError(
                f"poses must have shape ({n}, 3) for this scenario, got {poses_arr.shape}"
            )
        if not np.all(np.isfinite(poses_arr)):
            raise ValueError("poses contain non-finite values")
        alive_arr = self._flags(alive, True, "alive")
        reached_arr = self._flags(reached, False, "reached")
        if self._static is None:
            self._setup()
        surf = self._canvas
        surf.blit(self._static, (0, 0))
        for ov in overlays:
            self._draw_overlay(surf, ov)
        if lidar_endpoints is not None:
            ends = np.asarray(lidar_endpoints, dtype=np.float64)
            if ends.ndim != 3 or ends.shape[0] != n or ends.shape[2] != 2:
                raise ValueError(f"lidar_endpoints must have shape ({n}, B, 2), got {ends.shape}")
            self._draw_rays(surf, poses_arr, ends, alive_arr & ~reached_arr)
        if trails is not None:
            self._draw_trails(surf, trails)
        self._draw_cars(surf, poses_arr, alive_arr, reached_arr)
        if caption:
            self._draw_caption(surf, str(caption))
        return self._read_pixels(surf)

    def _draw_trails(self, surf: Any, trails: Sequence[ArrayLike | None]) -> None:
        n = self.scenario.n_vehicles
        if len(trails) != n:
            raise ValueError(f"trails must hold one polyline per car ({n}), got {len(trails)}")
        for k, trail in enumerate(trails):
            if trail is None:
                continue
            pts = self.world_to_pixel(np.asarray(trail, dtype=np.float64).reshape(-1, 2))
            if len(pts) >= 2:
                self._pg.draw.lines(surf, self._colors[k], False, pts.tolist(), 2)

    def _draw_cars(
        self,
        surf: Any,
        poses: NDArray[np.float64],
        alive: NDArray[np.bool_],
        reached: NDArray[np.bool_],
    ) -> None:
        """Live cars in their colour with a heading marker; wrecks grey with a red cross; cars
        that reached their goal are not drawn."""
        pg = self._pg
        corners = self.world_to_pixel(car_corners(poses, self._lengths, self._widths))
        marker = self.world_to_pixel(self._heading_markers(poses))
        for k in range(self.scenario.n_vehicles):
            if reached[k]:
                continue
            quad = corners[k].tolist()
            if alive[k]:
                pg.draw.polygon(surf, self._colors[k], quad)
                pg.draw.polygon(surf, colors.HEADING, marker[k].tolist())
                pg.draw.polygon(surf, colors.CAR_EDGE, quad, width=1)
            else:
                pg.draw.polygon(surf, colors.DEAD, quad)
                pg.draw.polygon(surf, colors.CAR_EDGE, quad, width=1)
                pg.draw.line(surf, colors.DEAD_MARK, quad[0], quad[2], 2)
                pg.draw.line(surf, colors.DEAD_MARK, quad[1], quad[3], 2)

    def _draw_caption(self, surf: Any, caption: str) -> None:
        text = self._font.render(caption, True, colors.TEXT)
        box = text.get_rect(topleft=(self.padding + 4, self.padding + 4)).inflate(8, 4)
        self._pg.draw.rect(surf, colors.CAPTION_BOX, box)
        surf.blit(text, (box.x + 4, box.y + 2))

    def _read_pixels(self, surf: Any) -> NDArray[np.uint8]:
        rows = np.frombuffer(surf.get_buffer(), dtype=np.uint8).reshape(
            self.height, surf.get_pitch()
        )
        return rows[:, : 3 * self.width].reshape(self.height, self.width, 3).copy()

    def _flags(self, value: ArrayLike | None, default: bool, what: str) -> NDArray[np.bool_]:
        n = self.scenario.n_vehicles
        if value is None:
            return np.full(n, default, dtype=bool)
        arr = np.asarray(value)
        if arr.shape != (n,):
            raise ValueError(f"{what} must have shape ({n},), got {arr.shape}")
        return arr.astype(bool)

    def _heading_markers(self, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """A triangle per car from 0.2 L ahead of the centre to the front bumper (N, 3, 2)."""
        hl, hw = 0.5 * self._lengths, 0.5 * self._widths
        u = np.stack([hl, 0.4 * hl, 0.4 * hl], axis=1)
        v = np.stack([np.zeros_like(hw), 0.75 * hw, -0.75 * hw], axis=1)
        c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        return np.stack([poses[:, 0:1] + c * u - s * v, poses[:, 1:2] + s * u + c * v], axis=-1)

    def _draw_rays(
        self,
        surf: Any,
        poses: NDArray[np.float64],
        ends: NDArray[np.float64],
        visible: NDArray[np.bool_],
    ) -> None:
        # One polyline per car that goes origin -> end -> origin -> next end ...
        n, b = ends.shape[:2]
        path = np.empty((n, 2 * b, 2), dtype=np.float64)
        path[:, 0::2] = poses[:, None, :2]
        path[:, 1::2] = ends
        pix = self.world_to_pixel(path)
        for k in np.flatnonzero(visible):
            self._pg.draw.lines(surf, self._ray_colors[k], False, pix[k].tolist(), 1)

    def _draw_overlay(self, surf: Any, ov: Overlay) -> None:
        pg = self._pg
        if not isinstance(ov, PathOverlay | TreeOverlay):
            raise TypeError(f"overlays must be PathOverlay or TreeOverlay, got {type(ov).__name__}")
        color = overlay_color(ov)
        if isinstance(ov, PathOverlay):
            if len(ov.points) >= 2:
                pg.draw.lines(surf, color, False, self.world_to_pixel(ov.points).tolist(), ov.width)
        else:
            line = pg.draw.line
            for a, b in self.world_to_pixel(ov.segments).tolist():
                line(surf, color, a, b, ov.width)

    # --- human mode --------------------------------------------------------------------
    def show(self, frame: NDArray[np.uint8]) -> None:
        """Display ``frame`` in a window (opened on first call) and pump window events."""
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        if frame.shape != (self.height, self.width, 3):
            raise ValueError(
                f"frame must have shape ({self.height}, {self.width}, 3), got {frame.shape}"
            )
        pg = self._pg or _import_pygame()
        self._pg = pg
        if self._window is None:
            pg.display.init()
            pg.display.set_caption(f"dsbp: {self.scenario.name}")
            self._window = pg.display.set_mode((self.width, self.height))
        image = pg.image.frombuffer(frame.tobytes(), (self.width, self.height), "RGB")
        self._window.blit(image, (0, 0))
        pg.display.flip()
        for event in pg.event.get():
            if event.type == pg.QUIT:
                self.close()
                break

    def close(self) -> None:
        """Close the window (if any) and drop the cached surfaces."""
        if self._window is not None and self._pg is not None:
            self._pg.display.quit()
        self._window = None
        self._static = None
        self._canvas = None
