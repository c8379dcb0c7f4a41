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
