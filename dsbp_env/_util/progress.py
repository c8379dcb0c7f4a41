"""Progress bars: tqdm (a core dependency), silent when disabled."""

from __future__ import annotations

from typing import Any

from tqdm import tqdm


def progress_bar(
    total: int, desc: str, *, unit: str = "run", enabled: bool = True, **tqdm_kwargs: Any
) -> tqdm:
    """A tqdm bar of ``total`` steps (extra keywords go to tqdm); ``enabled=False`` gives a
    disabled bar that prints nothing and whose ``update`` / ``close`` do nothing."""
    return tqdm(total=total, desc=desc, unit=unit, disable=not enabled, **tqdm_kwargs)
