"""The ``singscan-public-api`` directive: a summary table of the names ``singscan`` exports.

The names come from ``singscan.__all__`` and each object's own ``__module__``, so the
table follows the package without an edit here; each row links to the name's entry
in the page of the module that defines it.
"""

from __future__ import annotations

from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

import singscan


class PublicApi(SphinxDirective):
    """An autosummary of ``singscan.__all__``, each name under its home module."""

    def run(self) -> list[nodes.Node]:
        names = []
        for name in singscan.__all__:
            obj = getattr(singscan, name)
            # Where the object is defined (a home module may re-export it from another).
            module = getattr(obj, "__module__", None)
            if callable(obj) and module and module.startswith("singscan."):
                names.append(f"{module}.{obj.__qualname__}")
        text = [".. autosummary::", "", *(f"   {n}" for n in names)]
        container = nodes.container()
        self.state.nested_parse(StringList(text, source="singscan-public-api"), 0, container)
        return container.children


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("singscan-public-api", PublicApi)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
