"""Shared set-up and fixtures of the test suite.

- ``tests/`` is on ``sys.path`` (this file's folder), so the shared helpers import as
  ``helpers.NAME`` (``tests/helpers/``).
- pygame stays quiet and draws offscreen, matplotlib uses Agg, torch (where installed) one
  thread: the suite runs the same from ``make test`` and from a bare ``pytest``.
- ``tiny_model_zip``: one tiny PPO run (the rl extra), trained once per test process for every
  test that needs an SB3 model file.
- tests/clients needs the client libraries' own virtual environments (``make
  test-clients``): the main run skips that folder; ``DSBP_CLIENT_TESTS=1`` collects it.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

collect_ignore = [] if os.environ.get("DSBP_CLIENT_TESTS") == "1" else ["clients"]


def pytest_configure(config: pytest.Config) -> None:
    """One torch thread per test process (2 cores are shared by the workers)."""
    del config
    if importlib.util.find_spec("torch") is not None:
        import torch

        torch.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny_model_zip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The model zip of a tiny PPO run (``helpers.rl.tiny_config``), trained once."""
    pytest.importorskip("stable_baselines3")
    from helpers.rl import tiny_config

    from agents.rl.train import train

    out = tmp_path_factory.mktemp("tiny_ppo") / "tiny"
    return train(tiny_config(), out, progress_bar=False, write_figure=False).model_path
