"""Atomic file output: temp naming, permissions, missing folders, clean-up on errors, figures."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from dsbp_env._util.atomic_io import (
    atomic_path,
    save_figure_atomic,
    write_bytes_atomic,
    write_text_atomic,
)


def _usual_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def test_temp_file_is_hidden_beside_target_with_its_suffix(tmp_path: Path) -> None:
    target = tmp_path / "plot.png"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".plot.")
        assert tmp.suffix == ".png" and not target.exists()
        tmp.write_bytes(b"x")
    assert target.read_bytes() == b"x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.png"]
    assert stat.S_IMODE(target.stat().st_mode) == _usual_mode()


def test_text_and_bytes_are_written_exactly(tmp_path: Path) -> None:
    text = "a,b\r\nπ,2\n"
    path = write_text_atomic(tmp_path / "sub" / "t.csv", text)  # parents made by default
    assert path.read_bytes() == text.encode("utf-8")
    assert write_bytes_atomic(tmp_path / "b.bin", b"\x00\x01").read_bytes() == b"\x00\x01"
    assert stat.S_IMODE(path.stat().st_mode) == _usual_mode()


def test_missing_folder_without_make_parents(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        write_text_atomic(tmp_path / "nope" / "t.txt", "x", make_parents=False)
    assert list(tmp_path.iterdir()) == []


def test_exception_keeps_old_file_and_removes_temp(tmp_path: Path) -> None:
    target = tmp_path / "keep.txt"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_figure_format_follows_the_suffix(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [0, 1])
    try:
        png = save_figure_atomic(fig, tmp_path / "f.png", dpi=50)
        svg = save_figure_atomic(fig, tmp_path / "f.svg")
    finally:
        plt.close(fig)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in svg.read_bytes()[:500]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png", "f.svg"]
