"""The documentation site's generators (docs/_ext): what they produce from the package.

The full build (``sphinx-build -W -n docs build/docs``) runs in CI; these check the parts
that could go quietly wrong without a warning: a schema field or a command left out of
the generated reference, an absolute value turned into a literal backslash.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "docs" / "_ext"))

import bars  # noqa: E402
import schemas  # noqa: E402

import singscan.report.schema as shipped  # noqa: E402


def test_every_field_of_every_shipped_schema_has_a_row():
    for stem in shipped.available():
        page = schemas.page(stem)
        doc = json.loads(shipped.schema_text(stem))
        assert page.startswith(f"# `{doc['title']}`"), stem
        forms = [doc] if "properties" in doc else doc["oneOf"]
        for form in forms:
            if "$ref" in form:
                form = doc["$defs"][form["$ref"].rsplit("/", 1)[1]]
            assert form["properties"], stem
            for name in form["properties"]:
                assert f"| `{name}` |" in page, (stem, name)
        # Nested fields appear as dotted paths, through $ref definitions too.
    check = schemas.page("check")
    doc = json.loads(shipped.schema_text("check"))
    euler = doc["properties"]["euler"]
    if "$ref" in euler:
        euler = doc["$defs"][euler["$ref"].rsplit("/", 1)[1]]
    assert euler["properties"]
    for name in euler["properties"]:
        assert f"| `euler.{name}` |" in check, name


def test_a_pipe_in_a_description_does_not_split_the_table_row():
    assert schemas._cell("rank | second-order\n reachability") == (
        "rank \\| second-order reachability"
    )


def test_absolute_values_are_escaped_outside_literals_only():
    lines = [
        "|det T| < tol, ``|a|`` and :math:`|x|` stay",
        "Example::",
        "",
        "    |x| verbatim",
        "after |J_a||J_b|",
        "| a line block",
    ]
    bars.process(None, "function", "f", None, None, lines)
    assert lines == [
        "\\|det T\\| < tol, ``|a|`` and :math:`|x|` stay",
        "Example::",
        "",
        "    |x| verbatim",
        "after \\|J_a\\|\\|J_b\\|",
        "| a line block",
    ]


def test_cli_reference_has_every_command():
    import cli_reference
    import typer.main

    from singscan.cli.application import app

    root = typer.main.get_command(app)
    ctx = root.make_context("singscan", [], resilient_parsing=True)
    names = root.list_commands(ctx)
    assert {"check", "sweep", "path", "plot", "report", "servo-thresholds"} <= set(names)
    for name in names:
        text = cli_reference._help(root.get_command(ctx, name), name, ctx)
        assert text.startswith(f"Usage: singscan {name}"), name


def test_every_relative_link_of_the_readme_exists():
    """The README is the way into the docs pages: none of its links may point nowhere."""
    repo = Path(__file__).resolve().parents[2]
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", (repo / "README.md").read_text())
    local = [link for link in links if "://" not in link]
    assert len(local) >= 15, local
    for link in local:
        assert (repo / link).exists(), link


def test_the_readme_commands_are_what_ci_runs():
    """CI runs the README's install and test commands (.ci/run): the two stay in step."""
    repo = Path(__file__).resolve().parents[2]
    block = re.search(r"```bash\n(.*?)```", (repo / "README.md").read_text(), re.S)
    assert block, "the README has no bash block"
    install, test = block.group(1).strip().splitlines()
    assert test.startswith("pytest -n ")  # on two processes (pytest-xdist, the test extra)
    ci = (repo / ".ci" / "run").read_text().splitlines()
    assert install in ci and test in ci
