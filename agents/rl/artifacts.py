"""Files of a trained model: ``NAME.zip`` (SB3), ``NAME.json`` (config), ``NAME.monitor.csv``.

Everything is written to a temporary file first and moved into place with ``os.replace``, so
an interrupted run never leaves a half-written model or config.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

from dsbp_env._util.atomic_io import atomic_path, write_text_atomic


def model_stem(out: str | os.PathLike[str]) -> Path:
    """``models/NAME`` for ``models/NAME`` or ``models/NAME.zip``."""
    path = Path(out)
    return path.with_suffix("") if path.suffix == ".zip" else path


def config_path(model_path: str | os.PathLike[str]) -> Path:
    """The config JSON beside a model: ``NAME.json`` for ``NAME.zip``."""
    return model_stem(model_path).with_suffix(".json")


def save_model_atomic(model: BaseAlgorithm, path: str | os.PathLike[str]) -> Path:
    """Save ``model`` to ``path`` (``.zip`` appended if missing) through a temporary file."""
    target = model_stem(path).with_suffix(".zip")
    with atomic_path(target) as tmp:
        model.save(tmp)  # tmp ends in ".zip", so SB3 writes exactly there
    return target


def write_json_atomic(data: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write ``data`` as indented JSON to ``path`` through a temporary file."""
    return write_text_atomic(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


def read_model_config(model_path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The config JSON beside ``model_path``, or None if there is none.

    A config that is not a regular file, not UTF-8 JSON, or not a JSON object raises a
    ValueError naming the file.
    """
    path = config_path(model_path)
    if not path.exists():
        return None
    if not path.is_file():
        raise ValueError(f"model config {path} is not a regular file (a directory or a FIFO?)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"model config {path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"model config {path} must be a JSON object, got {type(data).__name__}")
    return data
