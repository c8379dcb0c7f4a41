"""Load and save scenarios as JSON (metres, radians, m/s; polygons are lists of ``[x, y]``).

Schema (``description``, ``goal_radius``, ``speed``, ``priority`` and ``params`` are optional;
``params`` holds only the :class:`~dsbp_env.vehicle.params.VehicleParams` fields that differ
from the defaults)::

    {"name": "crossing", "description": "...", "bounds": [0, 0, 100, 100],
     "obstacles": [[[40, 40], [60, 40], [60, 60], [40, 60]]],
     "vehicles": [{"start": [5, 50, 0.0], "goal": [95, 50], "goal_radius": 5.0,
                   "speed": 10.0, "priority": 0, "params": {"max_speed": 25.0}}]}

:func:`load_scenario` accepts a built-in name, a path to such a file, a ``Scenario`` (validated
and returned normalised) or ``"procedural:N_VEHICLES:N_OBSTACLES:SEED"``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

from dsbp_env._util.atomic_io import write_text_atomic
from dsbp_env.errors import ScenarioError
from dsbp_env.scenarios.builtin import BUILTIN_SCENARIOS, builtin_text
from dsbp_env.scenarios.procedural import procedural_scenario
from dsbp_env.scenarios.scenario import Scenario, register_writers
from dsbp_env.scenarios.validation import (
    check_scenario_geometry,
    parse_scenario_data,
    validate_scenario,
)
from dsbp_env.vehicle.params import DEFAULT_PARAMS

PROCEDURAL_PREFIX = "procedural:"


MAX_SCENARIO_FILE_BYTES = 32 * 2**20  # larger scenario files are refused unread


def _reject_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``json`` object hook: a key given twice is an error, not a silent override."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            keys = [k for k, _ in pairs][:10]
            raise ScenarioError(f"duplicate key {key!r} in a JSON object with keys {keys}")
        out[key] = value
    return out


def _decode(raw: bytes) -> str:
    """UTF-8 text (a UTF-8 byte-order mark is allowed); anything else is a ScenarioError."""
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise ScenarioError("the file is UTF-16 encoded; save it as UTF-8")
    if b"\x00" in raw:
        raise ScenarioError("the file contains NUL bytes (UTF-16 or binary?); save it as UTF-8")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"the file is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
            "save it as UTF-8"
        ) from None


def parse_scenario_json(text: str) -> Any:
    """Parse scenario JSON text; malformed JSON raises a one-line :class:`ScenarioError`.

    ``NaN`` / ``Infinity`` parse to floats so that validation rejects them naming the field;
    duplicate keys, nesting deeper than the interpreter allows and integer literals with more
    digits than Python converts are errors.
    """
    try:
        return json.loads(text, object_pairs_hook=_reject_duplicate_keys, parse_constant=float)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"invalid JSON: {exc}") from None
    except RecursionError:
        raise ScenarioError("invalid JSON: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal beyond sys.get_int_max_str_digits()
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"invalid JSON: {str(exc).splitlines()[0][:200]}") from None


def scenario_from_dict(
    data: Mapping[str, Any], *, default_name: str | None = None, validate: bool = True
) -> Scenario:
    """Build a ``Scenario`` from its JSON-style dict; errors name the offending field.

    ``validate=False`` skips only the geometric checks (starts/goals against obstacles and
    bounds, simple polygons); the structure and types are always checked.
    """
    scenario = parse_scenario_data(data, default_name=default_name)
    if validate:
        check_scenario_geometry(scenario)
    return scenario


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The JSON-style dict of a scenario (``scenario_from_dict`` inverts it exactly)."""
    defaults = DEFAULT_PARAMS.to_dict()
    vehicles = []
    for v in scenario.vehicles:
        entry: dict[str, Any] = {
            "start": [float(c) for c in v.start],
            "goal": [float(c) for c in v.goal],
            "goal_radius": float(v.goal_radius),
            "speed": float(v.speed),
            "priority": int(v.priority),
        }
        changed = {k: val for k, val in v.params.to_dict().items() if val != defaults[k]}
        if changed:
            entry["params"] = changed
        vehicles.append(entry)
    out: dict[str, Any] = {"name": scenario.name}
    if scenario.description:
        out["description"] = scenario.description
    out["bounds"] = [float(c) for c in scenario.bounds]
    out["obstacles"] = [[[float(x), float(y)] for x, y in poly] for poly in scenario.obstacles]
    out["vehicles"] = vehicles
    return out


def scenario_to_json(scenario: Scenario) -> str:
    """Readable JSON text: one line per obstacle and per vehicle."""
    d = scenario_to_dict(scenario)
    lines = ["{"]
    items = []
    for key in ("name", "description", "bounds"):
        if key in d:
            items.append(f"  {json.dumps(key)}: {json.dumps(d[key])}")
    obstacles = ",\n".join(f"    {json.dumps(p)}" for p in d["obstacles"])
    items.append('  "obstacles": [' + (f"\n{obstacles}\n  ]" if obstacles else "]"))
    vehicles = ",\n".join(f"    {json.dumps(v)}" for v in d["vehicles"])
    items.append(f'  "vehicles": [\n{vehicles}\n  ]')
    lines.append(",\n".join(items))
    lines.append("}")
    return "\n".join(lines) + "\n"


def save_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> Path:
    """Validate and write ``scenario`` as JSON, atomically (temp file then ``os.replace``)."""
    scenario = validate_scenario(scenario)
    path = Path(path)
    if path.suffix.lower() != ".json":
        raise ScenarioError(f"scenario files must end in .json, got {str(path)!r}")
    text = scenario_to_json(scenario)
    return write_text_atomic(path, text, make_parents=False)


def read_scenario_file(path: str | os.PathLike[str], *, validate: bool = True) -> Scenario:
    """Load one JSON scenario file; every error message starts with the file name."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scenario file {str(path)!r} does not exist")
    size = path.stat().st_size
    if size > MAX_SCENARIO_FILE_BYTES:
        raise ScenarioError(
            f"scenario file {path.name!r}: {size} bytes is larger than the "
            f"{MAX_SCENARIO_FILE_BYTES} bytes allowed"
        )
    raw = path.read_bytes()
    try:
        data = parse_scenario_json(_decode(raw))
        return scenario_from_dict(data, default_name=path.stem, validate=validate)
    except ScenarioError as exc:
        raise ScenarioError(f"scenario file {path.name!r}: {exc}") from None


@cache
def builtin_scenario(name: str) -> Scenario:
    """Load (and validate) a built-in scenario by name; results are cached (frozen objects)."""
    try:
        return scenario_from_dict(json.loads(builtin_text(name)))
    except ScenarioError as exc:
        if name not in BUILTIN_SCENARIOS:
            raise
        raise ScenarioError(f"built-in scenario {name!r}: {exc}") from None


def _procedural_from_spec(spec: str) -> Scenario:
    parts = spec[len(PROCEDURAL_PREFIX) :].split(":")
    try:
        n_vehicles, n_obstacles, seed = (int(p) for p in parts)
    except ValueError:
        raise ScenarioError(
            f"procedural scenario spec {spec!r} must be 'procedural:N_VEHICLES:N_OBSTACLES:SEED' "
            "with integers, e.g. 'procedural:4:10:0'"
        ) from None
    try:
        return procedural_scenario(n_vehicles, n_obstacles, seed)
    except ValueError as exc:
        raise ScenarioError(f"procedural scenario spec {spec!r}: {exc}") from None


def load_scenario(source: str | os.PathLike[str] | Scenario, *, validate: bool = True) -> Scenario:
    """A scenario from a built-in name, a JSON path, a ``Scenario`` or a procedural spec.

    ``validate=False`` skips the geometric checks (use it to build deliberately broken
    problems, e.g. a start in collision).
    """
    if isinstance(source, Scenario):
        if not validate:
            return source
        return validate_scenario(source)
    if isinstance(source, str) and source in BUILTIN_SCENARIOS:
        return builtin_scenario(source)
    if isinstance(source, str) and source.startswith(PROCEDURAL_PREFIX):
        return _procedural_from_spec(source)
    if not isinstance(source, str | os.PathLike):
        raise ScenarioError(
            "scenario must be a built-in name, a path to a .json file or a Scenario, got "
            f"{type(source).__name__}"
        )
    path = Path(source)
    if path.is_file() or path.suffix.lower() == ".json" or len(path.parts) > 1:
        return read_scenario_file(path, validate=validate)
    raise ScenarioError(
        f"unknown scenario {str(source)!r}: not a built-in ({', '.join(BUILTIN_SCENARIOS)}), "
        "not an existing .json file, and not 'procedural:N_VEHICLES:N_OBSTACLES:SEED'"
    )


register_writers(to_dict=scenario_to_dict, save=save_scenario)
