"""Crossing-heavy procedural maps on demand: 4-way crossings, merges and narrow passages.

    from dsbp_env.scenarios.curriculum import CurriculumScenarios, curriculum_scenario

    s = curriculum_scenario("crossing", n_vehicles=4, seed=0)   # one map
    factory = CurriculumScenarios(("crossing", "merge", "narrow"), n_vehicles=4)
    env = dsbp_env.vector_env(scenario=factory, num_envs=64)    # a new map every episode

Every map is 100 m x 100 m and built so that the cars' routes conflict in time (arrival
times at the conflict zone differ by a few seconds at most), which is what the uniform ring
maps of ``procedural_scenario`` produce rarely:

=========== ===================================================================================
kind        map
=========== ===================================================================================
crossing    a 4-way junction of roads 14-20 m wide (four corner blocks), centre jittered by
            +-5 m; car i drives straight across from arm ``i % 4``, cars on one arm queue 13 m
            apart; start distances 18-38 m from the centre (so arrivals interleave)
merge       two 7 m lanes separated by a divider feed a funnel into one 9-10 m corridor,
            which opens into a free area where the goals lie (two columns): the cars must
            merge into single file; starts alternate between the lanes
narrow      a 4 m wall across the map with one gap 7-10 m wide at a random height; half the
            cars start on each side and their goals mirror their starts, so cars meet head-on
            in the gap
=========== ===================================================================================

Same arguments, same map (one ``np.random.Generator`` seeded with ``seed``). A draw that
fails ``validate_scenario`` (rare; e.g. a start too close to a wall) is redrawn from the same
generator. ``CurriculumScenarios`` is the picklable ``rng -> Scenario`` factory the envs
accept: it picks a kind per episode with the given weights; its kinds may also include
``"procedural"`` (a ``procedural_scenario`` with 10 obstacles, to mix the ring maps in).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from dsbp_env.errors import ScenarioError
from dsbp_env.scenarios.scenario import Polygon, Scenario, VehicleSpec
from dsbp_env.scenarios.validation import validate_scenario

KINDS: tuple[str, ...] = ("crossing", "merge", "narrow")
PROCEDURAL = "procedural"  # a factory kind: procedural_scenario(n, 10 obstacles, drawn seed)
SIZE = 100.0  # map side [m]
GOAL_RADIUS = 4.5  # [m]
MAX_VEHICLES = 8
_MAX_TRIES = 50


def _rect(x0: float, y0: float, x1: float, y1: float) -> Polygon:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _car(
    x: float, y: float, heading: float, gx: float, gy: float, speed: float, priority: int
) -> VehicleSpec:
    return VehicleSpec(
        start=(round(x, 3), round(y, 3), round(heading, 4)),
        goal=(round(gx, 3), round(gy, 3)),
        goal_radius=GOAL_RADIUS,
        speed=round(speed, 2),
        priority=priority,
    )


def _crossing(rng: np.random.Generator, n: int) -> tuple[list[Polygon], list[VehicleSpec]]:
    cx, cy = 50.0 + rng.uniform(-5, 5, 2)
    h = rng.uniform(7.0, 10.0)  # road half-width
    blocks = [
        _rect(0, 0, cx - h, cy - h),
        _rect(cx + h, 0, SIZE, cy - h),
        _rect(0, cy + h, cx - h, SIZE),
        _rect(cx + h, cy + h, SIZE, SIZE),
    ]
    # arm k: direction of travel (unit) and lane offset (right-hand traffic)
    arms = [((1, 0), (0, -1)), ((0, 1), (1, 0)), ((-1, 0), (0, 1)), ((0, -1), (-1, 0))]
    first = int(rng.integers(4))
    cars = []
    for i, p in enumerate(rng.permutation(n)):
        (dx, dy), (ox, oy) = arms[(first + i) % 4]
        q = i // 4  # place in the queue of its arm
        d = rng.uniform(18.0, 38.0 if n <= 4 else 26.0) + 13.0 * q
        g = 38.0 - 13.0 * q
        lane = 0.5 * h
        x, y = cx - dx * d + ox * lane, cy - dy * d + oy * lane
        gx, gy = cx + dx * g + ox * lane, cy + dy * g + oy * lane
        cars.append(_car(x, y, math.atan2(dy, dx), gx, gy, rng.uniform(8, 10), int(p)))
    return blocks, cars


def _merge(rng: np.random.Generator, n: int) -> tuple[list[Polygon], list[VehicleSpec]]:
    cy = 50.0 + rng.uniform(-5, 5)
    w, t = 7.0, 2.0  # lane width, divider half-thickness [m]
    e = rng.uniform(4.5, 5.0)  # exit half-width
    xm = rng.uniform(35, 42) if n <= 4 else rng.uniform(44, 48)
    length, x_open = rng.uniform(12, 16), 78.0
    top, bottom = cy + t + w, cy - t - w
    walls = [
        _rect(0, cy - t, xm, cy + t),  # divider
        _rect(0, top, xm, SIZE),
        ((xm, top), (xm + length, cy + e), (xm + length, SIZE), (xm, SIZE)),
        _rect(xm + length, cy + e, x_open, SIZE),
        _rect(0, 0, xm, bottom),
        ((xm, 0), (xm + length, 0), (xm + length, cy - e), (xm, bottom)),
        _rect(xm + length, 0, x_open, cy - e),
    ]
    goals = [(88.0 + 6.0 * (k % 2), cy + 10.0 * ((k // 2) - 1.5) + 3.0 * (k % 2)) for k in range(n)]
    order = rng.permutation(n)
    offsets = rng.uniform(5.0, 12.0 if n <= 4 else 8.0, 2)  # of the first car of each lane
    cars = []
    for i, p in enumerate(rng.permutation(n)):
        lane_y = cy + (t + 0.5 * w) * (1 if i % 2 == 0 else -1)
        x = xm - offsets[i % 2] - 9.5 * (i // 2)
        gx, gy = goals[order[i]]
        cars.append(_car(x, lane_y, 0.0, gx, gy, rng.uniform(8, 10), int(p)))
    return walls, cars


def _narrow(rng: np.random.Generator, n: int) -> tuple[list[Polygon], list[VehicleSpec]]:
    cx = 50.0 + rng.uniform(-4, 4)
    gap_y, gap = 50.0 + rng.uniform(-15, 15), rng.uniform(7.0, 10.0)
    walls = [
        _rect(cx - 2, 0, cx + 2, gap_y - 0.5 * gap),
        _rect(cx - 2, gap_y + 0.5 * gap, cx + 2, SIZE),
    ]
    rows = np.linspace(15.0, 85.0, max(2, math.ceil(n / 2)))
    cars = []
    for i, p in enumerate(rng.permutation(n)):
        side = 1.0 if i % 2 == 0 else -1.0  # +1: starts on the left
        y = float(rows[i // 2] + rng.uniform(-3, 3))
        x = cx - side * rng.uniform(18.0, 38.0)
        gx, gy = 2.0 * cx - x, float(np.clip(y + rng.uniform(-10, 10), 8.0, 92.0))
        heading = math.atan2(gap_y - y, cx - x)
        cars.append(_car(x, y, heading, gx, gy, rng.uniform(8, 10), int(p)))
    return walls, cars


_BUILDERS = {"crossing": _crossing, "merge": _merge, "narrow": _narrow}


def curriculum_map(kind: str, n_vehicles: int, rng: np.random.Generator) -> Scenario:
    """A valid map of ``kind`` with ``n_vehicles`` cars drawn from ``rng``."""
    if kind not in _BUILDERS:
        raise ValueError(f"curriculum: unknown kind {kind!r}; valid: {', '.join(KINDS)}")
    if (
        isinstance(n_vehicles, bool)
        or not isinstance(n_vehicles, int | np.integer)
        or not (1 <= n_vehicles <= MAX_VEHICLES)
    ):
        raise ValueError(
            f"curriculum: n_vehicles must be an int in [1, {MAX_VEHICLES}], got {n_vehicles!r}"
        )
    last: Exception | None = None
    for _ in range(_MAX_TRIES):
        obstacles, cars = _BUILDERS[kind](rng, int(n_vehicles))
        scenario = Scenario(
            name=f"curriculum_{kind}_v{n_vehicles}",
            bounds=(0.0, 0.0, SIZE, SIZE),
            obstacles=tuple(obstacles),
            vehicles=tuple(cars),
            description=f"Curriculum map: {kind}, {n_vehicles} cars.",
        )
        try:
            return validate_scenario(scenario)
        except ScenarioError as exc:
            last = exc
    raise ValueError(
        f"curriculum: no valid {kind} map with {n_vehicles} cars in {_MAX_TRIES} "
        f"draws (last: {last})"
    )


def curriculum_scenario(kind: str, n_vehicles: int, seed: int) -> Scenario:
    """The map of ``kind`` with ``n_vehicles`` cars for ``seed`` (same arguments, same map)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"curriculum: seed must be an int >= 0, got {seed!r}")
    scenario = curriculum_map(kind, n_vehicles, np.random.default_rng(int(seed)))
    return Scenario(
        name=f"{scenario.name}_s{seed}",
        bounds=scenario.bounds,
        obstacles=scenario.obstacles,
        vehicles=scenario.vehicles,
        description=scenario.description,
    )


class CurriculumScenarios:
    """``rng -> Scenario``: a map of a kind drawn with ``weights`` (picklable env source).

    Args:
        kinds: the kinds to draw from (``KINDS``).
        n_vehicles: cars per map (fixed for an env).
        weights: relative frequency of each kind (default: equal).
    """

    def __init__(
        self,
        kinds: Sequence[str] = KINDS,
        n_vehicles: int = 4,
        weights: Sequence[float] | None = None,
    ) -> None:
        self.kinds = tuple(kinds)
        bad = [k for k in self.kinds if k not in (*KINDS, PROCEDURAL)]
        if not self.kinds or bad:
            raise ValueError(
                f"curriculum: kinds must be a non-empty subset of "
                f"{(*KINDS, PROCEDURAL)}, got {list(kinds)!r}"
            )
        w = np.ones(len(self.kinds)) if weights is None else np.asarray(weights, dtype=float)
        if (
            w.shape != (len(self.kinds),)
            or not np.all(np.isfinite(w))
            or np.any(w < 0)
            or w.sum() <= 0
        ):
            raise ValueError(
                f"curriculum: weights must be {len(self.kinds)} numbers >= 0 with "
                f"a positive sum, got {weights!r}"
            )
        self.weights = tuple(float(x) for x in w / w.sum())
        self.n_vehicles = int(n_vehicles)
        curriculum_map(KINDS[0], self.n_vehicles, np.random.default_rng(0))  # checks n

    def __call__(self, rng: np.random.Generator) -> Scenario:
        kind = self.kinds[int(rng.choice(len(self.kinds), p=self.weights))]
        if kind == PROCEDURAL:
            from dsbp_env.scenarios.procedural import procedural_scenario

            return procedural_scenario(self.n_vehicles, 10, int(rng.integers(2**31 - 1)))
        return curriculum_map(kind, self.n_vehicles, rng)

    def __repr__(self) -> str:
        return (
            f"CurriculumScenarios(kinds={self.kinds}, n_vehicles={self.n_vehicles}, "
            f"weights={self.weights})"
        )
