"""Fuzzing scenario files and env configs: every bad input is one ScenarioError / ConfigError.

Each property asserts that an input either loads or raises exactly the domain error of its
kind, with a one-line message that names the field, and that no example takes more than the
hypothesis deadline. The example budgets keep the whole module at about 30 s on 2 cores.
"""

from __future__ import annotations

import copy
import json
import math
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dsbp_env
from dsbp_env.envs.config import EnvConfig
from dsbp_env.errors import ConfigError, ScenarioError
from dsbp_env.scenarios.io import load_scenario, scenario_from_dict, scenario_to_dict
from dsbp_env.vehicle.params import VehicleParams

COUNTS: Counter[str] = Counter()  # examples run per property, and how many were rejected
BASE = scenario_to_dict(dsbp_env.load_scenario("slalom"))
FUZZ = settings(
    deadline=5000,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

numbers = st.one_of(
    st.integers(-(10**400), 10**400),
    st.integers(-(10**7), 10**7),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e3, 1e3),
    st.sampled_from([0, -0.0, 1e-320, 1e308, -1e308, 1e6, 1e6 + 1]),
)
scalars = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=20))
json_values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)


def _check_message(exc: Exception, *names: str) -> None:
    msg = str(exc)
    assert msg and "\n" not in msg and len(msg) < 2000, msg[:300]
    if names:
        assert any(n in msg for n in names), (names, msg[:300])


def _paths(doc: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys / indices) into a JSON document."""
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


PATHS = [p for p in _paths(BASE) if p]


def _set(doc: Any, path: tuple, value: Any) -> Any:
    doc = copy.deepcopy(doc)
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return doc


def _stem(path: tuple) -> str:
    """The top-level field a message must name: 'vehicles' -> 'vehicle', 'bounds' -> 'bound'."""
    return str(path[0]).rstrip("s")


@settings(FUZZ, max_examples=400)
@given(st.sampled_from(PATHS), json_values)
def test_fuzz_scenario_fields(path: tuple, value: Any) -> None:
    COUNTS["scenario fields"] += 1
    try:
        scenario_from_dict(_set(BASE, path, value))
    except ScenarioError as exc:
        COUNTS["scenario fields rejected"] += 1
        _check_message(exc, _stem(path), "scenario")


@settings(FUZZ, max_examples=150)
@given(json_values)
def test_fuzz_whole_documents(doc: Any) -> None:
    COUNTS["documents"] += 1
    try:
        scenario_from_dict(doc)
    except ScenarioError as exc:
        COUNTS["documents rejected"] += 1
        _check_message(exc)


@settings(FUZZ, max_examples=250)
@given(
    st.one_of(
        st.binary(max_size=300),
        st.tuples(st.integers(0, 2000), st.integers(0, 20), st.text(max_size=10)).map(
            lambda t: (lambda s: (s[: t[0]] + t[2] + s[t[0] + t[1] :]).encode("utf-8"))(
                json.dumps(BASE)
            )
        ),
        st.sampled_from(["utf-16", "latin-1", "utf-32"]).map(
            lambda enc: json.dumps({**BASE, "name": "ñ"}, ensure_ascii=False).encode(enc)
        ),
        st.integers(1, 3000).map(lambda n: ("[" * n + "]" * n).encode()),
        st.integers(300, 6000).map(lambda n: ('{"name": ' + "7" * n + "}").encode()),
    )
)
def test_fuzz_scenario_files(raw: bytes) -> None:
    COUNTS["files"] += 1
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.json"
        path.write_bytes(raw)
        try:
            load_scenario(path)
        except ScenarioError as exc:
            COUNTS["files rejected"] += 1
            _check_message(exc, "scenario file 'fuzz.json'")
            assert str(exc).startswith("scenario file 'fuzz.json': ")


@settings(FUZZ, max_examples=150)
@given(
    st.integers(0, len(BASE["vehicles"]) - 1),
    st.floats(-40, 40),
    st.floats(-40, 40),
    st.floats(-4, 4),
    st.sampled_from([0.0, 1.0, 10.0, 60.0]),
    st.booleans(),
)
def test_fuzz_a_start_that_validates_does_not_crash_at_rest(
    k: int, dx: float, dy: float, dtheta: float, shrink: float, snap: bool
) -> None:
    """The validator and the env agree: an accepted start is not a crash (car held at rest).

    With ``snap`` the car's rear edge is put exactly on the left boundary (plus ``dx`` mm).
    """
    COUNTS["starts"] += 1
    doc = copy.deepcopy(BASE)
    x, y, th = doc["vehicles"][k]["start"]
    if snap:
        x, th, dx, dtheta = doc["bounds"][0] + shrink + 2.25, 0.0, round(dx) * 1e-3, 0.0
    doc["vehicles"][k]["start"] = [x + dx, y + dy, th + dtheta]
    x0, y0, x1, y1 = doc["bounds"]
    doc["bounds"] = [x0 + shrink, y0, x1, y1]
    try:
        sc = scenario_from_dict(doc)
    except ScenarioError as exc:
        COUNTS["starts rejected"] += 1
        _check_message(exc, "vehicle", "bound")
        return
    env = dsbp_env.parallel_env(sc, start_speed="zero", action_type="physical")
    env.reset(seed=0)
    *_, infos = env.step({a: np.zeros(2, dtype=np.float32) for a in env.agents})
    assert all(info["collision"] == 0 for info in infos.values()), infos


CONFIG_KEYS = [*EnvConfig().to_dict(), "substeps", "lidar_beam"]


@settings(FUZZ, max_examples=300)
@given(st.dictionaries(st.sampled_from(CONFIG_KEYS), json_values, min_size=1, max_size=3))
def test_fuzz_env_configs(changes: dict[str, Any]) -> None:
    COUNTS["configs"] += 1
    try:
        EnvConfig.from_dict(changes)
    except ConfigError as exc:
        COUNTS["configs rejected"] += 1
        _check_message(exc, *(str(k) for k in changes))


PARAM_KEYS = list(VehicleParams().to_dict())


@settings(FUZZ, max_examples=200)
@given(st.dictionaries(st.sampled_from(PARAM_KEYS), numbers, min_size=1, max_size=2))
def test_fuzz_vehicle_params(changes: dict[str, Any]) -> None:
    COUNTS["params"] += 1
    try:
        VehicleParams.from_dict(changes)
    except ConfigError as exc:
        COUNTS["params rejected"] += 1
        _check_message(exc, *changes)


@settings(FUZZ, max_examples=60, deadline=20_000)
@given(
    st.sampled_from([0.01, 0.025, 0.05, 0.1, 0.25]),
    st.integers(1, 4),
    st.sampled_from(dsbp_env.INTEGRATORS),
    st.sampled_from(["open_field", "slalom", "corridor"]),
    st.floats(0.3, 5.0),
    st.floats(1.0, 60.0),
)
def test_fuzz_env_settings_build_and_run_or_refuse(
    substep: float, k: int, integrator: str, name: str, size: float, max_speed: float
) -> None:
    """Any accepted integrator, substep and car runs without a non-physical state."""
    COUNTS["env settings"] += 1
    base = dsbp_env.load_scenario(name)
    params = VehicleParams(length=max(size, 0.3), width=max(size / 2, 0.2), max_speed=max_speed)
    doc = scenario_to_dict(base)
    for v in doc["vehicles"]:
        v["params"] = {**v.get("params", {}), **params.to_dict()}
        v["speed"] = min(v["speed"], max_speed)
    try:
        sc = scenario_from_dict(doc)
        env = dsbp_env.parallel_env(
            sc,
            substep=substep,
            control_period=substep * k,
            integrator=integrator,
            max_steps=15,
            action_type="physical",
        )
    except (ScenarioError, ConfigError) as exc:
        COUNTS["env settings refused"] += 1
        _check_message(exc)
        return
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    while env.agents:
        _, rewards, *_ = env.step(
            {
                a: env.action_space(a).sample() * 0
                + np.array([rng.uniform(-0.6, 0.6), rng.uniform(0, max_speed)], dtype=np.float32)
                for a in env.agents
            }
        )
        assert all(math.isfinite(r) and abs(r) < 1e4 for r in rewards.values())


def test_zz_report_counts() -> None:
    """Prints the example counts (``pytest -s``); runs last in this module."""
    print("\nfuzz examples:", dict(COUNTS))
