"""``dsbp scenarios ...``: list, show, validate, generate and picture the scenarios.

- ``dsbp scenarios list [--json]``
- ``dsbp scenarios show NAME_OR_FILE [--out PNG] [--size PX] [--no-routes]``
- ``dsbp scenarios gallery --out DIR [--size PX]`` (one PNG per built-in + ``gallery.png``)
- ``dsbp scenarios validate FILE [FILE ...]``
- ``dsbp scenarios generate --vehicles N --obstacles M --seed S --out FILE.json``
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from agents.cli.types import float_in, int_in, seed_arg
from dsbp_env.render.image import montage, scenario_picture, write_png
from dsbp_env.scenarios.builtin import BUILTIN_SCENARIOS
from dsbp_env.scenarios.io import builtin_scenario, load_scenario, save_scenario
from dsbp_env.scenarios.procedural import procedural_scenario
from dsbp_env.scenarios.reachability import disc_reachable
from dsbp_env.scenarios.scenario import Scenario
from dsbp_env.scenarios.validation import PLANNER_MARGIN, start_clearances


def _summary(s: Scenario) -> dict[str, Any]:
    x0, y0, x1, y1 = s.bounds
    return {
        "name": s.name,
        "cars": s.n_vehicles,
        "obstacles": len(s.obstacles),
        "size_m": [x1 - x0, y1 - y0],
        "description": s.description,
    }


def _cmd_list(args: argparse.Namespace) -> int:
    rows = [_summary(builtin_scenario(n)) for n in BUILTIN_SCENARIOS]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'name':<16}{'cars':>5}{'obst':>6}  {'size [m]':<10}  description")
    for r in rows:
        size = f"{r['size_m'][0]:g}x{r['size_m'][1]:g}"
        print(f"{r['name']:<16}{r['cars']:>5}{r['obstacles']:>6}  {size:<10}  {r['description']}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    s = load_scenario(args.scenario)
    info = _summary(s)
    print(
        f"{s.name}: {info['cars']} car(s), {info['obstacles']} obstacle(s), bounds {list(s.bounds)}"
    )
    if s.description:
        print(f"  {s.description}")
    for k, v in enumerate(s.vehicles):
        print(
            f"  car_{k}: start {list(v.start)} goal {list(v.goal)} r={v.goal_radius} m "
            f"speed={v.speed} m/s priority={v.priority}"
        )
    if args.out:
        out = write_png(
            scenario_picture(s, args.size, args.size, routes=not args.no_routes), args.out
        )
        print(f"wrote {out}")
    return 0


def _cmd_gallery(args: argparse.Namespace) -> int:
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    tiles = []
    for name in BUILTIN_SCENARIOS:
        frame = scenario_picture(builtin_scenario(name), args.size, args.size)
        tiles.append(frame)
        print(f"wrote {write_png(frame, out_dir / f'{name}.png')}")
    print(f"wrote {write_png(montage(tiles, columns=4), out_dir / 'gallery.png')}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    failed = 0
    for source in args.files:
        try:
            s = load_scenario(source)
        except (ValueError, FileNotFoundError) as exc:
            print(f"FAIL {source}: {exc}", file=sys.stderr)
            failed += 1
            continue
        reach = disc_reachable(s)
        note = (
            ""
            if reach.all()
            else (
                f" (warning: no disc-sized route to the goal for car(s) "
                f"{[int(i) for i in (~reach).nonzero()[0]]})"
            )
        )
        tight = [k for k, d in enumerate(start_clearances(s)) if d < PLANNER_MARGIN]
        if tight:
            note += (
                f" (warning: car(s) {tight} start closer than the planners' "
                f"{PLANNER_MARGIN} m margin to an obstacle or the bounds: valid for the "
                "env, INVALID_START for the planners)"
            )
        print(
            f"OK   {source}: {s.name}, {s.n_vehicles} car(s), {len(s.obstacles)} obstacle(s)" + note
        )
    return 1 if failed else 0


def _cmd_generate(args: argparse.Namespace) -> int:
    s = procedural_scenario(args.vehicles, args.obstacles, args.seed, size=args.map_size)
    print(f"wrote {save_scenario(s, args.out)} ({s.name})")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp scenarios`` and its subcommands."""
    parser = sub.add_parser("scenarios", help="list, show, validate and generate scenarios")
    cmds = parser.add_subparsers(dest="scenarios_command", metavar="ACTION")
    cmds.required = True

    p = cmds.add_parser("list", help="list the built-in scenarios")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_list)

    p = cmds.add_parser("show", help="describe a scenario and optionally draw it to a PNG")
    p.add_argument("scenario", help="built-in name, JSON file or procedural:NV:NO:SEED")
    p.add_argument("--out", help="PNG file to write")
    p.add_argument(
        "--size", type=int_in(16, 8192), default=600, help="picture size [px] (default 600)"
    )
    p.add_argument("--no-routes", action="store_true", help="omit the straight start-goal lines")
    p.set_defaults(func=_cmd_show)

    p = cmds.add_parser("gallery", help="draw every built-in scenario into a directory")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument(
        "--size", type=int_in(16, 8192), default=400, help="tile size [px] (default 400)"
    )
    p.set_defaults(func=_cmd_gallery)

    p = cmds.add_parser("validate", help="check scenario files (exit code 1 if any is bad)")
    p.add_argument("files", nargs="+", help="JSON files or built-in names")
    p.set_defaults(func=_cmd_validate)

    p = cmds.add_parser("generate", help="write a seeded procedural scenario to JSON")
    p.add_argument("--vehicles", type=int_in(1, 64), required=True, help="number of cars")
    p.add_argument("--obstacles", type=int_in(0, 1000), required=True, help="number of obstacles")
    p.add_argument("--seed", type=seed_arg, required=True, help="random seed")
    p.add_argument(
        "--map-size",
        type=float_in(10.0, 100_000.0),
        default=100.0,
        help="map side [m] (default 100)",
    )
    p.add_argument("--out", required=True, help="JSON file to write")
    p.set_defaults(func=_cmd_generate)
