"""Progress bars: tqdm with the given total; a disabled bar prints nothing."""

from __future__ import annotations

import io

from dsbp_env._util.progress import progress_bar


def test_disabled_bar_prints_nothing() -> None:
    out = io.StringIO()
    with progress_bar(10, "x", enabled=False, file=out) as bar:
        bar.update(3)
    bar.close()
    assert out.getvalue() == ""


def test_enabled_bar_is_tqdm_with_the_total() -> None:
    out = io.StringIO()
    with progress_bar(4, "runs", unit="run", file=out) as bar:
        bar.update(4)
        assert bar.total == 4 and bar.n == 4
    assert "runs" in out.getvalue() and "4/4" in out.getvalue()
