"""Arithmetic on batch entries that are either Python floats (constant over the
batch) or ``(B,)`` arrays, folding the constants.

Most placements of real arms are axis-aligned: their rotations hold exact 0
and ±1.  Carrying those as floats and skipping the multiplications by them
keeps the numpy kinematics and Gram products short.  Results never alias a
mutable buffer the caller could later update in place.
"""

from __future__ import annotations

import numpy as np

Number = float | np.ndarray


def mul(a: Number, b: Number) -> Number:
    """``a · b``, exact for the constants 0 and ±1."""
    if isinstance(a, float):
        a, b = b, a
    if isinstance(b, float):
        if isinstance(a, float):
            return a * b
        if b == 0.0:
            return 0.0
        if b == 1.0:
            return a
        if b == -1.0:
            return -a
        return a * b
    return a * b


def add(a: Number, b: Number) -> Number:
    """``a + b``, skipping an exact 0."""
    if isinstance(a, float) and a == 0.0:
        return b
    if isinstance(b, float) and b == 0.0:
        return a
    return a + b


def sub(a: Number, b: Number) -> Number:
    """``a − b``, skipping an exact 0."""
    if isinstance(b, float) and b == 0.0:
        return a
    if isinstance(a, float) and a == 0.0:
        return -b
    return a - b


def lin(terms: list) -> Number:
    """``Σ coef · value`` over ``(float coef, value)`` pairs, folding constants."""
    const = 0.0
    arr = None
    fresh = False  # arr is a temporary of ours (safe to update in place)
    for coef, v in terms:
        coef = float(coef)
        if coef == 0.0:
            continue
        if isinstance(v, float):
            const += coef * v
            continue
        if arr is None:
            if coef == 1.0:
                arr, fresh = v, False
            else:
                arr, fresh = v * coef, True
        else:
            if not fresh:
                arr, fresh = arr.copy(), True
            if coef == 1.0:
                arr += v
            elif coef == -1.0:
                arr -= v
            else:
                arr += v * coef
    if arr is None:
        return const
    if const != 0.0:
        arr = arr + const
    return arr
