"""``dsbp experiments benchmark``: categories in the spirit of public multi-robot benchmarks.

Categories (each instance is built from a seed, which moves the cars and the openings a little):

- ``swap2``, ``swap3``, ``swap4``: head-on swaps in a corridor one car wide plus a bay;
- ``alcove``: one car must wait in a short alcove while the other passes;
- ``window4``: four cars crossing one gap in a wall;
- ``goals_starts``: three cars whose goals are the next car's start;
- ``forest2``, ``forest4``, ``forest8``: random forests (``procedural_scenario``);
- ``open10``, ``open20``, ``open30``: open maps;
- ``wall_start``: a car that starts facing a wall 4 m away (needs reverse: forward-only
  planners are expected to fail; kept to show it);
- ``wall_start_reverse``: the same instances with the reverse gear (``max_reverse_speed``
  2 m/s);
- ``wall_reverse``: two cars nose-in in bays, each facing its wall 3-5 m away, with the reverse
  gear (``max_reverse_speed`` 2 m/s): they back out, and the second is timed around the first;
- ``speed2``, ``speed3``, ``speed5``: ``obstacle_rich`` with every car at 2, 3 or 5 m/s.

Every plan is checked independently with exact geometry every 0.02 s: shapely footprints
against the obstacles and the bounds, and every pair of cars, under the plan's goal policy and
also with every car parked at its goal (so a ``"leave"`` plan that would collide with parked
cars is counted). Rows: category, seed, mode, goal policy, status, seconds, makespan and the
checks. Writes ``benchmark_runs.csv`` and ``benchmark.md`` under ``--out``.

Clock (``clock``): ``"wall"`` (default) gives every run a wall-clock budget; ``"cpu"`` makes
the planners' clock (``time.perf_counter``) the process CPU time during each run, so that
budgets and the ``seconds`` column are CPU seconds. On a machine shared with other busy
processes a wall-clock budget measures the load as much as the planner (at a load average of
20 on 2 cores, a 60 s wall budget is about 6 CPU seconds). The column ``clock`` says which.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env._util.machine_info import machine_summary
from dsbp_env._util.progress import progress_bar
from dsbp_env.scenarios.scenario import Scenario, VehicleSpec
from dsbp_env.vehicle.params import VehicleParams
from planners.experiments import witness
from planners.experiments.witness import verify

MODES: tuple[str, ...] = ("paper", "alternatives")
POLICIES: tuple[str, ...] = ("leave", "park")
CLOCKS: tuple[str, ...] = ("wall", "cpu")
FIELDS = (
    "category",
    "seed",
    "mode",
    "goal_policy",
    "status",
    "success",
    "seconds",
    "makespan_s",
    "obstacle_clear",
    "cars_apart",
    "cars_apart_parked",
    "verified",
    "clock",
)


def _box(x0: float, y0: float, x1: float, y1: float) -> tuple:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _corridor_swap(
    n: int, rng: np.random.Generator, bay_depth: float = 9.0, bay_len: float = 22.0
) -> Scenario:
    """A 6 m corridor along y = 20 with a bay above; cars alternate from both ends.

    The ``ceil(n / 2)`` cars heading east start at x = 6, 15, ... and the others, heading
    west, at x = 94, 85, ...; every car ends at the other end in the same order as it
    started (the car in front drives farthest), so that no parked car blocks the way of a
    car behind it under the goal policy ``"park"``.
    """
    bx = 40.0 + rng.uniform(-4, 4)
    obstacles = (
        _box(0, 0, 100, 17),
        _box(0, 23, bx - bay_len / 2, 40),
        _box(bx + bay_len / 2, 23, 100, 40),
        _box(bx - bay_len / 2, 23 + bay_depth, bx + bay_len / 2, 40),
    )
    n_east = (n + 1) // 2
    n_west = n // 2
    cars = []
    for i in range(n):
        k = i // 2
        jitter = rng.uniform(-1.0, 1.0)
        if i % 2 == 0:
            cars.append(
                VehicleSpec(
                    start=(6.0 + 9.0 * k + jitter, 20.0, 0.0),
                    goal=(94.0 - 9.0 * (n_east - 1 - k), 20.0),
                    goal_radius=3.0,
                    speed=8.0,
                    priority=i,
                )
            )
        else:
            cars.append(
                VehicleSpec(
                    start=(94.0 - 9.0 * k + jitter, 20.0, np.pi),
                    goal=(6.0 + 9.0 * (n_west - 1 - k), 20.0),
                    goal_radius=3.0,
                    speed=8.0,
                    priority=i,
                )
            )
    return Scenario(
        name=f"swap{n}", bounds=(0.0, 0.0, 100.0, 40.0), obstacles=obstacles, vehicles=tuple(cars)
    )


def _window(rng: np.random.Generator) -> Scenario:
    gy = 40.0 + rng.uniform(-5, 5)
    wall = (_box(38, 0, 42, gy - 4.5), _box(38, gy + 4.5, 42, 80))
    cars = (
        VehicleSpec(start=(8.0, 20.0, 0.0), goal=(72.0, 60.0), goal_radius=4.0),
        VehicleSpec(start=(8.0, 60.0, 0.0), goal=(72.0, 20.0), goal_radius=4.0, priority=1),
        VehicleSpec(start=(72.0, 30.0, np.pi), goal=(8.0, 50.0), goal_radius=4.0, priority=2),
        VehicleSpec(start=(72.0, 50.0, np.pi), goal=(8.0, 30.0), goal_radius=4.0, priority=3),
    )
    return Scenario(name="window4", bounds=(0.0, 0.0, 80.0, 80.0), obstacles=wall, vehicles=cars)


def _goals_starts(rng: np.random.Generator) -> Scenario:
    c, r = np.array([40.0, 40.0]), 25.0
    angles = rng.uniform(0, 2 * np.pi) + np.arange(3) * 2 * np.pi / 3
    pts = c + r * np.column_stack([np.cos(angles), np.sin(angles)])
    cars = []
    for i in range(3):
        nxt = pts[(i + 1) % 3]
        head = float(np.arctan2(*(nxt - pts[i])[::-1]))
        cars.append(
            VehicleSpec(start=(*pts[i], head), goal=tuple(nxt), goal_radius=3.0, priority=i)
        )
    return Scenario(
        name="goals_starts",
        bounds=(0.0, 0.0, 80.0, 80.0),
        obstacles=(_box(36, 36, 44, 44),),
        vehicles=tuple(cars),
    )


def _wall_start(rng: np.random.Generator) -> Scenario:
    gap = 4.0 + rng.uniform(-0.5, 0.5)
    return Scenario(
        name="wall_start",
        bounds=(0.0, 0.0, 60.0, 40.0),
        obstacles=(_box(10.0 + 2.25 + gap, 5, 14.0 + 2.25 + gap, 35),),
        vehicles=(
            VehicleSpec(start=(10.0, 20.0, 0.0), goal=(50.0, 20.0), goal_radius=3.0, speed=5.0),
        ),
    )


def _wall_start_reverse(rng: np.random.Generator) -> Scenario:
    """The ``wall_start`` instance of the same seed, with the reverse gear (2 m/s)."""
    sc = _wall_start(rng)
    params = VehicleParams(max_reverse_speed=2.0)
    cars = tuple(dataclasses.replace(c, params=params) for c in sc.vehicles)
    return dataclasses.replace(sc, name="wall_start_reverse", vehicles=cars)


def _wall_reverse(rng: np.random.Generator) -> Scenario:
    """Two cars nose-in in bays, each facing its bay's wall 3-5 m away; reverse at 2 m/s."""
    params = VehicleParams(max_reverse_speed=2.0)
    obstacles: list[tuple] = []
    cars = []
    for i, y in enumerate((13.0, 27.0)):
        front = 30.0 + 2.25 + rng.uniform(3.0, 5.0)  # front bumper to wall: 3-5 m
        obstacles += [
            _box(front, y - 3.6, front + 2.0, y + 3.6),
            _box(29.0, y + 2.6, front, y + 3.6),
            _box(29.0, y - 3.6, front, y - 2.6),
        ]
        goal = (10.0 + rng.uniform(-3.0, 3.0), 35.0 if i == 0 else 5.0)  # their routes cross
        cars.append(
            VehicleSpec(
                start=(30.0, y, 0.0),
                goal=goal,
                goal_radius=3.0,
                speed=5.0,
                priority=i,
                params=params,
            )
        )
    return Scenario(
        name="wall_reverse",
        bounds=(0.0, 0.0, 60.0, 40.0),
        obstacles=tuple(obstacles),
        vehicles=tuple(cars),
    )


def _at_speed(v: float) -> Callable[[np.random.Generator], Scenario]:
    def make(rng: np.random.Generator) -> Scenario:
        import dsbp_env

        sc = dsbp_env.load_scenario("obstacle_rich")
        cars = tuple(dataclasses.replace(c, speed=v) for c in sc.vehicles)
        return dataclasses.replace(sc, name=f"speed{v:g}", vehicles=cars)

    return make


def _procedural(n: int, n_obstacles: int, size: float) -> Callable[[np.random.Generator], Scenario]:
    def make(rng: np.random.Generator) -> Scenario:
        import dsbp_env

        return dsbp_env.procedural_scenario(n, n_obstacles, int(rng.integers(2**31)), size)

    return make


CATEGORIES: dict[str, Callable[[np.random.Generator], Scenario]] = {
    "swap2": lambda rng: _corridor_swap(2, rng),
    "swap3": lambda rng: _corridor_swap(3, rng),
    "swap4": lambda rng: _corridor_swap(4, rng),
    "alcove": lambda rng: _corridor_swap(2, rng, bay_depth=7.0, bay_len=14.0),
    "window4": _window,
    "goals_starts": _goals_starts,
    "forest2": _procedural(2, 12, 80.0),
    "forest4": _procedural(4, 12, 80.0),
    "forest8": _procedural(8, 12, 80.0),
    "open10": _procedural(10, 0, 120.0),
    "open20": _procedural(20, 0, 150.0),
    "open30": _procedural(30, 0, 180.0),
    "wall_start": _wall_start,
    "wall_start_reverse": _wall_start_reverse,
    "wall_reverse": _wall_reverse,
    "speed2": _at_speed(2.0),
    "speed3": _at_speed(3.0),
    "speed5": _at_speed(5.0),
}


def make_instance(category: str, seed: int) -> Scenario:
    """The instance ``seed`` of ``category``."""
    if category not in CATEGORIES:
        raise ValueError(f"unknown benchmark category {category!r}; valid: {list(CATEGORIES)}")
    return CATEGORIES[category](np.random.default_rng(seed))


@contextlib.contextmanager
def planner_clock(clock: str) -> Iterator[None]:
    """Within the block, ``"cpu"``: ``time.perf_counter`` (the planners' clock) reads the
    process CPU time; ``"wall"``: unchanged."""
    if clock not in CLOCKS:
        raise ValueError(f"unknown benchmark clock {clock!r}; valid: {list(CLOCKS)}")
    saved = time.perf_counter
    if clock == "cpu":
        time.perf_counter = time.process_time
    try:
        yield
    finally:
        time.perf_counter = saved


def run_one(
    category: str, seed: int, mode: str, policy: str, budget_s: float, clock: str = "wall"
) -> dict[str, Any]:
    """Plan one instance with one mode and goal policy (budget on ``clock``), then verify it."""
    from planners.dsbp import DSBPConfig, DSBPPlanner
    from planners.result import Budget

    sc = make_instance(category, seed)
    cfg = DSBPConfig(mode=mode, goal_policy=policy)
    with planner_clock(clock):
        planner = DSBPPlanner.for_scenario(sc, cfg, seed=seed)
        res = planner.solve(sc, Budget(max_seconds=budget_s))
    row: dict[str, Any] = {
        "category": category,
        "seed": seed,
        "mode": mode,
        "goal_policy": policy,
        "status": res.status.value,
        "success": res.success,
        "seconds": round(res.seconds, 4),
        "clock": clock,
    }
    if res.success:
        trajs = list(res.trajectories)
        checks = verify(sc, trajs)
        row.update(checks)
        row["makespan_s"] = round(max(tr.t_end for tr in trajs), 3)
        need_parked = policy == "park"
        row["verified"] = (
            checks["obstacle_clear"]
            and checks["cars_apart"]
            and (checks["cars_apart_parked"] or not need_parked)
        )
        if all(checks.values()):  # a solution under both goal policies: a witness
            row["_plan"] = witness.to_record(trajs, mode, policy)
    return row


def summary_markdown(rows: list[dict[str, Any]]) -> str:
    """Per category, mode and policy: success, verified, median time and makespan."""
    lines = [
        "| category | mode | goal policy | success | verified | median time (s) | clock | "
        "median makespan (s) | leave plans colliding with parked cars |",
        "|---|---|---|---:|---:|---:|---|---:|---:|",
    ]
    keys = sorted(
        {(r["category"], r["mode"], r["goal_policy"]) for r in rows},
        key=lambda k: (list(CATEGORIES).index(k[0]), k[1], k[2]),
    )
    for cat, mode, pol in keys:
        sel = [r for r in rows if (r["category"], r["mode"], r["goal_policy"]) == (cat, mode, pol)]
        ok = [r for r in sel if r["success"]]
        ver = sum(bool(r.get("verified")) for r in ok)
        t = np.median([r["seconds"] for r in sel])
        ms = np.median([r["makespan_s"] for r in ok]) if ok else float("nan")
        bad = sum(not r.get("cars_apart_parked", True) for r in ok) if pol == "leave" else ""
        clocks = ", ".join(sorted({r.get("clock", "wall") for r in sel}))
        lines.append(
            f"| {cat} | {mode} | {pol} | {len(ok)}/{len(sel)} | {ver}/{len(ok)} | "
            f"{t:.2f} | {clocks} | {ms:.1f} | {bad} |"
        )
    return "\n".join(lines) + "\n"


def _chosen_seeds(seeds: int, only_seeds: list[int] | None) -> list[int]:
    """``range(seeds)``, or the ``only_seeds`` among them (refusing any outside it)."""
    if only_seeds is None:
        return list(range(seeds))
    bad = [s for s in only_seeds if not 0 <= s < seeds]
    if bad or not only_seeds:
        raise ValueError(
            f"only_seeds must be a non-empty subset of 0..{seeds - 1}, got {only_seeds}"
        )
    return sorted(set(only_seeds))


def _run_job(job: tuple[str, int, str, str, float, str]) -> dict[str, Any]:
    return run_one(*job)


def run_benchmark(
    categories: list[str],
    seeds: int,
    budget_s: float,
    modes: list[str],
    policies: list[str],
    progress: bool = True,
    jobs: int = 1,
    on_row: Callable[[list[dict[str, Any]]], None] | None = None,
    clock: str = "wall",
    only_seeds: list[int] | None = None,
) -> list[dict[str, Any]]:
    """Every (category, seed, mode, policy) run, verified, in ``jobs`` processes.

    ``on_row`` (optional) is called with the rows so far after every run (e.g. to save them);
    ``clock``: the budgets' clock (``"wall"`` or ``"cpu"``, see the module docstring);
    ``only_seeds``: run only these of the ``seeds`` instances (e.g. to complete a category).
    """
    if clock not in CLOCKS:
        raise ValueError(f"unknown benchmark clock {clock!r}; valid: {list(CLOCKS)}")
    chosen = _chosen_seeds(seeds, only_seeds)
    work = [
        (c, s, m, p, budget_s, clock)
        for c in categories
        for s in chosen
        for m in modes
        for p in policies
    ]
    bar = progress_bar(len(work), "benchmark", enabled=progress)
    rows: list[dict[str, Any]] = []

    def done(row: dict[str, Any]) -> None:
        rows.append(row)
        bar.update(1)
        if on_row is not None:
            on_row(rows)

    if jobs <= 1:
        for job in work:
            done(_run_job(job))
    else:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(jobs) as pool:
            for row in pool.imap_unordered(_run_job, work):
                done(row)
    bar.close()
    order = {job[:4]: i for i, job in enumerate(work)}
    rows.sort(key=lambda r: order[(r["category"], r["seed"], r["mode"], r["goal_policy"])])
    return rows


def _keep_witness(folder: Path, row: dict[str, Any], cache: dict[str, dict]) -> None:
    """Store ``row``'s plan as its instance's witness unless one is stored already."""
    plan = row.pop("_plan", None)
    if plan is None:
        return
    cat = row["category"]
    if cat not in cache:
        cache[cat] = witness.load(folder, cat)
    if row["seed"] not in cache[cat]:
        cache[cat][row["seed"]] = plan
        witness.save(folder, cat, cache[cat])


def check_witnesses(folder: Path, categories: list[str], seeds: int) -> str:
    """A markdown table: per category, instances with a stored witness that re-verifies."""
    lines = ["| category | instances with a verified witness | without |", "|---|---:|---|"]
    for cat in categories:
        stored = witness.load(folder, cat)
        ok = [
            s
            for s in range(seeds)
            if s in stored and witness.check(make_instance(cat, s), stored[s])
        ]
        missing = [s for s in range(seeds) if s not in ok]
        lines.append(f"| {cat} | {len(ok)}/{seeds} | {missing or ''} |")
    return "\n".join(lines) + "\n"


def _csv_text(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS, restval="", extrasaction="ignore")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Rows of a ``benchmark_runs.csv`` with their types back (bools, numbers, blanks); a file
    written before the ``clock`` column was added reads as ``clock = "wall"``."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise OSError(f"cannot read benchmark runs {path}: {exc.strerror}") from exc
    rows = []
    for raw in csv.DictReader(io.StringIO(text)):
        if set(raw) not in (set(FIELDS), set(FIELDS) - {"clock"}):
            raise ValueError(f"{path} is not a benchmark_runs.csv (columns {sorted(raw)})")
        row: dict[str, Any] = {"clock": "wall"}
        for k, v in raw.items():
            if v in ("True", "False"):
                row[k] = v == "True"
            elif k in ("seconds", "makespan_s") and v != "":
                row[k] = float(v)
            elif k == "seed":
                row[k] = int(v)
            elif v != "":
                row[k] = v
        rows.append(row)
    return rows


def _first_of_each(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The first row of every (category, seed, mode, goal policy): a run read twice counts once."""
    seen: set[tuple] = set()
    out = []
    for r in rows:
        key = (r["category"], r["seed"], r["mode"], r["goal_policy"])
        if key not in seen:
            seen.add(key)
            out.append(r)
    return out


def write_witness_check(out: Path, witnesses: Path, categories: list[str], seeds: int) -> str:
    """Re-verify the witnesses in ``witnesses``; write ``out/witnesses.md`` and return it."""
    md = check_witnesses(witnesses, categories, seeds)
    write_text_atomic(out / "witnesses.md", f"# Witness plans\n\n{md}")
    return md


def write_benchmark(
    out: Path,
    categories: list[str],
    seeds: int,
    budget_s: float,
    modes: list[str],
    policies: list[str],
    *,
    jobs: int = 1,
    summarize: list[Path] | None = None,
    witnesses: Path | None = None,
    note: str = "",
    clock: str = "wall",
    only_seeds: list[int] | None = None,
) -> str:
    """Run the benchmark (or, with ``summarize``, read earlier ``benchmark_runs.csv`` files).

    Writes ``out/benchmark.md`` (and ``out/benchmark_runs.csv``, updated after every run, when
    running) and returns the markdown. ``witnesses``: keep one verified plan per instance there;
    ``clock``: the budgets' clock, ``"wall"`` or ``"cpu"`` (see the module docstring);
    ``only_seeds``: run only these instances of the ``seeds``.
    """
    if summarize:
        rows = _first_of_each([r for f in summarize for r in read_rows(Path(f))])
        header = f"Runs read from {len(summarize)} file(s)"
    else:
        if seeds < 1 or not budget_s > 0:
            raise ValueError(f"need seeds >= 1 and budget > 0 s, got {seeds} and {budget_s}")
        cache: dict[str, dict] = {}
        before = machine_summary()

        def save(so_far: list[dict[str, Any]]) -> None:
            if witnesses is not None:
                _keep_witness(Path(witnesses), so_far[-1], cache)
            so_far[-1].pop("_plan", None)
            write_text_atomic(out / "benchmark_runs.csv", _csv_text(so_far))

        rows = run_benchmark(
            categories,
            seeds,
            budget_s,
            modes,
            policies,
            jobs=jobs,
            on_row=save,
            clock=clock,
            only_seeds=only_seeds,
        )
        header = (
            f"machine at the start: {before}\n\nmachine at the end: {machine_summary()}\n\n"
            f"{seeds} instances per category"
            + (f" (run: {_chosen_seeds(seeds, only_seeds)})" if only_seeds else "")
            + f", budget {budget_s:g} s ({clock} clock), "
            f"{jobs} run(s) in parallel"
        )
        write_text_atomic(out / "benchmark_runs.csv", _csv_text(rows))
    note = f" {note}" if note else ""
    md = (
        f"# Benchmark categories\n\n{header}; every plan verified with exact geometry "
        f"every 0.02 s.{note}\n\n" + summary_markdown(rows)
    )
    write_text_atomic(out / "benchmark.md", md)
    return md
