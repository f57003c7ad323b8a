"""The JSON contract: schemas of every ``--json`` output, shipped with the package.

Each output object names its schema in its ``schema`` field, ``singscan.<name>/<version>``
(``singscan.check/1``, ``singscan.path/2``, …); the JSON Schema (draft 2020-12)
for it is ``schemas/<name>.json`` inside the package.  Objects may carry more
fields than a schema lists (``additionalProperties`` is allowed): removing or
renaming a field bumps the version, adding one does not.

Each schema is self-contained: a schema that includes another (``poses`` the
``check`` object, ``sweep-limbs`` the ``sweep`` object) carries a verbatim copy
of it under ``$defs``, so any JSON Schema validator can use it alone, offline.

Whatever ``schemas/*.json`` exist are available; nothing here lists them.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from singscan.exceptions import MissingExtraError, OptionError

SCHEMA_DIR = Path(__file__).parents[1] / "schemas"
_ID = re.compile(r"^(?:singscan\.)?([a-z0-9_-]+)(?:/(\d+))?(?:\.json)?$")


def available() -> list[str]:
    """Names of the shipped schemas (``check``, ``path``, …), sorted."""
    return sorted(p.stem for p in SCHEMA_DIR.glob("*.json"))


def _name(name: str) -> str:
    """``check`` from ``check``, ``singscan.check`` or ``singscan.check/1``.

    A version, when given, must be the shipped one: ``singscan.check/2`` is not
    ``check/1``, and a consumer asking for it must not get ``check/1``.
    """
    m = _ID.match(name.strip().lower())
    names = available()
    if m is None or m.group(1) not in names:
        raise OptionError(f"unknown schema {name!r} (available: {', '.join(names) or 'none'})")
    if m.group(2) is not None:
        shipped = _title(m.group(1))
        if shipped != f"singscan.{m.group(1)}/{int(m.group(2))}":
            raise OptionError(f"unknown schema {name!r}: this singscan ships {shipped}")
    return m.group(1)


def _title(stem: str) -> str:
    return str(json.loads((SCHEMA_DIR / f"{stem}.json").read_text()).get("title", ""))


def schema_text(name: str) -> str:
    """The schema document as shipped."""
    return (SCHEMA_DIR / f"{_name(name)}.json").read_text()


def load_schema(name: str) -> dict[str, Any]:
    """The schema for ``name`` (``check`` or ``singscan.check/1``) as a dict."""
    return json.loads(schema_text(name))


def schema_id(name: str) -> str:
    """The ``singscan.<name>/<version>`` its outputs carry (the schema's ``title``)."""
    return str(load_schema(name).get("title", f"singscan.{_name(name)}"))


def validate(obj: dict[str, Any]) -> None:
    """Validate an output object against the schema its ``schema`` field names.

    Needs the ``jsonschema`` package (``singscan[test]``); raises
    ``jsonschema.ValidationError`` on a mismatch.
    """
    try:
        import jsonschema
    except ImportError:
        raise MissingExtraError(
            "validating JSON needs jsonschema: pip install 'singscan[test]'"
        ) from None
    name = obj.get("schema") if isinstance(obj, dict) else None
    if not isinstance(name, str):
        raise OptionError("the object has no 'schema' field naming its schema")
    schema = load_schema(name)
    if schema.get("title") != name:
        raise OptionError(f"{name!r} does not match the shipped {schema.get('title')!r}")
    jsonschema.Draft202012Validator(schema).validate(obj)
