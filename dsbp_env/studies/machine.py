"""A one-line description of the machine, printed beside every timing."""

from __future__ import annotations

import os
import platform

import numpy as np


def cpu_model() -> str:
    """CPU model name from ``/proc/cpuinfo`` (Linux) or :func:`platform.processor`."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def machine_summary(include_load: bool = False) -> str:
    """CPU model, logical cores, Python and NumPy versions (and the 1-min load average)."""
    text = (
        f"{cpu_model()}, {os.cpu_count()} logical cores, Python {platform.python_version()}, "
        f"NumPy {np.__version__}, {platform.system()} {platform.machine()}"
    )
    if include_load and hasattr(os, "getloadavg"):
        text += f", load average {os.getloadavg()[0]:.2f} during the run"
    return text
