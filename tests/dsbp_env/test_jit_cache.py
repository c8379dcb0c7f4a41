"""The numba cache: an unwritable NUMBA_CACHE_DIR compiles in memory and says so once."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


def test_unwritable_cache_dir_falls_back_to_in_memory_with_one_message(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")  # a path below a file is unwritable, even for root
    env = {**os.environ, "NUMBA_CACHE_DIR": str(blocker / "cache")}
    code = (
        "import numpy as np, dsbp_env, dsbp_env.core, dsbp_env.envs.observations;"
        "print(dsbp_env.bicycle_dynamics(np.zeros((1, 6)), 0.1).shape)"
    )
    out = subprocess.run(
        [sys.executable, "-W", "always", "-c", code],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(1, 6)"
    assert out.stderr.count("compiling in memory") == 1
    assert "NUMBA_CACHE_DIR" in out.stderr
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


_COMPILES = """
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
import dsbp_env
env = dsbp_env.parallel_env("intersection")
env.reset(seed=0)
env.step({a: env.action_space(a).sample() for a in env.agents})
venv = dsbp_env.vector_env("procedural", num_envs=2, n_vehicles=2, n_obstacles=4)
venv.reset(seed=0)
venv.step(np.zeros((2, 2, 2)))
twice = sorted(d.py_func.__name__ for d, k in seen.items() if k > 1)
print(dsbp_env.__file__, ",".join(twice) or "-", n[0])
"""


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
