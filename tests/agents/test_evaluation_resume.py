"""``dsbp evaluate --resume`` keeps only records made with this run's settings (fingerprints)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.cli import EXIT_BAD_INPUT, main
from agents.evaluation.fingerprint import FINGERPRINT_KEY, differences, load_records
from agents.policies.registry import MODELS_DIR

BASE = ["evaluate", "--policy", "naive", "--episodes", "2", "--no-progress", "--no-figures"]


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main([*BASE, *argv])
    return code, capsys.readouterr().err


def test_resume_without_the_earlier_max_steps_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "x")
    assert _run(capsys, "--scenario", "open_field", "--max-steps", "15", "--out", out)[0] == 0
    before = (tmp_path / "x" / "episodes.jsonl").read_text()
    code, err = _run(capsys, "--scenario", "open_field", "--out", out, "--resume")
    assert code == EXIT_BAD_INPUT
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert (
        "cannot resume" in lines[0]
        and "env max_steps: 15 in the records vs '<not set>'" in lines[0]
    )
    assert (tmp_path / "x" / "episodes.jsonl").read_text() == before  # nothing is lost
    # the same settings resume (nothing to run), and a fresh run starts over
    assert (
        _run(capsys, "--scenario", "open_field", "--max-steps", "15", "--out", out, "--resume")[0]
        == 0
    )
    assert _run(capsys, "--scenario", "open_field", "--out", out)[0] == 0
    records = load_records(tmp_path / "x" / "episodes.jsonl")
    assert all(fp["env"] == {} for _, fp in records) and len(records) == 2


def test_every_record_carries_its_fingerprint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        _run(
            capsys,
            "--scenario",
            "open_field",
            "--env",
            "start_jitter_xy=0.5",
            "--out",
            str(tmp_path),
        )[0]
        == 0
    )
    for line in (tmp_path / "episodes.jsonl").read_text().splitlines():
        fp = json.loads(line)[FINGERPRINT_KEY]
        assert set(fp) == {"package", "env", "env_config", "scenario", "policy"}
        assert fp["env"] == {"start_jitter_xy": 0.5}


def test_edited_scenario_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = json.loads(
        (
            Path(__file__).parents[2] / "dsbp_env" / "scenarios" / "data" / "open_field.json"
        ).read_text()
    )
    path = tmp_path / "field.json"
    path.write_text(json.dumps(doc))
    out = str(tmp_path / "e")
    assert _run(capsys, "--scenario", str(path), "--out", out)[0] == 0
    doc["obstacles"] = doc["obstacles"][:-1]  # same name, other content
    path.write_text(json.dumps(doc))
    code, err = _run(capsys, "--scenario", str(path), "--out", out, "--resume")
    assert code == EXIT_BAD_INPUT and "the scenario content" in err


def test_other_model_file_at_the_same_path_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("torch").set_num_threads(1)
    model = tmp_path / "m.zip"
    for name in ("ppo_2car.zip", "ppo_2car.json"):
        (tmp_path / f"m{Path(name).suffix}").write_bytes((MODELS_DIR / name).read_bytes())
    argv = ["--scenario", "open_field", "--policy", f"sb3={model}", "--out", str(tmp_path / "e")]
    assert _run(capsys, *argv)[0] == 0
    model.write_bytes((MODELS_DIR / "ppo_bc_2car.zip").read_bytes())
    code, err = _run(capsys, *argv, "--resume")
    assert code == EXIT_BAD_INPUT and "the policy (its model file or settings)" in err


def test_records_without_a_fingerprint_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "e"
    assert _run(capsys, "--scenario", "open_field", "--out", str(out))[0] == 0
    path = out / "episodes.jsonl"
    old = [json.loads(line) for line in path.read_text().splitlines()]
    path.write_text(
        "".join(
            json.dumps({k: v for k, v in r.items() if k != FINGERPRINT_KEY}) + "\n" for r in old
        )
    )
    code, err = _run(capsys, "--scenario", "open_field", "--out", str(out), "--resume")
    assert code == EXIT_BAD_INPUT and "no fingerprint" in err


def test_differences_name_every_changed_part() -> None:
    fp = {
        "package": "1",
        "env": {"max_steps": 15},
        "env_config": "a",
        "scenario": "s",
        "policy": "p",
    }
    assert differences(fp, fp) == []
    now = {**fp, "package": "2", "env": {}, "env_config": "b", "scenario": "t", "policy": "q"}
    text = "; ".join(differences(fp, now))
    for part in ("package version 1 vs 2", "env max_steps", "scenario content", "the policy"):
        assert part in text
    assert differences(fp, {**fp, "env_config": "b"}) == [
        "the env settings (the policy's or the defaults)"
    ]
