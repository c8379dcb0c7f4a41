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

Compile time (``benchmarks/compile_time.py``): a call from compiled code never specializes
on literal arguments (one version per argument type), and it links versions built without
numba's Python entry point (compiled only when Python calls the kernel), without machine code
of their own and without module-level optimisation (it runs once, in the calling kernel).
While a kernel compiles, Python's cyclic garbage collector is paused and numba's typing of
builtin / NumPy / operator calls is remembered per argument types (``_remembered_call_type``);
``max_of`` / ``min_of`` / ``empty`` are the kernels' ``max`` / ``min`` / ``np.empty`` as inlined
intrinsics (numba compiles its own as separate functions, one per argument types).
Start-up: a kernel's twin and cache are made at its first use, and a cache hit loads the
machine code without numba's typing and lowering registries.
"""

from __future__ import annotations

import functools
import gc
import hashlib
import operator
import os
import tempfile
import types as types_module
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba
from numba.core import caching, cgutils, codegen, compiler, sigutils, typed_passes, types
from numba.core import dispatcher as dispatcher_module
from numba.core.compiler_machinery import LoweringPass, register_pass
from numba.core.errors import TypingError
from numba.core.extending import intrinsic
from numba.core.registry import CPUDispatcher
from numba.core.runtime import rtsys
from numba.core.typing import signature
from numba.np import arrayobj

F = TypeVar("F", bound=Callable[..., Any])
_warned = False


_PACKAGE = Path(__file__).resolve().parent
_MARK = b"from dsbp_env.jit import "  # a kernel file imports jit (and its intrinsics)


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


class _Flags(compiler.Flags):  # type: ignore[misc]
    """numba's compile flags with a faster ``values()`` (the same dict): typing looks up
    numba's NumPy and builtin implementations under the current flags, comparing them
    tens of thousands of times per fresh start, and numba builds that dict from one property
    call per option."""

    __slots__ = ()
    _DEFAULTS = types_module.MappingProxyType(
        {name: opt.default for name, opt in compiler.Flags.options.items()}
    )

    def values(self) -> dict[str, Any]:
        out = dict(self._DEFAULTS)
        out.update(self._values)
        return out


class _FunctionCompiler(dispatcher_module._FunctionCompiler):  # type: ignore[misc]
    def _customize_flags(self, flags: Any) -> Any:
        return _Flags(flags)


class _UnliteralDispatcher(CPUDispatcher):
    """numba's CPU dispatcher, but a call from compiled code never specializes on literal
    arguments: ``f(x, 0)`` compiles (and caches) the same ``int64`` version as ``f(x, i)``
    instead of a second ``Literal[int](0)`` one. (numba types a loop counter that starts at
    0 as that literal first, so without this many kernels compiled twice.) Its compiles use
    ``_Flags``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._compiler.__class__ = _FunctionCompiler

    def get_call_template(self, args: Any, kws: Any) -> Any:
        args = tuple(types.unliteral(a) for a in args)
        kws = {k: types.unliteral(v) for k, v in kws.items()}
        return super().get_call_template(args, kws)


class _InnerLibrary(codegen.JITCodeLibrary):
    """The code library of an inner twin's version: LLVM IR that compiled callers link in,
    never machine code of its own (nothing calls it by address). Its module gets numba's
    per-function optimisation only: the module passes (inlining, the full pipeline) run once,
    on the kernel that links it, instead of again at every level of the call tree."""

    def _optimize_final_module(self) -> None:
        pass

    def _finalize_final_module(self) -> None:
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        self._finalized = True


@register_pass(mutates_CFG=False, analysis_only=False)
class _NoEntryPoint(LoweringPass):  # type: ignore[misc]
    """Before lowering: no Python or C entry point and no machine code (``_InnerLibrary``).
    The compile's flags stay those of a kernel until here, so the implementations numba
    builds for NumPy and builtin calls while typing it are shared with the kernels'."""

    _name = "dsbp_no_entry_point"

    def __init__(self) -> None:
        LoweringPass.__init__(self)

    def run_pass(self, state: Any) -> bool:
        state.flags.no_cpython_wrapper = True
        state.flags.no_cfunc_wrapper = True
        state.flags.no_compile = True
        state.library = _InnerLibrary(state.targetctx.codegen(), state.func_id.func_qualname)
        return True


class _InnerCompiler(compiler.CompilerBase):  # type: ignore[misc]
    """numba's nopython pipeline with ``_NoEntryPoint`` before the lowering."""

    def define_pipelines(self) -> list[Any]:
        pm = compiler.DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(_NoEntryPoint, typed_passes.AnnotateTypes)
        pm.finalize()
        return [pm]


class _InnerDispatcher(_UnliteralDispatcher):
    """The versions of a kernel that compiled code calls: no Python (or C) entry point and
    no machine code. They are never registered for calls from Python; such a call raises a
    TypeError. Compiled callers find a version by its function descriptor."""

    def add_overload(self, cres: Any) -> None:
        self.targetctx.insert_user_function(cres.fndesc, cres.fndesc, [cres.library])
        self.overloads[tuple(cres.signature.args)] = cres

    def get_overload(self, sig: Any) -> Any:
        args, _ = sigutils.normalize_signature(sig)
        return self.overloads[tuple(args)].fndesc

    def _compile_for_args(self, *args: Any, **kws: Any) -> Any:
        raise TypeError(f"{self.py_func.__qualname__} has no Python entry point")


_INNER_SUFFIX = "__inner"  # the twin's qualname (numba's messages, symbol names)

_compiling = 0  # > 0 while a dsbp kernel compiles (``_Dispatcher.compile``)
_call_types: dict[tuple[Any, ...], Any] = {}
_numba_get_call_type = types.Function.get_call_type


def _remembered_call_type(self: Any, context: Any, args: Any, kws: Any) -> Any:
    """numba's ``Function.get_call_type`` (the typing of a call of a builtin or NumPy
    function, an operator included), remembered per function type, typing context and
    argument types while a dsbp kernel compiles. numba tries every template registered for
    the function each time (``getitem`` has dozens: lists, dicts, strings, arrays, ...),
    about a millisecond per call site; the kernels' thousands of call sites have about a
    hundred distinct typings. A typing's result depends on those types only, and its side
    effects (the implementation key numba's lowering looks up, compiled overloads) stay in
    numba's tables; a failed typing is not remembered (it raises again)."""
    if not _compiling:
        return _numba_get_call_type(self, context, args, kws)
    key = (self, context, tuple(args), tuple(kws.items()))
    sig = _call_types.get(key)
    if sig is None:
        sig = _numba_get_call_type(self, context, args, kws)
        if sig is not None:
            _call_types[key] = sig
    return sig


types.Function.get_call_type = _remembered_call_type


class _FunctionCache(caching.FunctionCache):  # type: ignore[misc]
    """numba's cache of a kernel, but a cache hit does not load numba's typing and lowering
    registries (about 0.2 s at a warm start, which only needs machine code): it starts the
    runtime (NRT), which loaded code calls. The first real compile loads them (numba's
    compiler refreshes its contexts itself)."""

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        rtsys.initialize(target_context)
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)
        return None  # the guard swallowed an I/O error: a cache miss


class _LazyCache:
    """A kernel's ``_FunctionCache``, made when the kernel first compiles or loads: finding
    and checking its cache directory costs about 0.5 ms per kernel, which an import of the
    package would otherwise pay for every kernel. If numba finds no writable cache
    location then, the kernel compiles in memory (said once, as at import)."""

    def __init__(self, py_func: Callable[..., Any]) -> None:
        self._py_func = py_func

    @functools.cached_property
    def _cache(self) -> Any:
        try:
            return _FunctionCache(self._py_func)
        except RuntimeError as exc:  # numba: "cannot cache function ...: no locator available"
            _warn_once(f"numba cannot write its cache ({exc})")
            return caching.NullCache()

    def __getattr__(self, name: str) -> Any:  # load_overload, save_overload, _impl, ...
        if name == "_cache":  # not made yet, or failed while being made
            raise AttributeError(name)
        return getattr(self._cache, name)


class _Dispatcher(_UnliteralDispatcher):
    """A kernel: calls from Python compile (and cache) versions with numba's Python entry
    point; calls from compiled code type and link the versions of an inner twin (the same
    Python function) that have none. numba would otherwise build, optimise and emit an entry
    point for every kernel any kernel calls (about a third of a small kernel's compile
    time, more for many array arguments). The twins are not cached themselves: a cached
    kernel's machine code includes the code of the kernels it calls."""

    @functools.cached_property
    def _inner(self) -> _InnerDispatcher:
        """The twin, made when compiled code first calls the kernel (import stays cheap)."""
        py_func = self.py_func
        twin = types_module.FunctionType(
            py_func.__code__,
            py_func.__globals__,
            py_func.__name__,
            py_func.__defaults__,
            py_func.__closure__,
        )
        twin.__qualname__ = py_func.__qualname__ + _INNER_SUFFIX
        twin.__module__ = py_func.__module__
        twin.__kwdefaults__ = py_func.__kwdefaults__
        return _InnerDispatcher(
            twin,
            locals=dict(self.locals),
            targetoptions=dict(self.targetoptions),
            pipeline_class=_InnerCompiler,
        )

    def compile(self, sig: Any) -> Any:
        """numba's compile (or cache load) of one version, with Python's cyclic garbage
        collector paused while it runs: numba's typing and lowering allocate millions of
        objects, so the collector would otherwise scan the whole heap (numba's registries
        included) again and again, about an eighth of a fresh start's CPU time. What the
        compile leaves for the collector is collected as usual afterwards."""
        global _compiling
        paused = gc.isenabled()
        gc.disable()
        _compiling += 1
        try:
            return super().compile(sig)
        finally:
            _compiling -= 1
            if paused:
                gc.enable()

    def get_call_template(self, args: Any, kws: Any) -> Any:
        """Typing of a call from compiled code: the inner twin's versions."""
        args = tuple(types.unliteral(a) for a in args)
        kws = {k: types.unliteral(v) for k, v in kws.items()}
        return self._inner.get_call_template(args, kws)

    def get_overload(self, sig: Any) -> Any:
        """Lowering of a call from compiled code: the inner twin's version (its key)."""
        return self._inner.get_overload(sig)

    def enable_caching(self) -> None:
        self._cache = _LazyCache(self.py_func)


def _njit(func: Callable[..., Any], cache: bool) -> Any:
    # no C entry point (``cfunc`` wrapper): nothing takes a kernel's address
    options = {"nopython": True, "boundscheck": None, "no_cfunc_wrapper": True}
    disp = _Dispatcher(func, locals={}, targetoptions=options)
    if cache:
        disp.enable_caching()
    return disp


def jit(func: F) -> F:
    """``numba.njit(cache=True)(func)`` (see the module doc), or ``cache=False`` if caching
    is impossible."""
    problem = _cache_dir_problem()
    if problem is None:
        return _njit(func, cache=True)  # type: ignore[no-any-return]
    _warn_once(problem)
    return _njit(func, cache=False)  # type: ignore[no-any-return]


def _extremum(op: Callable[[Any, Any], bool], typingctx: Any, args: tuple[Any, ...]) -> Any:
    """Typing and code of ``max`` (``op``: ``>``) / ``min`` (``<``) of scalars, as numba's
    builtins: the arguments unified to one type, then ``acc = v if op(v, acc) else acc``
    from left to right (Python's order, so NaN handling is the same)."""
    ty = typingctx.unify_types(*args)
    if ty is None or not all(isinstance(a, (types.Number, types.Boolean)) for a in args):
        raise TypingError(f"max_of / min_of take numbers of one kind, got {args}")
    ty = types.unliteral(ty)

    def codegen(context: Any, builder: Any, sig: Any, llargs: Any) -> Any:
        cmp = context.get_function(op, signature(types.boolean, ty, ty))
        values = cgutils.unpack_tuple(builder, llargs[0])
        acc = None
        for value, vty in zip(values, sig.args[0], strict=True):
            v = context.cast(builder, value, vty, ty)
            acc = v if acc is None else builder.select(cmp(builder, (v, acc)), v, acc)
        return acc

    return signature(ty, types.StarArgTuple.from_types(args)), codegen


@intrinsic
def max_of(typingctx: Any, *args: Any) -> Any:
    """``max(a, b, ...)`` of numbers in compiled code, the same result as numba's builtin.
    Numba compiles its builtin as a separate function (with machine code of its own) for
    every argument-type tuple; this is inlined code instead (``benchmarks/compile_time.py``)."""
    return _extremum(operator.gt, typingctx, args)


@intrinsic
def min_of(typingctx: Any, *args: Any) -> Any:
    """``min(a, b, ...)`` of numbers in compiled code (``max_of``)."""
    return _extremum(operator.lt, typingctx, args)


@intrinsic
def empty(typingctx: Any, shape: Any, dtype: Any) -> Any:
    """``np.empty(shape, dtype)`` in compiled code (``shape``: an int or a tuple of ints,
    ``dtype``: a NumPy scalar type such as ``np.float64``; always given): a new C-contiguous
    array, numba's own allocation code, inlined. Numba compiles ``np.empty`` as a separate
    function (with machine code of its own) for every shape type and dtype
    (``benchmarks/compile_time.py``)."""
    if isinstance(shape, types.Integer):
        ndim = 1
    elif isinstance(shape, types.BaseTuple) and all(isinstance(t, types.Integer) for t in shape):
        ndim = len(shape)
    else:
        raise TypingError(f"empty: shape must be an int or a tuple of ints, got {shape}")
    if not isinstance(dtype, types.NumberClass):
        raise TypingError(f"empty: dtype must be a NumPy scalar type, got {dtype}")
    array_type = types.Array(dtype.instance_type, ndim, "C")

    def codegen(context: Any, builder: Any, sig: Any, llargs: Any) -> Any:
        shapes = arrayobj._parse_shape(context, builder, sig.args[0], llargs[0])
        return arrayobj._empty_nd_impl(context, builder, array_type, shapes)._getvalue()

    return signature(array_type, shape, dtype), codegen
