"""Optional progress bars: tqdm when it is installed and wanted, else a bar that does nothing."""

from __future__ import annotations

from typing import Any


class NullBar:
    """The no-op stand-in for a tqdm bar (``update``, ``close``, context manager)."""

    def update(self, n: int = 1) -> None:
        """Do nothing."""
        del n

    def close(self) -> None:
        """Do nothing."""

    def __enter__(self) -> NullBar:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


def progress_bar(total: int, desc: str, *, unit: str = "run", enabled: bool = True,
                 **tqdm_kwargs: Any) -> Any:
    """A tqdm bar of ``total`` steps (extra keywords go to tqdm), or a :class:`NullBar` when
    ``enabled`` is False or tqdm is not installed."""
    if not enabled:
        return NullBar()
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm is optional
        return NullBar()
    return tqdm(total=total, desc=desc, unit=unit, **tqdm_kwargs)
