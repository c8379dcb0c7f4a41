"""``jit``: numba's ``njit(cache=True)``, falling back to in-memory compilation (said once).

Compiled functions are cached on disk (numba's cache: ``NUMBA_CACHE_DIR`` if set, else
``__pycache__`` next to the module, else the user-wide cache directory) so that a warm start
does not recompile. If the cache cannot be written (``NUMBA_CACHE_DIR`` unwritable, or a
read-only install with no writable fallback), the functions are compiled in memory at first
use instead, and one ``RuntimeWarning`` says so.

Numba stamps a cached function with its own source file only, so a kernel whose callee in
another file changed would load stale machine code. The dsbp kernels are therefore stamped
with a digest of EVERY dsbp_env source file that defines kernels (``_kernel_sources_digest``):
editing any of them recompiles them all. Other packages' numba functions are unaffected.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba
from numba.core import caching

F = TypeVar("F", bound=Callable[..., Any])
_warned = False


_PACKAGE = Path(__file__).resolve().parent
_MARK = b"from dsbp_env.jit import jit"


@functools.cache
def _kernel_sources_digest() -> str:
    """SHA-256 of the dsbp_env source files that define compiled kernels."""
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        data = path.read_bytes()
        if _MARK in data:
            digest.update(path.relative_to(_PACKAGE).as_posix().encode() + b"\0" + data)
    return digest.hexdigest()


def _dsbp_locator(base: type) -> type:
    """``base`` (a numba cache locator) restricted to dsbp_env (and planners) functions, with
    a stamp that covers every dsbp_env kernel source file (the planners' kernels call the
    vehicle model's)."""

    def from_function(cls: type, py_func: Callable[..., Any], py_file: str) -> Any:
        if not py_func.__module__.startswith(("dsbp_env.", "planners.")):
            return None
        return base.from_function.__func__(cls, py_func, py_file)  # type: ignore[attr-defined]

    def get_source_stamp(self: Any) -> Any:
        return (base.get_source_stamp(self), _kernel_sources_digest())

    return type(
        f"Dsbp{base.__name__}",
        (base,),
        {"from_function": classmethod(from_function), "get_source_stamp": get_source_stamp},
    )


def _install_locators() -> None:
    impl = caching.CacheImpl
    if not getattr(impl, "_dsbp_locators", False):
        impl._locator_classes = [_dsbp_locator(b) for b in impl._locator_classes] + list(
            impl._locator_classes
        )
        impl._dsbp_locators = True


_install_locators()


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
