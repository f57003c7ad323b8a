"""The Python API example of the documentation runs as written, so the docs cannot rot.

The example is the page docs/examples/python-api.md: its ``runpython`` blocks, run in
order in one namespace (as the site build runs them, docs/_ext/execute.py).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "python-api.md"


def api_example() -> str:
    """The page's ``runpython`` blocks, joined in order."""
    blocks = re.findall(r"```\{runpython\}\n(.*?)```", PAGE.read_text(), re.S)
    assert blocks, "the Python API page has no runpython block"
    # Options of the directive (`:hide-output:`) are not Python.
    return "\n".join(
        "\n".join(line for line in b.splitlines() if not re.match(r":[a-z-]+:", line))
        for b in blocks
    )


def test_python_api_example_runs(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)
    code = api_example()
    exec(compile(code, f"{PAGE}:runpython", "exec"), {"__name__": "docs_example"})
    for name in ("sweep.npz", "map.png", "saved.svg", "report.html"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_python_api_example_covers_every_command():
    code = api_example()
    for command in ("check", "sweep", "path", "plot", "info", "servo-thresholds", "report"):
        assert f"# singscan {command}" in code, command


def test_readme_python_example_runs():
    """The README's short Python example (its first python block) runs and prints its claim."""
    readme = PAGE.parents[2] / "README.md"
    match = re.search(r"```python\n(.*?)```", readme.read_text(), re.S)
    assert match, "the README has no python block"
    printed: list[tuple] = []
    namespace = {"__name__": "readme", "print": lambda *a: printed.append(a)}
    exec(compile(match.group(1), f"{readme}:python", "exec"), namespace)
    assert printed == [("boundary", 1, 2)]
