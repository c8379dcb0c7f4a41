"""An SB3 model in the evaluation: its observation settings reach the env, workers agree."""

from __future__ import annotations

from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

from agents.evaluation import EvaluationConfig, PolicyEntry, resolve_scenario, run_evaluation  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture
def model_zip(tiny_model_zip: Path) -> Path:
    """The shared tiny PPO model (``tests/conftest.py``)."""
    return tiny_model_zip


def test_sb3_model_evaluates_identically_with_one_and_two_workers(
    model_zip: Path, tmp_path: Path
) -> None:
    groups = (resolve_scenario("narrow_passage"), resolve_scenario("procedural:2:cars=3"))
    entries = (PolicyEntry(f"ppo={model_zip}"),)
    runs = [
        run_evaluation(
            groups,
            entries,
            EvaluationConfig(episodes=2, seed=1, workers=w, progress=False, env={"max_steps": 60}),
            tmp_path / str(w),
        )
        for w in (1, 2)
    ]
    one, two = ([m.deterministic_dict() for m in r.episodes] for r in runs)
    assert one == two and len(one) == 4
    assert {m["policy"] for m in one} == {"ppo:tiny"}
    assert all(m["steps"] <= 60 and m["decisions"] == m["steps"] for m in one)
