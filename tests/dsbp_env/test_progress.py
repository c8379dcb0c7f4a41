"""Optional progress bars: a no-op bar when disabled, tqdm with the given total otherwise."""

from __future__ import annotations

import io

from dsbp_env.progress import NullBar, progress_bar


def test_disabled_bar_does_nothing() -> None:
    bar = progress_bar(10, "x", enabled=False)
    assert isinstance(bar, NullBar)
    with bar as b:
        b.update(3)
    bar.close()


def test_enabled_bar_is_tqdm_with_the_total() -> None:
    out = io.StringIO()
    with progress_bar(4, "runs", unit="run", file=out) as bar:
        bar.update(4)
        assert bar.total == 4 and bar.n == 4
    assert "runs" in out.getvalue() and "4/4" in out.getvalue()
