"""Shared set-up of the client-library tests: one thread for torch, no pygame banner."""

from __future__ import annotations

import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
os.environ.setdefault("OMP_NUM_THREADS", "1")

try:
    import torch
except ImportError:  # pragma: no cover - every client venv has torch
    torch = None
if torch is not None:
    torch.set_num_threads(1)
