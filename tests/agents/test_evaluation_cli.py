"""``dsbp evaluate``: bad input (exit 2, the message names the thing), outputs, --json."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from agents.cli import main
from agents.evaluation.scenarios import parse_procedural_set, resolve_scenario


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["evaluate", "--no-progress", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--policy", "ppo=no/such/model.zip"], "model file not found: no/such/model.zip"),
        (["--policy", "teleport"], "unknown policy 'teleport'"),
        (
            ["--policy", "naive", "--episodes", "0"],
            "argument --episodes: must be an integer in [1, 1000000000], got 0",
        ),
        (
            ["--policy", "naive", "--workers", "0"],
            "argument --workers: must be an integer in [1, 4096], got 0",
        ),
        (["--policy", "naive", "--scenario", "atlantis"], "unknown scenario 'atlantis'"),
        (["--policy", "naive", "--scenario", "procedural:x"], "integer N"),
        (["--policy", "naive", "--scenario", "procedural:3:trees=2"], "bad option 'trees=2'"),
        (["--policy", "naive", "--policy", "naive"], "policy 'naive' is given twice"),
        (["--policy", "naive", "--scenario", "narrow_passage"], "'narrow_passage' is given twice"),
        (["--policy", "naive", "--env", "gravity=2"], "unknown EnvConfig key 'gravity'"),
        (["--policy", "naive", "--env", "start_jitter_xy=-1"], "start_jitter_xy must be finite"),
    ],
)
def test_bad_input_exits_2_naming_the_problem(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], needle: str
) -> None:
    code, out, err = _run(
        capsys, "--scenario", "narrow_passage", *argv, "--out", str(tmp_path / "e")
    )
    assert code == 2, (out, err)
    assert needle in err
    assert not (tmp_path / "e" / "summary.csv").exists()


def test_model_with_other_spaces_is_rejected(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    import gymnasium
    from stable_baselines3 import PPO

    model = PPO(
        "MlpPolicy",
        gymnasium.make("Pendulum-v1"),
        n_steps=16,
        batch_size=16,
        policy_kwargs={"net_arch": [8]},
        seed=0,
        device="cpu",
    )
    path = tmp_path / "pendulum.zip"
    model.save(path)
    code, _, err = _run(
        capsys,
        "--scenario",
        "narrow_passage",
        "--policy",
        f"ppo={path}",
        "--out",
        str(tmp_path / "e"),
    )
    assert code == 2
    assert str(path) in err and "expects observations of shape (3,)" in err
    assert "narrow_passage" in err


def test_outputs_and_json_agree(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "eval"
    code, stdout, _ = _run(
        capsys,
        "--scenario",
        "narrow_passage",
        "--scenario",
        "procedural:2:cars=3:obstacles=4",
        "--policy",
        "naive",
        "--policy",
        "random",
        "--episodes",
        "2",
        "--seed",
        "5",
        "--json",
        "--out",
        str(out),
    )
    assert code == 0
    doc = json.loads(stdout)
    assert doc == json.loads((out / "summary.json").read_text())
    rows = {(r["scenario"], r["policy"]): r for r in doc["rows"]}
    assert set(rows) == {
        (s, p) for s in ("narrow_passage", "procedural2_c3_o4") for p in ("naive", "random")
    }
    naive = rows[("narrow_passage", "naive")]
    assert naive["episodes"] == 2 and naive["success_rate"] == 0.0
    assert naive["crash_vehicle_rate"] == 1.0 and naive["min_separation_m"] == 0.0
    proc = rows[("procedural2_c3_o4", "random")]
    assert proc["n_scenarios"] == 2 and proc["episodes"] == 2 and proc["cars"] == "3"
    for r in doc["rows"]:
        total = sum(
            r[k]
            for k in (
                "car_success_rate",
                "crash_obstacle_rate",
                "crash_vehicle_rate",
                "crash_boundary_rate",
                "timeout_rate",
            )
        )
        assert total == pytest.approx(1.0)
    with open(out / "summary.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 4 and float(table[0]["crash_vehicle_rate"]) == 1.0
    md = (out / "summary.md").read_text()
    assert md.count("| narrow_passage |") == 2 and "dsbp evaluate" in md
    records = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 2 * 2 * 2
    assert {
        (r["scenario_index"], r["scenario"]) for r in records if r["group"] == "procedural2_c3_o4"
    } == {(0, "procedural_v3_o4_s0"), (1, "procedural_v3_o4_s1")}
    for name in ("success_rate.png", "outcomes.png", "makespan.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert doc["meta"]["seed"] == 5 and doc["meta"]["policies"] == ["naive", "random"]


def test_procedural_sets() -> None:
    assert parse_procedural_set("procedural:4:10:0") is None  # one scenario
    assert parse_procedural_set("narrow_passage") is None
    n, opt = parse_procedural_set("procedural:3:seed=7:cars=4")
    assert (n, opt) == (3, {"cars": 4, "obstacles": 10, "seed": 7})
    group = resolve_scenario("procedural:3:seed=7:cars=4")
    assert group.name == "procedural3_c4_o10_s7" and group.n_cars == (4, 4, 4)
    assert len({s.name for s in group.scenarios}) == 3
    single = resolve_scenario("procedural:2:3:1")
    assert len(single.scenarios) == 1 and single.scenarios[0].n_vehicles == 2


def test_env_options_reach_every_env(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, stdout, _ = _run(
        capsys,
        "--scenario",
        "narrow_passage",
        "--policy",
        "naive",
        "--episodes",
        "3",
        "--env",
        "start_jitter_xy=1.5",
        "--env",
        "max_steps=40",
        "--json",
        "--out",
        str(tmp_path),
    )
    assert code == 0
    doc = json.loads(stdout)
    assert doc["meta"]["env"] == {"start_jitter_xy": 1.5, "max_steps": 40}
    records = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert all(r["steps"] <= 40 for r in records)
    assert len({tuple(r["path_length_m"]) for r in records}) == 3  # the starts differ


def _named_scenario(tmp_path: Path, name: str, file: str = "s.json") -> Path:
    doc = json.loads(
        (
            Path(__file__).parents[2] / "dsbp_env" / "scenarios" / "data" / "open_field.json"
        ).read_text()
    )
    path = tmp_path / file
    path.write_text(json.dumps({**doc, "name": name}))
    return path


@pytest.mark.parametrize("name", ["left|right", "two\nlines", "a\\|b"])
def test_summary_table_survives_any_scenario_name(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, name: str
) -> None:
    path = _named_scenario(tmp_path, name)
    code, out, err = _run(
        capsys,
        "--scenario",
        str(path),
        "--policy",
        "naive",
        "--episodes",
        "1",
        "--max-steps",
        "3",
        "--no-figures",
        "--out",
        str(tmp_path / "e"),
    )
    assert code == 0, err
    for text in (out, (tmp_path / "e" / "summary.md").read_text()):
        rows = [line for line in text.splitlines() if line.startswith("| ")]
        assert len(rows) == 2  # the header and one row: no line break inside a cell
        cells = [c for c in re.split(r"(?<!\\)\|", rows[1].replace("\\\\", ""))[1:-1]]
        assert len(cells) == 13 and cells[1].strip() == "naive"


def test_huge_names_are_cut_in_messages(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    name = "n" * 1_000_000
    a, b = _named_scenario(tmp_path, name, "a.json"), _named_scenario(tmp_path, name, "b.json")
    code, _, err = _run(
        capsys,
        "--scenario",
        str(a),
        "--scenario",
        str(b),
        "--policy",
        "naive",
        "--out",
        str(tmp_path / "e"),
    )
    assert code == 2
    assert len(err) < 2000 and len(err.splitlines()) == 1
    assert "is given twice" in err and "(1000000 characters)" in err
