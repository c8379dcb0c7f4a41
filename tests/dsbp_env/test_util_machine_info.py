"""The machine line printed beside every timing, and its dict form."""

from __future__ import annotations

import json
import os
import platform

import numpy as np

from dsbp_env._util.machine_info import cpu_model, machine_info, machine_summary


def test_summary_is_one_line_with_the_versions() -> None:
    line = machine_summary({"shapely": "9.9"})
    assert "\n" not in line and line.startswith(cpu_model())
    assert f"{os.cpu_count()} logical cores" in line
    assert f"Python {platform.python_version()}" in line and f"NumPy {np.__version__}" in line
    assert platform.system() in line and "shapely 9.9" in line
    assert ("load average" in line) == hasattr(os, "getloadavg")
    assert "load average" not in machine_summary(include_load=False)


def test_dict_form_is_json_ready() -> None:
    info = machine_info({"pygame": "2.6"})
    assert json.loads(json.dumps(info)) == info
    assert info["logical_cores"] == os.cpu_count() and info["pygame"] == "2.6"
    assert info["numpy"] == np.__version__
    if hasattr(os, "getloadavg"):
        assert len(info["load_average"]) == 3
