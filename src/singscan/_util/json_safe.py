"""Strict JSON: every output is finite, plain Python and valid per its schema.

The one sanitiser for every command's JSON: non-finite floats become ``null``
(JSON has no NaN or ∞; an infinite κ means "singular", which the output says
elsewhere) and numpy scalars and arrays become Python numbers and lists.
"""

from __future__ import annotations

import json
import math
from typing import Any, SupportsFloat

import numpy as np


def finite(x: SupportsFloat) -> float | None:
    """``x`` as a float, or ``None`` when it is NaN or infinite.

    Args:
        x: any real number (Python or numpy).

    Returns:
        ``float(x)`` when finite, else ``None`` (JSON ``null``).
    """
    value = float(x)
    return value if math.isfinite(value) else None


def json_safe(obj: Any) -> Any:
    """Recursively replace non-finite floats by ``None`` and numpy types by Python ones.

    Args:
        obj: dicts, lists, tuples, numpy arrays and scalars, and plain values.

    Returns:
        The same structure built from dicts (string keys), lists, bools, ints,
        finite floats, ``None`` and the other plain values untouched.
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return finite(obj)
    return obj


def dumps(obj: Any) -> str:
    """JSON text with no NaN/Infinity (``allow_nan=False`` guards the guarantee).

    Args:
        obj: anything :func:`json_safe` accepts.

    Returns:
        Indented JSON text.
    """
    return json.dumps(json_safe(obj), allow_nan=False, indent=2)
