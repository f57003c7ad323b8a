"""The JSON reference, generated from the schemas shipped in ``singscan/schemas/``.

When the build starts, each shipped schema becomes one page,
``reference/schemas/<name>.md`` (generated, not committed): its title and description,
a table of every field (nested fields as dotted paths, ``[]`` for array items, local
``$ref`` definitions followed) with its type, whether it is required and its
description, and the schema document itself.
A new schema file appears in the site without any edit here.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sphinx.application import Sphinx

import singscan.report.schema as shipped

OUT = Path(__file__).resolve().parents[1] / "reference" / "schemas"


def _cell(text: str) -> str:
    """One Markdown table cell: one line, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _deref(node: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    """The definition a local ``$ref`` (``#/$defs/name``) points to, else ``node``.

    An ``allOf`` of objects is read as one object: its parts' fields together.
    """
    if isinstance(node.get("allOf"), list):
        merged: dict[str, Any] = {"type": "object", "properties": {}, "required": []}
        for part in node["allOf"]:
            part = _deref(part, root) if isinstance(part, dict) else {}
            merged["properties"].update(part.get("properties", {}))
            merged["required"] += list(part.get("required", []))
            merged.setdefault("description", part.get("description"))
        rest = {k: v for k, v in node.items() if k != "allOf"}
        return {**merged, **rest}
    ref = node.get("$ref")
    if not isinstance(ref, str) or not ref.startswith("#/"):
        return node
    target: Any = root
    for part in ref[2:].split("/"):
        target = target.get(part, {}) if isinstance(target, dict) else {}
    return {**target, **{k: v for k, v in node.items() if k != "$ref"}}


def _type(node: dict[str, Any], root: dict[str, Any]) -> str:
    node = _deref(node, root)
    kinds = node.get("type")
    if kinds is None:
        for key in ("anyOf", "oneOf"):
            if key in node:
                return " or ".join(_type(n, root) for n in node[key])
        if "const" in node:
            return f"`{json.dumps(node['const'])}`"
        if "enum" in node:
            return "one of " + ", ".join(f"`{json.dumps(v)}`" for v in node["enum"])
        return "any"
    text = " or ".join(kinds) if isinstance(kinds, list) else str(kinds)
    if "enum" in node:
        text += " (" + ", ".join(f"`{json.dumps(v)}`" for v in node["enum"]) + ")"
    if "const" in node:
        text += f" (`{json.dumps(node['const'])}`)"
    items = node.get("items")
    if isinstance(items, dict) and items:
        text += f" of {_type(items, root)}"
    return text


def _rows(
    node: dict[str, Any], root: dict[str, Any], prefix: str, out: list[str], seen: frozenset
) -> None:
    """Table rows for the properties of ``node`` and, recursively, of their parts.

    A local ``$ref`` is followed (its fields appear under the referring field's path),
    once per path: a definition that refers to itself is not unrolled.
    """
    node = _deref(node, root)
    required = set(node.get("required", []))
    for name, sub in node.get("properties", {}).items():
        if not isinstance(sub, dict):
            continue
        path = f"{prefix}{name}"
        ref = sub.get("$ref")
        description = sub.get("description") or _deref(sub, root).get("description", "")
        out.append(
            f"| `{path}` | {_cell(_type(sub, root))} | {'yes' if name in required else ''} "
            f"| {_cell(description)} |"
        )
        if ref in seen:
            continue
        inner = seen | {ref} if ref else seen
        _rows(sub, root, f"{path}.", out, inner)
        items = _deref(sub, root).get("items")
        if isinstance(items, dict):
            _rows(items, root, f"{path}[].", out, inner | {items.get("$ref")})


def page(stem: str) -> str:
    """The Markdown page of one shipped schema."""
    text = shipped.schema_text(stem)
    doc = json.loads(text)
    title = doc.get("title", f"singscan.{stem}")
    lines = [
        f"# `{title}`",
        "",
        "Generated from the schema shipped with singscan "
        f"(`singscan/schemas/{stem}.json`; `singscan schema {stem}` prints it).",
        "",
        doc.get("description", ""),
        "",
        "## Fields",
        "",
    ]
    header = ["| field | type | required | description |", "| --- | --- | --- | --- |"]
    forms = doc.get("oneOf") if "properties" not in doc else None
    if isinstance(forms, list):  # one document of several forms (one limb, or several)
        for i, form in enumerate(forms, 1):
            lines += [f"### Form {i} of {len(forms)}", "", *header]
            _rows(_deref(form, doc), doc, "", lines, frozenset({form.get("$ref")}))
            lines.append("")
    else:
        lines += header
        _rows(doc, doc, "", lines, frozenset())
    lines += ["", "## The schema document", "", "```json", text.rstrip(), "```", ""]
    return "\n".join(lines)


def generate(app: Sphinx) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    wanted = {f"{stem}.md": page(stem) for stem in shipped.available()}
    for old in OUT.glob("*.md"):
        if old.name not in wanted:
            old.unlink()
    for name, text in wanted.items():
        target = OUT / name
        # Rewrite only what changed, so an incremental build does not re-read every page.
        if not target.exists() or target.read_text() != text:
            target.write_text(text)


def setup(app: Sphinx) -> dict[str, Any]:
    app.connect("builder-inited", generate)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
