"""The numba cache: an unwritable NUMBA_CACHE_DIR compiles in memory and says so once."""

from __future__ import annotations

import os
import subprocess
import sys


def test_unwritable_cache_dir_falls_back_to_in_memory_with_one_message(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")  # a path below a file is unwritable, even for root
    env = {**os.environ, "NUMBA_CACHE_DIR": str(blocker / "cache")}
    code = ("import numpy as np, dsbp_env, dsbp_env.core, dsbp_env.envs.observations;"
            "print(dsbp_env.bicycle_dynamics(np.zeros((1, 6)), 0.1).shape)")
    out = subprocess.run([sys.executable, "-W", "always", "-c", code], env=env,
                         capture_output=True, text=True, timeout=300, check=False)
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
    from dsbp_env.core.physics import step_worlds
    from dsbp_env.vehicle.model import derivative

    locator = step_worlds._cache._impl.locator
    assert type(locator).__name__.startswith("Dsbp")
    stamp = locator.get_source_stamp()
    assert stamp[1] == jit._kernel_sources_digest()
    kernel_files = {p.name for p in jit._PACKAGE.rglob("*.py") if jit._MARK in p.read_bytes()}
    assert {"physics.py", "kernels.py", "model.py", "observe.py"} <= kernel_files
    assert derivative._cache._impl.locator.get_source_stamp()[1] == stamp[1]
