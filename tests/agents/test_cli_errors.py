"""``dsbp`` error mapping: OS errors exit 74, bad input 2, always one line and no traceback."""

from __future__ import annotations

import errno
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from agents.cli import EXIT_BAD_INPUT, EXIT_OS_ERROR, build_parser, main

EVAL = [
    "evaluate",
    "--scenario",
    "open_field",
    "--policy",
    "naive",
    "--max-steps",
    "5",
    "--no-progress",
    "--no-figures",
]


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _commands_writing_to(out: Path) -> list[list[str]]:
    return [
        [
            "scenarios",
            "generate",
            "--vehicles",
            "2",
            "--obstacles",
            "3",
            "--seed",
            "0",
            "--out",
            str(out / "x.json"),
        ],
        ["scenarios", "gallery", "--out", str(out)],
        ["scenarios", "show", "open_field", "--size", "64", "--out", str(out / "x.png")],
        [*EVAL, "--episodes", "1", "--out", str(out)],
        ["plan", "--scenario", "open_field", "--budget", "2", "--out", str(out)],
        ["integrators", "--quick", "--out", str(out)],
    ]


@pytest.mark.parametrize("k", range(6))
def test_out_that_is_a_file_exits_74_with_one_line(
    tmp_path: Path, k: int, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    argv = _commands_writing_to(blocker)[k]
    code, _, err = _run(capsys, argv)
    assert code == EXIT_OS_ERROR, err
    line = _one_line(err)
    assert line.startswith("dsbp ") and str(blocker) in line and "error" in line
    assert blocker.read_text() == "not a folder"


def test_plan_json_prints_nothing_when_its_file_cannot_be_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, out, err = _run(
        capsys,
        ["plan", "--scenario", "open_field", "--budget", "2", "--json", "--out", str(blocker)],
    )
    assert code == EXIT_OS_ERROR
    assert out == ""  # no JSON on stdout followed by an error
    _one_line(err)


def test_name_longer_than_255_bytes_exits_74(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / ("n" * 300 + ".json")
    code, _, err = _run(
        capsys,
        [
            "scenarios",
            "generate",
            "--vehicles",
            "1",
            "--obstacles",
            "0",
            "--seed",
            "0",
            "--out",
            str(out),
        ],
    )
    assert code == EXIT_OS_ERROR
    assert "too long" in _one_line(err)


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores directory permissions")
def test_read_only_folder_exits_74(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        code, _, err = _run(capsys, [*EVAL, "--episodes", "1", "--out", str(folder)])
    finally:
        folder.chmod(0o700)
    assert code == EXIT_OS_ERROR
    assert "ermission denied" in _one_line(err)


def test_permission_error_exits_74(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / "x.json"))

    monkeypatch.setattr("agents.cli.scenarios.save_scenario", refuse)
    code, _, err = _run(
        capsys,
        [
            "scenarios",
            "generate",
            "--vehicles",
            "1",
            "--obstacles",
            "0",
            "--seed",
            "0",
            "--out",
            str(tmp_path / "x.json"),
        ],
    )
    assert code == EXIT_OS_ERROR
    assert _one_line(err).endswith(f"{tmp_path / 'x.json'}: Permission denied")


def test_full_disk_leaves_no_stale_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "e"
    assert _run(capsys, [*EVAL, "--episodes", "2", "--out", str(out)])[0] == 0
    assert (out / "summary.md").is_file()

    def full(path: object, text: str, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr("agents.evaluation.report.write_text_atomic", full)
    code, _, err = _run(capsys, [*EVAL, "--episodes", "3", "--out", str(out)])
    assert code == EXIT_OS_ERROR
    assert "No space left on device" in _one_line(err)
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 3
    assert not list(out.glob("summary.*"))  # no summary of the 2-episode run beside 3 records
    assert not (out / "episodes.csv").exists()


def test_file_size_limit_exits_74(tmp_path: Path) -> None:
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (512, 512))

    out = tmp_path / "big.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "agents.cli",
            "scenarios",
            "generate",
            "--vehicles",
            "4",
            "--obstacles",
            "20",
            "--seed",
            "0",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        preexec_fn=limit,
        timeout=120,
        check=False,
    )
    assert proc.returncode == EXIT_OS_ERROR, proc.stderr
    assert "File too large" in _one_line(proc.stderr)
    assert not out.exists() and not list(tmp_path.iterdir())  # no partial file is left


def test_help_documents_the_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for code in ("  1 ", "  2 ", "  74 ", "  130 "):
        assert code in text
    assert build_parser().epilog is not None and "interrupted" in build_parser().epilog


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (
            ["plan", "--scenario", "open_field", "--dt", "1e-8"],
            "argument --dt: must be a number in [0.001, 10], got 1e-8",
        ),
        (
            ["plan", "--scenario", "open_field", "--seed", "-1"],
            "argument --seed: must be an integer in [0, 4294967295], got -1",
        ),
        (["plan", "--scenario", "open_field", "--budget", "nan"], "argument --budget"),
        (["train", "--out", "m", "--threads", "0"], "argument --threads: must be an integer in [1"),
        (["train", "--out", "m", "--net-arch", "a,b"], "--net-arch must be comma-separated"),
        (["train", "--out", "m", "--env", "{bad"], "--env: not valid JSON"),
        (
            ["train", "--out", "m", "--env", "[1]"],
            "--env: must be a JSON object of keys, got a list",
        ),
        (
            ["evaluate", "--scenario", "open_field", "--policy", "naive", "--seed", "-3"],
            "argument --seed",
        ),
        (
            ["evaluate", "--scenario", "open_field", "--policy", "naive", "--max-steps", "0"],
            "argument --max-steps",
        ),
        (["demo", "--episodes", "0"], "argument --episodes"),
        (
            [
                "scenarios",
                "generate",
                "--vehicles",
                "0",
                "--obstacles",
                "1",
                "--seed",
                "0",
                "--out",
                "x.json",
            ],
            "argument --vehicles",
        ),
        (["scenarios", "show", "open_field", "--size", "0"], "argument --size"),
        (["integrators", "--repeats", "0"], "argument --repeats"),
        (["experiments", "irrt", "--seeds", "0"], "argument --seeds"),
        (["experiments", "scaling", "--max-vehicles", "1000"], "argument --max-vehicles"),
        (["experiments", "benchmark", "--budget", "0"], "argument --budget"),
    ],
)
def test_bad_numbers_and_json_exit_2_naming_the_option(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = _run(capsys, argv)
    assert code == EXIT_BAD_INPUT
    assert needle in _one_line(err)


def test_config_file_that_holds_a_list(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "c.json"
    path.write_text("[1, 2]")
    code, _, err = _run(capsys, ["train", "--out", str(tmp_path / "m"), "--config", str(path)])
    assert code == EXIT_BAD_INPUT
    assert f"--config '{path}': must be a JSON object" in _one_line(err)


def _model_copy(tmp_path: Path) -> Path:
    from agents.policies.registry import MODELS_DIR

    zip_path = tmp_path / "m.zip"
    zip_path.write_bytes((MODELS_DIR / "ppo_2car.zip").read_bytes())
    return zip_path


def test_corrupt_model_json_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    zip_path = _model_copy(tmp_path)
    zip_path.with_suffix(".json").write_text('{"sb3_algo": "PPO",')
    code, _, err = _run(
        capsys, [*EVAL, "--policy", f"sb3={zip_path}", "--out", str(tmp_path / "e")]
    )
    assert code == EXIT_BAD_INPUT
    assert f"model config {zip_path.with_suffix('.json')} is not valid JSON" in _one_line(err)


def test_model_json_without_the_settings_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    zip_path = _model_copy(tmp_path)
    zip_path.with_suffix(".json").write_text(
        json.dumps({"sb3_algo": "PPO", "env_config": {"normalize_observations": True}})
    )
    code, _, err = _run(
        capsys, [*EVAL, "--policy", f"sb3={zip_path}", "--out", str(tmp_path / "e")]
    )
    assert code == EXIT_BAD_INPUT
    assert "does not record ['observations', 'lidar_beams'" in _one_line(err)


def test_model_path_that_is_a_directory_or_a_fifo(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "model.zip"
    folder.mkdir()
    fifo = tmp_path / "fifo.zip"
    os.mkfifo(fifo)
    for path, kind in ((folder, "is a directory"), (fifo, "is not a regular file")):
        code, _, err = _run(
            capsys, [*EVAL, "--policy", f"ppo={path}", "--out", str(tmp_path / "e")]
        )
        assert code == EXIT_BAD_INPUT
        assert f"model path {path} {kind}" in _one_line(err)


def test_the_commands_are_an_explicit_list() -> None:
    from agents import cli

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    names = set(sub.choices)
    assert names == {
        "demo",
        "evaluate",
        "plan",
        "experiments",
        "scenarios",
        "integrators",
        "train",
        "export-npz",
        "rollout",
        "learning-curves",
        "heldout",
        "marl",
    }
    assert all(hasattr(command, "add_parser") for command in cli.COMMANDS)


@pytest.mark.parametrize(
    "argv", [["train", "--out", "m", "--timesteps", "10"], ["export-npz", "m.zip"]]
)
def test_a_missing_extra_names_the_extra_to_install(
    argv: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "torch", None)  # `import torch` raises ImportError
    code, _, err = _run(capsys, argv)
    assert code == EXIT_BAD_INPUT
    assert "install the rl extra (pip install 'dsbp[rl]')" in _one_line(err)


def test_a_type_error_is_a_bug_not_bad_input(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*args: object, **kwargs: object) -> None:
        raise TypeError("a bug")

    monkeypatch.setattr("agents.cli.scenarios.procedural_scenario", broken)
    with pytest.raises(TypeError, match="a bug"):
        main(
            [
                "scenarios",
                "generate",
                "--vehicles",
                "1",
                "--obstacles",
                "0",
                "--seed",
                "0",
                "--out",
                "never.json",
            ]
        )
