"""The ``singscan-cli`` directive: the CLI reference, generated from the Typer application.

Typer 0.28 carries its own copy of click (``typer._click``), which sphinx-click does not
recognise, so this renders the command tree itself: one section per command, with its
one-line summary and exactly what ``singscan COMMAND --help`` prints (wrapped at 100
columns).  A new command or option appears here without an edit.
"""

from __future__ import annotations

from typing import Any

import typer.main
from docutils import nodes
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

from singscan.cli.application import app as typer_app

WIDTH = 100


def _help(command: Any, name: str, parent: Any | None) -> str:
    ctx = command.make_context(
        name,
        [],
        parent=parent,
        resilient_parsing=True,
        terminal_width=WIDTH,
        max_content_width=WIDTH,
    )
    return str(command.get_help(ctx))


class CliReference(SphinxDirective):
    """One section per command of ``singscan``, in the order ``singscan --help`` lists them."""

    def run(self) -> list[nodes.Node]:
        root = typer.main.get_command(typer_app)
        root_ctx = root.make_context("singscan", [], resilient_parsing=True)
        result: list[nodes.Node] = []
        text = _help(root, "singscan", None)
        result.append(nodes.literal_block(text, text, language="text"))
        for name in root.list_commands(root_ctx):
            command = root.get_command(root_ctx, name)
            if command is None or getattr(command, "hidden", False):
                continue
            section = nodes.section(ids=[nodes.make_id(f"singscan-{name}")])
            section += nodes.title(text=f"singscan {name}")
            summary = command.get_short_help_str(limit=WIDTH)
            if summary:
                section += nodes.paragraph(text=summary)
            text = _help(command, name, root_ctx)
            section += nodes.literal_block(text, text, language="text")
            result.append(section)
        return result


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("singscan-cli", CliReference)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
