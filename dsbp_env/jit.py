"""``jit``: numba's ``njit(cache=True)``, falling back to in-memory compilation (said once).

Compiled functions are cached on disk (numba's cache: ``__pycache__`` next to the module, or
``NUMBA_CACHE_DIR``) so that a warm start does not recompile. If no cache directory is
writable (a read-only install, an unwritable ``NUMBA_CACHE_DIR``), the functions are compiled
in memory at first use instead, and one ``RuntimeWarning`` says so.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])
_warned = False


def jit(func: F) -> F:
    """``numba.njit(cache=True)(func)``, or ``njit(cache=False)`` if caching is impossible."""
    global _warned
    try:
        return numba.njit(cache=True)(func)  # type: ignore[no-any-return]
    except RuntimeError as exc:  # numba: "cannot cache function ...: no locator available"
        if not _warned:
            _warned = True
            warnings.warn(
                f"dsbp_env: numba cannot write its cache ({exc}); compiling in memory, so "
                "every new process compiles again (set NUMBA_CACHE_DIR to a writable "
                "directory to avoid it)",
                RuntimeWarning,
                stacklevel=2,
            )
        return numba.njit(cache=False)(func)  # type: ignore[no-any-return]
