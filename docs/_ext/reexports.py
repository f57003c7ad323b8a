"""Cross-references to re-exported names resolve to where the name is defined.

Docstrings may name an object by the module that re-exports it
(``singscan.trajectory.waypoints.WAYPOINT_BLOCK``, defined in ``singscan.trajectory.table``); the
API reference documents each object once, in its defining module.  When such a
reference finds no target, this handler imports the object through the path written
and retargets the reference to the documented object that *is* that object.
"""

from __future__ import annotations

import importlib
from typing import Any

from docutils import nodes
from sphinx.addnodes import pending_xref
from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment

_MISSING = object()


def _resolve(path: str) -> Any:
    """The object ``singscan.a.b.name`` names, or ``_MISSING``."""
    module, _, name = path.rpartition(".")
    while module:
        try:
            obj: Any = importlib.import_module(module)
        except ImportError:
            module, _, head = module.rpartition(".")
            name = f"{head}.{name}"
            continue
        for part in name.split("."):
            obj = getattr(obj, part, _MISSING)
            if obj is _MISSING:
                return _MISSING
        return obj
    return _MISSING


def missing_reference(
    app: Sphinx, env: BuildEnvironment, node: pending_xref, contnode: nodes.Element
) -> nodes.Element | None:
    target = node.get("reftarget", "")
    if node.get("refdomain") != "py" or not target.startswith("singscan."):
        return None
    obj = _resolve(target)
    if obj is _MISSING:
        return None
    domain = env.get_domain("py")
    leaf = target.rpartition(".")[2]
    for name, _dispname, _kind, _doc, _anchor, _prio in domain.get_objects():
        if name == target or not name.endswith(f".{leaf}"):
            continue
        if _resolve(name) is obj:
            node["reftarget"] = name
            builder = app.builder
            found = domain.resolve_xref(
                env, node["refdoc"], builder, node["reftype"], name, node, contnode
            )
            if found is None:  # the role's kind differs from the object's (:func: of a class)
                hits = domain.resolve_any_xref(env, node["refdoc"], builder, name, node, contnode)
                found = hits[0][1] if hits else None
            return found
    return None


def setup(app: Sphinx) -> dict[str, Any]:
    app.connect("missing-reference", missing_reference)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
