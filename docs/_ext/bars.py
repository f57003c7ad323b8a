"""Absolute values in docstrings: ``|det T|`` is mathematics, not an rST substitution.

The docstrings write norms and absolute values the mathematical way (``|det T| ≤ 1``,
``|x| < π``), which reStructuredText would read as substitution references.  Before a
docstring is parsed, each bar outside inline literals, roles, literal blocks and
directives is escaped, so it prints as written.
"""

from __future__ import annotations

import re
from typing import Any

from sphinx.application import Sphinx

# Inline literals, roles and interpreted text: left as they are.
_QUOTED = re.compile(r"(``.+?``|:[\w:.-]+:`[^`]*`|`[^`]*`)")


def escape_bars(line: str) -> str:
    """``line`` with every bar outside quoted text escaped (``\\|``: it prints as ``|``)."""
    parts = _QUOTED.split(line)
    for i in range(0, len(parts), 2):  # even parts are outside the quoted segments
        parts[i] = parts[i].replace("|", "\\|")
    return "".join(parts)


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def process(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    block = None  # the indentation of the line that opened a literal block or a directive
    for i, line in enumerate(lines):
        if block is not None:
            if not line.strip() or _indent(line) > block:
                continue  # inside a literal block or a directive's content: verbatim
            block = None
        stripped = line.strip()
        if stripped.endswith("::") or stripped.startswith(".. "):
            block = _indent(line)
        # A bar and a space open a table row or a line block: not maths.
        if "|" in line and not stripped.startswith(("| ", "+-", "+=")) and stripped != "|":
            lines[i] = escape_bars(line)


def setup(app: Sphinx) -> dict[str, Any]:
    # After napoleon (priority 500) has turned the Google sections into rST.
    app.connect("autodoc-process-docstring", process, priority=600)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
