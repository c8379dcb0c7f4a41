"""The machine a timing was measured on: CPU, cores, OS, Python/NumPy versions, load average."""

from __future__ import annotations

import os
import platform
from collections.abc import Mapping
from typing import Any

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


def load_average() -> tuple[float, float, float] | None:
    """The 1-, 5- and 15-minute load averages, or None where the OS has none."""
    if not hasattr(os, "getloadavg"):
        return None
    try:
        return os.getloadavg()
    except OSError:
        return None


def machine_info(libraries: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The machine as a JSON-ready dict: ``cpu``, ``logical_cores``, ``os``, ``python``,
    ``numpy``, the extra ``libraries`` versions (name -> version) and ``load_average``."""
    load = load_average()
    return {
        "cpu": cpu_model(),
        "logical_cores": os.cpu_count(),
        "os": f"{platform.system()} {platform.release()} {platform.machine()}",
        "python": platform.python_version(),
        "numpy": np.__version__,
        **dict(libraries or {}),
        "load_average": list(load) if load is not None else None,
    }


def machine_summary(
    libraries: Mapping[str, str] | None = None, *, include_load: bool = True
) -> str:
    """One line: CPU model, logical cores, OS, Python, NumPy (and ``libraries``) versions, load.

    ``libraries`` adds versions of other packages a benchmark depends on, e.g.
    ``{"shapely": shapely.__version__}``; ``include_load=False`` leaves out the load average.
    """
    info = machine_info(libraries)
    parts = [
        info["cpu"],
        f"{info['logical_cores']} logical cores",
        info["os"],
        f"Python {info['python']}",
        f"NumPy {info['numpy']}",
    ]
    parts += [f"{name} {version}" for name, version in (libraries or {}).items()]
    if include_load and info["load_average"] is not None:
        parts.append("load average " + " ".join(f"{x:.2f}" for x in info["load_average"]))
    return ", ".join(parts)
