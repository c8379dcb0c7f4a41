"""``dsbp marl ...`` and ``dsbp heldout ...``: parsing, --help, a missing extra exits 2
naming the extra, bad input exits 2 with one line and no traceback."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from agents.cli import EXIT_BAD_INPUT, build_parser, main
from agents.cli.marl import key_value_pairs

CONFIG = Path(__file__).resolve().parents[2] / "agents" / "marl" / "configs" / "mappo_4car.json"


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    "argv",
    [
        ["marl"],
        ["marl", "train"],
        ["marl", "benchmarl"],
        ["marl", "rllib"],
        ["marl", "curves"],
        ["heldout"],
        ["heldout", "list"],
        ["heldout", "write"],
    ],
)
def test_help_works(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, [*argv, "--help"])
    assert code == 0
    assert out.startswith("usage: dsbp " + " ".join(argv))


def test_the_subcommands_parse_into_their_settings() -> None:
    parser = build_parser()
    args = parser.parse_args(
        ["marl", "train", "--config", "c.json", "--out", "r", "--resume", "--frames", "3200"]
    )
    assert (args.marl_command, args.config, args.out, args.resume, args.frames) == (
        "train",
        "c.json",
        "r",
        True,
        3200,
    )
    args = parser.parse_args(
        ["marl", "benchmarl", "--algo", "masac", "--env", "max_steps=100", "--set", "lr=0.001"]
    )
    assert (args.algo, args.env, args.set, args.frames) == (
        "masac",
        ["max_steps=100"],
        ["lr=0.001"],
        1_000_000,
    )
    args = parser.parse_args(["marl", "rllib", "--num-env-runners", "0", "--max-steps", "50"])
    assert (args.num_env_runners, args.max_steps, args.iterations, args.address) == (
        0,
        50,
        20,
        None,
    )
    args = parser.parse_args(["heldout", "write", "heldout2", "heldout8"])
    assert args.names == ["heldout2", "heldout8"]


def test_key_value_pairs_read_json_values() -> None:
    assert key_value_pairs(["max_steps=300", "name=x", "flag=true"], "--env") == (
        ("max_steps", 300),
        ("name", "x"),
        ("flag", True),
    )
    with pytest.raises(ValueError, match="--env 'max_steps': use KEY=VALUE"):
        key_value_pairs(["max_steps"], "--env")


@pytest.mark.parametrize(
    ("argv", "module", "extra"),
    [
        (["marl", "train", "--config", str(CONFIG), "--out", "never"], "benchmarl", "marl"),
        (["marl", "benchmarl", "--frames", "10", "--out", "never"], "benchmarl", "marl"),
        (["marl", "rllib", "--iterations", "1"], "ray", "rllib"),
    ],
)
def test_a_missing_extra_exits_2_naming_it(
    argv: list[str],
    module: str,
    extra: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, module, None)  # `import MODULE` raises ImportError
    code, _, err = _run(capsys, argv)
    assert code == EXIT_BAD_INPUT
    line = _one_line(err)
    assert line.startswith(f"dsbp marl {argv[1]}: error:")
    assert f"pip install 'dsbp[{extra}]'" in line
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["marl", "train", "--out", "r"], "the following arguments are required: --config"),
        (["marl", "train", "--config", "missing.json", "--out", "r"], "'missing.json'"),
        (["marl", "train", "--config", "c.json", "--out", "r", "--frames", "0"], "--frames"),
        (["marl", "benchmarl", "--algo", "qmix"], "argument --algo: invalid choice: 'qmix'"),
        (["marl", "benchmarl", "--env", "max_steps"], "--env 'max_steps': use KEY=VALUE"),
        (["marl", "rllib", "--iterations", "0"], "argument --iterations: must be an integer"),
        (["marl", "rllib", "--num-env-runners", "-1"], "argument --num-env-runners"),
        (["marl", "curves", "--out", "c.png", "mappo"], "'mappo': use LABEL=PATH"),
        (["marl", "curves", "--out", "c.png", "a=missing.csv"], "missing.csv"),
        (["heldout", "write", "heldout5"], "unknown held-out map set 'heldout5'"),
        (["heldout", "write", "heldout4"], "heldout4.json exists: held-out maps are frozen"),
        (["heldout"], "the following arguments are required: ACTION"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    argv: list[str],
    needle: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, argv)
    assert code == EXIT_BAD_INPUT
    assert needle in _one_line(err)
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(
    ("values", "needle"),
    [
        ({"algo": "mappo", "learning_rate": 0.1}, "c.json: unknown key(s) ['learning_rate']"),
        ({"num_cells": 5}, "VectorRunConfig.num_cells must be a tuple of layer widths, got 5"),
        ({"num_cells": [64, 0]}, "VectorRunConfig.num_cells[1] must be an int >= 1, got 0"),
        ({"lr": "fast"}, "VectorRunConfig.lr must be a number, got 'fast'"),
        ({"gamma": 1.5}, "VectorRunConfig.gamma must be finite, in [0, 1], got 1.5"),
        ({"env": [1]}, "VectorRunConfig.env must be a dict of EnvConfig keys"),
        ({"checkpoint_every": 100}, "must be a multiple of frames_per_batch"),
    ],
)
def test_a_bad_config_value_is_named(
    values: dict, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "c.json"
    config.write_text(json.dumps(values))
    code, _, err = _run(capsys, ["marl", "train", "--config", str(config), "--out", "r"])
    assert code == EXIT_BAD_INPUT
    assert needle in _one_line(err)


def test_a_file_that_is_no_curve_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    code, _, err = _run(capsys, ["marl", "curves", "--out", str(tmp_path / "c.png"), f"x={other}"])
    assert code == EXIT_BAD_INPUT
    assert "other.csv: neither a curve.csv nor a monitor CSV" in _one_line(err)
    assert not (tmp_path / "c.png").exists()


def test_heldout_list_names_every_set(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, ["heldout", "list"])
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == ["heldout2", "heldout4", "heldout8"]
    assert all(line.endswith("100 scenarios") for line in out.splitlines())


@pytest.mark.parametrize(
    "module",
    [
        "agents.marl.train_vector",
        "agents.marl.benchmarl_run",
        "agents.evaluation.heldout",
        "agents.figures.marl_curves",
        "agents.figures.learning_curves",
        "agents.rl.rollout",
    ],
)
def test_the_old_module_commands_point_to_dsbp(module: str) -> None:
    import subprocess

    proc = subprocess.run(
        [sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 1
    assert f"python -m {module} moved: use `dsbp " in proc.stderr
