"""The ``bench/`` scripts run as ``python bench/NAME.py``, which puts ``bench/``
first on ``sys.path``: a script named like a module some dependency imports
shadows that module for every script.  (``bench/coverage.py`` did: numba
imports ``coverage`` when it is installed, failed on the script, and every
numba benchmark stopped with "numba is not importable".)"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench"


def test_no_bench_script_shadows_an_importable_module() -> None:
    path = [p for p in sys.path if Path(p or ".").resolve() != BENCH]
    shadows = []
    for script in sorted(BENCH.glob("*.py")):
        name = script.stem
        if name in sys.builtin_module_names or name in sys.stdlib_module_names:
            shadows.append(name)
        elif importlib.machinery.PathFinder.find_spec(name, path) is not None:
            shadows.append(name)
    assert shadows == []


def test_a_shadowing_name_would_be_caught() -> None:
    path = [p for p in sys.path if Path(p or ".").resolve() != BENCH]
    assert importlib.machinery.PathFinder.find_spec("numpy", path) is not None
    assert "json" in sys.stdlib_module_names
