"""The frozen held-out procedural maps: they load, validate, and are not training maps."""

from __future__ import annotations

import json

import pytest

from agents.cli import main
from agents.evaluation.heldout import (
    HELDOUT_COUNT,
    HELDOUT_SETS,
    heldout_path,
    load_heldout,
)
from agents.evaluation.scenarios import resolve_scenario
from dsbp_env.scenarios.io import scenario_to_dict
from dsbp_env.scenarios.validation import validate_scenario


def _key(scenario) -> str:
    d = scenario_to_dict(scenario)
    return json.dumps({k: d[k] for k in ("bounds", "obstacles", "vehicles")}, sort_keys=True)


@pytest.mark.parametrize("name", sorted(HELDOUT_SETS))
def test_set_loads_validates_and_has_distinct_maps(name: str) -> None:
    scenarios = load_heldout(name)
    assert len(scenarios) == HELDOUT_COUNT
    assert all(s.n_vehicles == HELDOUT_SETS[name] for s in scenarios)
    for s in scenarios:
        validate_scenario(s)
    assert len({_key(s) for s in scenarios}) == HELDOUT_COUNT
    assert heldout_path(name).stat().st_size < 400_000


@pytest.mark.parametrize("name", sorted(HELDOUT_SETS))
def test_maps_differ_from_the_training_and_procedural_set_maps(name: str) -> None:
    """Not one of the maps the ``procedural`` training envs draw for training seeds 0..2
    (first 30 episodes each), nor of the ``procedural:N`` evaluation seeds 0..99."""
    import dsbp_env
    from dsbp_env.scenarios.procedural import procedural_scenario

    cars = HELDOUT_SETS[name]
    held = {_key(s) for s in load_heldout(name)}
    env = dsbp_env.parallel_env("procedural", n_vehicles=cars, n_obstacles=10, max_steps=5)
    for seed in range(3):
        env.reset(seed=seed)
        for _ in range(30):
            assert _key(env.scenario) not in held
            env.reset()
    for seed in range(0, 100, 7):
        assert _key(procedural_scenario(cars, 10, seed)) not in held


def test_evaluate_resolves_a_set_by_name() -> None:
    group = resolve_scenario("heldout4")
    assert group.name == "heldout4" and group.n_cars == (4,) * HELDOUT_COUNT


def test_write_refuses_to_overwrite_a_frozen_set(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["heldout", "write", "heldout2", "heldout4"]) == 2
    assert "frozen" in capsys.readouterr().err
    with pytest.raises(ValueError, match="unknown held-out map set 'heldout5'"):
        heldout_path("heldout5")


def test_write_refuses_before_it_writes_any_set(
    tmp_path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("agents.evaluation.heldout.HELDOUT_DIR", tmp_path)
    (tmp_path / "heldout4.json").write_text("{}")
    assert main(["heldout", "write", "heldout2", "heldout4"]) == 2
    assert "heldout4.json exists: held-out maps are frozen" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["heldout4.json"]
