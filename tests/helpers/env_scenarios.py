"""Hand-built scenarios for the environment tests (imported by tests/dsbp_env/test_env_*.py)."""

from __future__ import annotations

from dsbp_env.scenarios.scenario import Scenario, VehicleSpec


def box(x0: float, y0: float, x1: float, y1: float) -> tuple[tuple[float, float], ...]:
    """Axis-aligned rectangle polygon, counter-clockwise."""
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def car(
    x: float,
    y: float,
    theta: float = 0.0,
    goal: tuple[float, float] = (190.0, 50.0),
    radius: float = 5.0,
    speed: float = 10.0,
) -> VehicleSpec:
    """A default-parameter car."""
    return VehicleSpec(start=(x, y, theta), goal=goal, goal_radius=radius, speed=speed)


def scenario(
    *vehicles: VehicleSpec,
    obstacles: tuple = (),
    bounds=(0.0, 0.0, 200.0, 100.0),
    name: str = "test",
) -> Scenario:
    """A Scenario from cars and obstacle polygons (not validated)."""
    return Scenario(
        name=name, bounds=tuple(bounds), obstacles=tuple(obstacles), vehicles=tuple(vehicles)
    )


def wall_scenario() -> Scenario:
    """One car at x=10 heading east at 10 m/s toward a wall whose face is at x=20."""
    return scenario(car(10.0, 50.0), obstacles=(box(20.0, 40.0, 25.0, 60.0),))


def head_on_scenario() -> Scenario:
    """Two cars on y=50 driving at each other at 10 m/s, bumpers 35.5 m apart."""
    return scenario(
        car(20.0, 50.0, 0.0, goal=(190.0, 50.0)),
        car(60.0, 50.0, 3.141592653589793, goal=(5.0, 80.0)),
    )


def wreck_scenario() -> Scenario:
    """car_0 (10 m/s) crashes into a block at x=40; car_1 follows at 5 m/s in the same lane."""
    return scenario(
        car(20.0, 50.0, goal=(190.0, 50.0)),
        car(5.0, 50.0, goal=(190.0, 50.0), speed=5.0),
        obstacles=(box(40.0, 48.0, 45.0, 52.0),),
    )


def many_cars_scenario(rows: int = 8, cols: int = 8) -> Scenario:
    """A grid of rows x cols cars (22 m x 14 m apart) with small blocks between them."""
    cars = [
        car(
            10.0 + 22.0 * c,
            8.0 + 14.0 * r,
            0.3 * ((r + c) % 3 - 1),
            goal=(10.0 + 22.0 * ((c + 3) % cols), 8.0 + 14.0 * ((r + 2) % rows)),
        )
        for r in range(rows)
        for c in range(cols)
    ]
    obstacles = tuple(
        box(20.0 + 22.0 * c, 13.0 + 14.0 * r, 23.0 + 22.0 * c, 16.0 + 14.0 * r)
        for r in range(rows - 1)
        for c in range(0, cols - 1, 2)
    )
    return scenario(
        *cars, obstacles=obstacles, bounds=(0.0, 0.0, 22.0 * cols + 10.0, 14.0 * rows + 4.0)
    )
