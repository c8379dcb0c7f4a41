"""Frozen held-out procedural maps: ``heldout2``, ``heldout4`` and ``heldout8`` (package data).

Each set is one JSON file in ``agents/evaluation/heldout/``: 100 procedural scenarios with 2,
4 or 8 cars and 10 obstacles, drawn once by ``procedural_scenario(cars, 10, seed)`` with seeds
``1_000_000 … 1_000_099`` and then FROZEN: later changes of the generator do not move them
(the files are read, never regenerated, by ``dsbp evaluate --scenario heldout4``). No
training run uses those seeds: ``"procedural"`` training envs draw a seed from the env's
generator per episode, and ``procedural:N`` evaluation sets use seeds from 0 (the tests check
the maps differ from both).

File layout::

    {"format": "dsbp-heldout-maps", "version": 1, "name": "heldout4",
     "generator": {"cars": 4, "obstacles": 10, "seeds_from": 1000000, "count": 100},
     "scenarios": [<scenario dict as in a scenario JSON file>, ...]}

``write_heldout`` (``dsbp heldout write``) writes the files from the CURRENT generator (only
to create a new set: it refuses to overwrite an existing file); ``dsbp heldout list`` lists
the sets.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from functools import cache
from pathlib import Path

from dsbp_env.scenarios.scenario import Scenario

HELDOUT_FORMAT = "dsbp-heldout-maps"
HELDOUT_VERSION = 1
HELDOUT_DIR = Path(__file__).with_name("heldout")
HELDOUT_SEEDS_FROM = 1_000_000
HELDOUT_COUNT = 100
HELDOUT_OBSTACLES = 10
HELDOUT_SETS: dict[str, int] = {"heldout2": 2, "heldout4": 4, "heldout8": 8}  # name -> cars


def heldout_path(name: str) -> Path:
    """The JSON file of the held-out set ``name`` (a ValueError names the valid sets)."""
    if name not in HELDOUT_SETS:
        raise ValueError(f"unknown held-out map set {name!r}; valid: {', '.join(HELDOUT_SETS)}")
    return HELDOUT_DIR / f"{name}.json"


@cache
def load_heldout(name: str) -> tuple[Scenario, ...]:
    """The scenarios of the held-out set ``name``, read from its file and validated."""
    from dsbp_env.scenarios.io import scenario_from_dict

    path = heldout_path(name)
    data = json.loads(path.read_text(encoding="utf-8"))
    if data.get("format") != HELDOUT_FORMAT or data.get("version") != HELDOUT_VERSION:
        raise ValueError(f"{path.name}: not a {HELDOUT_FORMAT} v{HELDOUT_VERSION} file")
    if data.get("name") != name:
        raise ValueError(f"{path.name}: holds the set {data.get('name')!r}, not {name!r}")
    scenarios = tuple(scenario_from_dict(s) for s in data["scenarios"])
    cars = HELDOUT_SETS[name]
    bad = [s.name for s in scenarios if s.n_vehicles != cars]
    if bad or len(scenarios) != data["generator"]["count"]:
        raise ValueError(
            f"{path.name}: expected {data['generator']['count']} scenarios of "
            f"{cars} cars; wrong: {bad[:3]}"
        )
    return scenarios


def heldout_document(name: str) -> dict:
    """The file content of set ``name`` drawn from the current generator."""
    from dsbp_env.scenarios.io import scenario_to_dict
    from dsbp_env.scenarios.procedural import procedural_scenario

    cars = HELDOUT_SETS[name]
    seeds = range(HELDOUT_SEEDS_FROM, HELDOUT_SEEDS_FROM + HELDOUT_COUNT)
    return {
        "format": HELDOUT_FORMAT,
        "version": HELDOUT_VERSION,
        "name": name,
        "generator": {
            "cars": cars,
            "obstacles": HELDOUT_OBSTACLES,
            "seeds_from": HELDOUT_SEEDS_FROM,
            "count": HELDOUT_COUNT,
        },
        "scenarios": [
            scenario_to_dict(procedural_scenario(cars, HELDOUT_OBSTACLES, s)) for s in seeds
        ],
    }


def write_heldout(names: Sequence[str] = tuple(HELDOUT_SETS)) -> list[Path]:
    """Write the sets ``names`` that have no file yet (one scenario per line)."""
    from dsbp_env._util.atomic_io import write_text_atomic

    paths = [heldout_path(name) for name in names]
    for path in paths:  # every set first: nothing is written when one is refused
        if path.exists():
            raise FileExistsError(
                f"{path.name} exists: held-out maps are frozen; delete it by hand to redraw the set"
            )
    written = []
    for name, path in zip(names, paths, strict=True):
        doc = heldout_document(name)
        head = {k: v for k, v in doc.items() if k != "scenarios"}
        body = ",\n".join(json.dumps(s, sort_keys=True) for s in doc["scenarios"])
        text = json.dumps(head, sort_keys=True)[:-1] + ', "scenarios": [\n' + body + "\n]}\n"
        path.parent.mkdir(parents=True, exist_ok=True)
        written.append(write_text_atomic(path, text, make_parents=False))
    return written


if __name__ == "__main__":  # the command line moved to the dsbp CLI
    raise SystemExit("python -m agents.evaluation.heldout moved: use `dsbp heldout`")
