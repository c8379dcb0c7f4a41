"""A reduced integrator study: CSV columns, the stability claims, report files, CLI."""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import pytest

from agents.cli import integrators as integrator_cli
from dsbp_env._util.atomic_io import atomic_path
from dsbp_env.studies.integrator_report import write_integrator_report
from dsbp_env.studies.integrator_study import (
    CSV_COLUMNS,
    IntegratorStudyConfig,
    IntegratorStudyResult,
    run_integrator_study,
)

STEPS = (0.01, 0.1, 0.25, 0.3, 0.4, 0.5)


@pytest.fixture(scope="module")
def study() -> IntegratorStudyResult:
    lines: list[str] = []
    result = run_integrator_study(IntegratorStudyConfig.quick(steps=STEPS), progress=lines.append)
    assert len(lines) == 9 and all(m in "".join(lines) for m in result.config.methods)
    return result


@pytest.fixture(scope="module")
def written(study: IntegratorStudyResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("integrators")
    write_integrator_report(study, out)
    return out


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "integrators.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_csv_columns_and_rows(written: Path, study: IntegratorStudyResult) -> None:
    rows = _rows(written)
    assert list(rows[0]) == list(CSV_COLUMNS)
    assert {"method", "h", "error", "time_s", "stable"} <= set(rows[0])
    assert len(rows) == len(study.config.methods) * len(STEPS) + 1  # + the adaptive row
    for r in rows:
        assert r["stable"] in ("true", "false")
        assert float(r["time_s"]) > 0
        if r["stable"] == "true":
            assert math.isfinite(float(r["error"]))


def test_stability_claims(study: IntegratorStudyResult) -> None:
    stable = {(r.method, r.h): r.stable for r in study.rows}
    assert not stable[("euler", 0.3)]
    assert stable[("rk4", 0.25)] and stable[("rk4", 0.3)]
    assert stable[("backward_euler", 0.5)] and stable[("trapezoidal", 0.5)]
    # the paper: Euler forward, RK3 and AB4 unstable at large steps
    assert not stable[("rk3", 0.3)] and not stable[("ab4", 0.1)]
    # every measured verdict agrees with the linear stability theory
    assert all(r.stable == r.linear_stable for r in study.rows)
    assert study.stability_limits["euler"] == pytest.approx(0.2073, abs=1e-3)
    assert math.isinf(study.stability_limits["trapezoidal"])


def test_accuracy_ordering(study: IntegratorStudyResult) -> None:
    err = {m: study.row(m, 0.01).error for m in study.config.methods}
    assert err["rk6"] < err["rk4"] < err["rk3"] < err["trapezoidal"] < err["euler"]
    assert err["rk4"] < 1e-6 and 0.05 < err["euler"] < 1.0
    assert study.adaptive.stable and study.adaptive.error < 1e-4


def test_markdown_and_figure(written: Path, study: IntegratorStudyResult) -> None:
    md = (written / "integrators.md").read_text()
    assert "| Method |" in md and "Runge-Kutta 4" in md
    assert "-6.85 ± 4.38i" in md  # eigenvalues of the linearised lateral dynamics
    assert "confirms the paper's claim" in md and "h_max" in md
    png = written / "yaw_rate_stability.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size < 300_000
    assert not list(written.glob(".*"))  # no temporary files left behind


def test_atomic_write_leaves_target_untouched(tmp_path: Path) -> None:
    target = tmp_path / "keep.txt"
    target.write_text("old")

    def broken(tmp: Path) -> None:
        tmp.write_text("half")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"), atomic_path(target) as tmp:
        broken(tmp)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="unknown integrator-study setting"):
        IntegratorStudyConfig.from_dict({"step": [0.1]})
    with pytest.raises(ValueError, match="steps must be step sizes"):
        IntegratorStudyConfig(steps=(0.0,))
    with pytest.raises(ValueError, match=r"methods\[0\] must be one of .*got .rk5."):
        IntegratorStudyConfig(methods=("rk5",))
    with pytest.raises(ValueError, match="repeats must be an int"):
        IntegratorStudyConfig(repeats=0)


def test_cli_quick(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser(prog="dsbp")
    integrator_cli.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(
        ["integrators", "--out", str(tmp_path / "res"), "--quick", "--horizon", "2"]
    )
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "[8/8] ab4" in out and "wrote" in out
    for name in ("integrators.csv", "integrators.md", "yaw_rate_stability.png"):
        assert (tmp_path / "res" / name).is_file()
