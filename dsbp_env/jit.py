"""``jit``: numba's ``njit(cache=True)``, falling back to in-memory compilation (said once).

Compiled functions are cached on disk (numba's cache: ``NUMBA_CACHE_DIR`` if set, else
``__pycache__`` next to the module, else the user-wide cache directory) so that a warm start
does not recompile. If the cache cannot be written (``NUMBA_CACHE_DIR`` unwritable, or a
read-only install with no writable fallback), the functions are compiled in memory at first
use instead, and one ``RuntimeWarning`` says so.
"""

from __future__ import annotations

import functools
import os
import tempfile
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])
_warned = False


@functools.cache
def _cache_dir_problem() -> str | None:
    """Why the user-provided cache directory is unusable (None if unset or writable)."""
    path = numba.config.CACHE_DIR
    if not path:
        return None
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError as exc:
        return f"NUMBA_CACHE_DIR={path!r} is not writable ({exc.strerror or exc})"
    return None


def _warn_once(reason: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(
            f"dsbp_env: {reason}; compiling in memory, so every new process compiles again "
            "(point NUMBA_CACHE_DIR to a writable directory to cache the compiled code)",
            RuntimeWarning,
            stacklevel=3,
        )


def jit(func: F) -> F:
    """``numba.njit(cache=True)(func)``, or ``njit(cache=False)`` if caching is impossible."""
    problem = _cache_dir_problem()
    if problem is None:
        try:
            return numba.njit(cache=True)(func)  # type: ignore[no-any-return]
        except RuntimeError as exc:  # numba: "cannot cache function ...: no locator available"
            problem = f"numba cannot write its cache ({exc})"
    _warn_once(problem)
    return numba.njit(cache=False)(func)  # type: ignore[no-any-return]
