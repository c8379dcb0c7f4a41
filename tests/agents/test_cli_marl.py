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
        "agents.marl.rllib_ppo",  # points there even without RLlib installed
    ],
)
@pytest.mark.filterwarnings("ignore:.*found in sys.modules:RuntimeWarning")  # re-run in-process
def test_the_old_module_commands_point_to_dsbp(module: str) -> None:
    import runpy

    with pytest.raises(SystemExit) as exc:  # what ``python -m MODULE`` runs
        runpy.run_module(module, run_name="__main__")
    assert str(exc.value.code).startswith(f"python -m {module} moved: use `dsbp ")


# ------------------------------------------------- the wiring, with the libraries stubbed
class _Experiment:
    total_frames, total_time, n_iters_performed, folder_name = 640, 3.0, 2, "run/exp"

    def run(self) -> None:
        self.ran = True


def _no_extras(monkeypatch: pytest.MonkeyPatch, modules: dict | None = None) -> list:
    """Stub ``require`` of the marl commands: ``modules[name]`` or a do-nothing module."""
    import types

    asked = []

    def require(module: str, extra: str, *, what: str | None = None) -> object:
        asked.append((module, extra))
        stub = types.SimpleNamespace(set_num_threads=lambda n: None)
        return (modules or {}).get(module, stub)

    monkeypatch.setattr("agents.cli.marl.require", require)
    return asked


def test_marl_train_trains_resumes_and_exports(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from agents.marl import train_vector

    asked = _no_extras(monkeypatch)
    calls = []
    monkeypatch.setattr(train_vector.VectorRunConfig, "n_cars", property(lambda self: 4))
    monkeypatch.setattr(
        train_vector, "train", lambda *a, **k: calls.append(("train", a, k)) or _Experiment()
    )
    monkeypatch.setattr(
        train_vector, "export", lambda out, target: calls.append(("export", out, target)) or target
    )
    base = ["marl", "train", "--config", str(CONFIG), "--out", str(tmp_path / "r")]
    code, out, _ = _run(capsys, [*base, "--seed", "3", "--frames", "6400", "--resume"])
    assert code == 0 and out == "trained 640 frames (2560 samples) in 3 s; results in run/exp\n"
    (_, (cfg, folder, seed), kwargs), *_ = calls
    assert (cfg.frames, folder, seed, kwargs) == (6400, tmp_path / "r", 3, {"resume": True})
    assert ("benchmarl", "marl") in asked and ("torch", "marl") in asked
    code, out, _ = _run(capsys, [*base, "--export", str(tmp_path / "m.npz")])
    assert code == 0 and calls[-1] == ("export", tmp_path / "r", tmp_path / "m.npz")


def test_marl_train_names_the_flags_of_a_busy_run_folder(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from agents.marl import train_vector

    _no_extras(monkeypatch)

    def busy(*args: object, **kwargs: object) -> None:
        raise train_vector.RunFolderError("r already holds a run; resume it")

    monkeypatch.setattr(train_vector, "train", busy)
    code, _, err = _run(capsys, ["marl", "train", "--config", str(CONFIG), "--out", "r"])
    assert code == EXIT_BAD_INPUT
    assert _one_line(err).endswith(
        "r already holds a run; resume it (--resume continues a run; --out names another folder)"
    )


def test_marl_benchmarl_passes_its_settings(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from agents.marl import benchmarl_run

    _no_extras(monkeypatch)
    seen = []
    monkeypatch.setattr(
        benchmarl_run, "build_experiment", lambda s: seen.append(s) or _Experiment()
    )
    argv = ["marl", "benchmarl", "--algo", "ippo", "--frames", "640", "--seed", "2"]
    argv += ["--env", "max_steps=100", "--set", "lr=0.001", "--set", "loggers=[]"]
    code, out, _ = _run(capsys, argv)
    assert code == 0 and out == "trained 640 frames in 2 iterations; results in run/exp\n"
    assert seen == [
        benchmarl_run.RunSettings(
            algo="ippo",
            frames=640,
            seed=2,
            env=(("max_steps", 100),),
            experiment=(("lr", 0.001), ("loggers", [])),
        )
    ]


def test_marl_rllib_builds_the_config_and_trains_on_ray(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import types

    calls = []
    rllib = types.SimpleNamespace(
        make_env=lambda env: (
            calls.append(("make_env", env)) or types.SimpleNamespace(close=lambda: None)
        ),
        ppo_config=lambda env, **kw: calls.append(("ppo_config", env, kw)) or "CONFIG",
        train_on_ray=lambda config, n, **kw: calls.append(("train_on_ray", config, n, kw)),
    )
    _no_extras(monkeypatch, {"agents.marl.rllib_ppo": rllib})
    argv = ["marl", "rllib", "--scenario", "merge", "--iterations", "3", "--max-steps", "50"]
    argv += ["--num-env-runners", "2", "--train-batch", "800", "--address", "auto"]
    code, _, _ = _run(capsys, argv)
    assert code == 0
    env = {"scenario": "merge", "max_steps": 50}
    assert calls[0] == ("make_env", env)
    assert calls[1] == (
        "ppo_config",
        env,
        {
            "num_env_runners": 2,
            "seed": 0,
            "train_batch_size": 800,
            "minibatch_size": 256,
            "num_epochs": 5,
        },
    )
    assert calls[2][:3] == ("train_on_ray", "CONFIG", 3)
    assert calls[2][3]["address"] == "auto" and calls[2][3]["checkpoint_dir"] is None
