"""The numba cache: an unwritable NUMBA_CACHE_DIR compiles in memory and says so once."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


def _python(*args: str, env: dict[str, str] | None = None, timeout: float = 600) -> str:
    """stderr + stdout of ``python *args`` in a new process, which must succeed."""
    out = subprocess.run(
        [sys.executable, *args], env=env, capture_output=True, text=True, timeout=timeout
    )
    assert out.returncode == 0, out.stderr
    return out.stderr + "\n" + out.stdout


def test_unwritable_cache_dir_falls_back_to_in_memory_with_one_message(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")  # a path below a file is unwritable, even for root
    env = {**os.environ, "NUMBA_CACHE_DIR": str(blocker / "cache")}
    code = (
        "import numpy as np, dsbp_env, dsbp_env.core, dsbp_env.envs.observations;"
        "print(dsbp_env.bicycle_dynamics(np.zeros((1, 6)), 0.1).shape)"
    )
    out = _python("-W", "always", "-c", code, env=env, timeout=300)
    assert out.splitlines()[-1] == "(1, 6)"
    assert out.count("compiling in memory") == 1
    assert "NUMBA_CACHE_DIR" in out
    assert not (blocker / "cache").exists()


def test_kernels_are_stamped_with_every_kernel_source():
    # numba stamps a cache entry with the function's own file only; ours add a digest of every
    # dsbp_env file that defines kernels, so an edited callee in another file recompiles its
    # callers instead of loading stale code.
    from dsbp_env import jit
    from dsbp_env.core.physics import check_world
    from dsbp_env.vehicle.model import derivative

    locator = check_world._cache._impl.locator
    assert type(locator).__name__.startswith("Dsbp")
    stamp = locator.get_source_stamp()
    assert stamp[1] == jit._kernel_sources_digest()
    kernel_files = {p.name for p in jit._PACKAGE.rglob("*.py") if jit._MARK in p.read_bytes()}
    assert {"physics.py", "kernels.py", "model.py", "observe.py"} <= kernel_files
    assert derivative._cache._impl.locator.get_source_stamp()[1] == stamp[1]


# the first steps of a parallel env and a procedural vector env (everything they compile)
_FIRST_STEPS = """
import dsbp_env
env = dsbp_env.parallel_env("intersection")
env.reset(seed=0)
env.step({a: env.action_space(a).sample() for a in env.agents})
venv = dsbp_env.vector_env("procedural", num_envs=2, n_vehicles=2, n_obstacles=4)
venv.reset(seed=0)
venv.step(np.zeros((2, 2, 2)))
"""

_COMPILES = (
    """
import numpy as np
from numba.core import event
n = [0]
seen = {}
class Count(event.Listener):
    def on_start(self, e):
        d = e.data["dispatcher"]
        if d.py_func.__module__.startswith("dsbp_env."):
            n[0] += 1
            seen[d] = seen.get(d, 0) + 1
    def on_end(self, e):
        pass
event.register("numba:compile", Count())
"""
    + _FIRST_STEPS
    + """
twice = sorted(d.py_func.__name__ for d, k in seen.items() if k > 1)
print(dsbp_env.__file__, ",".join(twice) or "-", n[0])
"""
)


def test_installed_non_editable_package_caches_its_kernels(tmp_path):
    """``pip install`` (a wheel, not editable) into a directory outside the repository: the
    first process compiles and writes numba's cache next to the installed modules, the
    second compiles nothing (a warm start)."""
    root = Path(__file__).resolve().parents[2]
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(root / name, src / name)
    shutil.copytree(
        root / "dsbp_env", src / "dsbp_env", ignore=shutil.ignore_patterns("__pycache__")
    )
    site = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(site),
            str(src),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(site)
    runs, twice = [], []
    for _ in range(2):
        out = subprocess.run(
            [sys.executable, "-c", _COMPILES],
            env=env,
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        assert out.returncode == 0, out.stderr
        path, dup, n = out.stdout.split()[-3:]
        runs.append(int(n))
        twice.append(dup)
        assert Path(path).is_relative_to(site)  # the installed copy, not the repository
    assert runs[0] > 10 and runs[1] == 0
    assert twice[0] == "-"  # no kernel compiled twice (e.g. for a literal 0 argument)
    assert list((site / "dsbp_env").rglob("__pycache__/*.nbi"))


def test_kernel_called_from_compiled_code_and_from_python():
    # compiled callers link a version without a Python entry point (an inner twin); a call
    # from Python compiles its own version, and the twin refuses Python calls cleanly
    from dsbp_env.geometry import polygon_kernels as pk

    ring = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]])  # clockwise
    polys, n = ring[None].copy(), np.array([4])
    out, out_n, codes = np.empty_like(polys), np.empty(1, np.int64), np.empty(1, np.int64)
    assert pk.prepare_polygons(polys, n, out, out_n, codes) == -1
    single = np.empty_like(ring)
    assert pk.prepare_polygon(ring, 4, single) == (4, pk.POLY_OK)
    np.testing.assert_array_equal(single, out[0])
    assert pk.signed_area2(single, 4) > 0.0
    with pytest.raises(TypeError, match="no Python entry point"):
        pk.prepare_polygon._inner(ring, 4, single)


def test_fast_compile_flags_have_numbas_values():
    from numba.core import compiler

    from dsbp_env.jit import _Flags

    flags = compiler.Flags()
    flags.no_cpython_wrapper = True
    flags.boundscheck = None
    fast = _Flags(flags)
    assert fast.values() == flags.values() and list(fast.values()) == list(flags.values())
    assert fast == flags and hash(fast) == hash(flags)
    fast.no_cfunc_wrapper = True
    assert fast.values() != flags.values() and fast.copy() == fast


_RK_ONLY = """
import numpy as np, dsbp_env
from dsbp_env.core import physics as ph
env = dsbp_env.parallel_env("intersection")
env.reset(seed=0)
env.step({a: env.action_space(a).sample() for a in env.agents})
ab4, rk = ph._STEP_WORLDS[ph.METHOD_AB4], ph._STEP_WORLDS[ph.METHOD_RK]
print(len(ab4.overloads), "_inner" in vars(ph._ab4_step), len(rk.overloads))
"""


def test_the_ab4_substep_loop_compiles_only_when_used():
    # one compiled substep loop per integrator family: an rk4 env neither compiles nor loads
    # the Adams-Bashforth one (nor the twin of its stepper)
    out = subprocess.run(
        [sys.executable, "-c", _RK_ONLY], capture_output=True, text=True, timeout=600, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-3:] == ["0", "False", "1"]


def test_max_of_and_min_of_are_pythons_max_and_min():
    # the kernels' inlined max/min: Python's left-to-right choice (NaN included), the
    # arguments unified to one type (int with float gives float), two to four arguments
    import math

    from dsbp_env.jit import jit, max_of, min_of

    @jit
    def extremes(a: float, b: float, c: float, i: int) -> tuple[float, ...]:
        return (
            max_of(a, b),
            min_of(a, b),
            max_of(a, b, c),
            min_of(c, b, a),
            max_of(a, i),
            min_of(i, a, b, c),
        )

    values = [-1.5, 0.0, 2.0, math.nan, math.inf]
    for a in values:
        for b in values:
            for c in values:
                for i in (-3, 0, 7):
                    want = (max(a, b), min(a, b), max(a, b, c), min(c, b, a))
                    want += (max(a, float(i)), min(float(i), a, b, c))
                    got = extremes(a, b, c, i)
                    assert repr(got) == repr(tuple(float(x) for x in want)), (a, b, c, i)

    @jit
    def int_max(i: int, j: int) -> int:
        return max_of(i, j, 0) + min_of(i, j)

    assert int_max(-4, 9) == 9 - 4 and isinstance(int_max(2, 3), int)


def test_empty_is_a_new_c_contiguous_array_of_the_shape_and_dtype():
    from dsbp_env.jit import empty, jit

    @jit
    def make(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = empty(n, np.float64)
        b = empty((n, 3), np.int64)
        c = empty((2, n, 4), np.bool_)
        a[:] = 1.5
        b[:] = 7
        c[:] = True
        return a, b, c

    a, b, c = make(5)
    assert (a.shape, a.dtype, b.shape, b.dtype, c.shape, c.dtype) == (
        (5,),
        np.float64,
        (5, 3),
        np.int64,
        (2, 5, 4),
        np.bool_,
    )
    assert all(x.flags.c_contiguous and x.flags.writeable for x in (a, b, c))
    assert (a == 1.5).all() and (b == 7).all() and c.all()
    with pytest.raises(ValueError, match="negative dimensions"):
        make(-1)


def test_call_typings_are_remembered_only_while_a_kernel_compiles():
    # numba's typing of builtin / operator calls is remembered while a dsbp kernel
    # compiles, not outside; a failed typing is not remembered (it fails again, clearly)
    import operator

    from numba.core import errors, types
    from numba.core.registry import cpu_target

    from dsbp_env import jit as jit_module

    @jit_module.jit
    def total(x: np.ndarray) -> float:
        s = 0.0
        for i in range(x.shape[0]):
            s += x[i]
        return s

    assert total(np.arange(4.0)) == 6.0
    assert jit_module._compiling == 0 and jit_module._call_types
    ctx = cpu_target.typing_context
    ctx.refresh()
    getitem = ctx.resolve_value_type(operator.getitem)
    arr = types.Array(types.float32, 3, "C")
    before = len(jit_module._call_types)
    sig = getitem.get_call_type(ctx, (arr, types.UniTuple(types.int64, 3)), {})
    assert sig.return_type == types.float32 and len(jit_module._call_types) == before

    @jit_module.jit
    def bad(x: np.ndarray) -> float:
        return x["no"]  # a string index of a float array: no typing

    for _ in range(2):
        with pytest.raises(errors.TypingError):
            bad(np.arange(3.0))
        assert jit_module._compiling == 0


_NUMBA_BUILTINS = (
    """
import numpy as np
from numba.core import event
names = set()
class Seen(event.Listener):
    def on_start(self, e):
        f = e.data["dispatcher"].py_func
        if not f.__module__.startswith("dsbp_env."):
            names.add(f.__qualname__.split(".")[0])
    def on_end(self, e):
        pass
event.register("numba:compile", Seen())
"""
    + _FIRST_STEPS
    + """
print(",".join(sorted(names)) or "-")
"""
)


def test_the_kernels_compile_no_numba_max_min_or_empty_functions(tmp_path):
    # max / min / np.empty in the kernels are inlined (max_of, min_of, empty), not numba's
    # builtins, which compile a separate function per argument types: a fresh start compiles
    # none of those
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    compiled = set(_python("-c", _NUMBA_BUILTINS, env=env).split()[-1].split(","))
    assert not compiled & {"ol_max", "ol_min", "ol_np_empty"}, compiled
