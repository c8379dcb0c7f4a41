"""Atomic file output: write to a temporary file beside the target, then ``os.replace``.

Every writer of the project (scenarios, videos, images, figures, tables, reports) goes through
:func:`atomic_path`, so a crash or an exception never leaves a half-written file behind.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, make_parents: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` to write to; on success it replaces ``path``.

    The temporary file is in the same folder, named ``.{stem}.XXXX{suffix}`` (the target's
    suffix, so matplotlib, imageio or pygame infer the format from it). On success it gets the
    usual permissions (0666 minus the umask) and is moved onto ``path`` with ``os.replace``; on
    any exception it is removed and ``path`` is left untouched. With ``make_parents=False`` a
    missing folder raises :class:`FileNotFoundError` instead of being created (and a folder
    that is a file :class:`NotADirectoryError`).
    """
    target = Path(path)
    if make_parents:
        target.parent.mkdir(parents=True, exist_ok=True)
    elif not target.parent.is_dir():
        if target.parent.exists():
            raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(target.parent))
        raise FileNotFoundError(f"directory {str(target.parent)!r} does not exist")
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600 files
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_text_atomic(
    path: str | os.PathLike[str], text: str, *, make_parents: bool = True
) -> Path:
    """Write ``text`` to ``path`` as UTF-8, exactly as given (no newline translation)."""
    with (
        atomic_path(path, make_parents=make_parents) as tmp,
        open(tmp, "w", encoding="utf-8", newline="") as fh,
    ):
        fh.write(text)
    return Path(path)


def write_bytes_atomic(
    path: str | os.PathLike[str], data: bytes, *, make_parents: bool = True
) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_path(path, make_parents=make_parents) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def save_figure_atomic(
    fig: Any, path: str | os.PathLike[str], *, make_parents: bool = True, **savefig_kwargs: Any
) -> Path:
    """Save a matplotlib figure to ``path`` atomically (``format`` from the suffix by default).

    ``savefig_kwargs`` go to ``fig.savefig`` (e.g. ``dpi=100, bbox_inches="tight"``). The figure
    is not closed.
    """
    target = Path(path)
    if "format" not in savefig_kwargs and target.suffix:
        savefig_kwargs["format"] = target.suffix[1:].lower()
    with atomic_path(target, make_parents=make_parents) as tmp:
        fig.savefig(tmp, **savefig_kwargs)
    return target
