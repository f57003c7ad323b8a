"""The README's "Python API" example runs as written, so the README cannot rot."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def api_example() -> str:
    """The first ```python block of the "## Python API" section."""
    text = README.read_text()
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, "the Python API section has no python block"
    return match.group(1)


def test_python_api_example_runs(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)
    code = api_example()
    exec(compile(code, str(README) + ":Python API", "exec"), {"__name__": "readme"})
    for name in ("sweep.npz", "map.png", "saved.svg", "report.html"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_python_api_example_covers_every_command():
    code = api_example()
    for command in ("check", "sweep", "path", "plot", "info", "servo-thresholds", "report"):
        assert f"# singscan {command}" in code, command
