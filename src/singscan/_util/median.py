"""Medians along the first axis, without ``np.median``'s import of ``numpy.ma``.

``np.median`` checks its result for NaN through ``numpy.ma`` (imported on first
use, ~10 ms, a noticeable part of a small sweep).  The values here are those of
``np.median``, bit for bit, for finite input: the middle element, or the mean
``(a + b) / 2`` of the two middle ones.
"""

from __future__ import annotations

import numpy as np


def median(a: np.ndarray) -> np.ndarray:
    """Median of ``a`` along axis 0 (a 0-d array for 1-D input).

    Args:
        a: ``(N, ...)`` finite values, ``N ≥ 1``.

    Returns:
        The median over the first axis, as ``np.median(a, axis=0)``.

    Raises:
        ValueError: ``a`` is empty.
    """
    a = np.asarray(a, dtype=float)
    if a.shape[0] == 0:
        raise ValueError("a must hold at least one value")
    s = np.sort(a, axis=0)
    mid = s.shape[0] // 2
    if s.shape[0] % 2:
        return np.asarray(s[mid])
    return np.asarray((s[mid - 1] + s[mid]) / 2)
