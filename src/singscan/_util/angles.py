"""Angles: the one wrap of revolute values and differences, and a value in its joint's range.

Convention at ±π.  :func:`wrap` maps an angle to the half-open interval
``(-π, π]``: an odd multiple of π (−π, 3π, −3π, ...) maps to ``+π``, and so does
anything within ``PI_SNAP`` (1e-12 rad) of ``-π`` after reduction, so that
``wrap(-π)`` and ``wrap(π)`` are the same number whatever the last bits of the
input.  Differences of angles use the same function: ``wrap(a - b)`` is the signed
shortest turn from ``b`` to ``a``, ``+π`` for exactly opposite angles.

A revolute joint's *own* value is different: a family ``q_j = c`` is reported as
the representative of ``c + 2πk`` that lies in the joint's range ``[lo, hi]``
(``3.384``, not ``-2.899``, for a range ``[-0.0175, 3.7525]``), see
:func:`in_range`.  ``±π`` is printed only when both ``+π`` and ``-π`` are in the
range (:func:`both_pi`).
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np

#: After reduction, a value within this of −π is +π (rad).
PI_SNAP = 1e-12
#: A value this far outside its range (rad, or length unit) still counts as in it:
#: a point refined onto a set lying exactly on a limit lands a few ulps past it.
RANGE_SLACK = 1e-9


@overload
def wrap(value: float) -> float: ...


@overload
def wrap(value: np.ndarray) -> np.ndarray: ...


def wrap(value: float | np.ndarray) -> float | np.ndarray:
    """An angle, or angle difference, reduced to ``(-π, π]`` (rad).

    ``x − 2π·round(x / 2π)`` computed as ``atan2(sin x, cos x)`` (exact at the
    multiples of π that matter to within one ulp), then ``-π`` (and anything within
    ``PI_SNAP`` of it) is replaced by ``+π``.

    Args:
        value: angle(s) in rad, a float or an array.

    Returns:
        The same shape: values in ``(-π, π]``.
    """
    w = np.arctan2(np.sin(value), np.cos(value))
    w = np.where(w <= -math.pi + PI_SNAP, math.pi, w)
    if np.ndim(value) == 0 and not isinstance(value, np.ndarray):
        return float(w)
    return np.asarray(w, dtype=float)


def wrap_joints(prismatic: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Joint differences with the revolute ones wrapped (:func:`wrap`), prismatic kept.

    Args:
        prismatic: ``(n,)`` bools, True for a prismatic joint.
        delta: ``(..., n)`` differences (rad / length unit).

    Returns:
        ``delta`` with revolute entries in ``(-π, π]``.
    """
    delta = np.asarray(delta, dtype=float)
    return np.where(np.asarray(prismatic, dtype=bool), delta, wrap(delta))


def in_range(value: float, lo: float, hi: float) -> float:
    """The representative of a revolute value ``value + 2πk`` in ``[lo, hi]`` (rad).

    Among the representatives inside the range (up to ``RANGE_SLACK``), the one
    nearest the range's middle; when none is inside, the one nearest the range
    (the value is then reported outside it, as measured).  A value on a limit
    stays on it.

    Args:
        value: an angle (rad); lo, hi: the joint's limits (rad).

    Returns:
        The angle, in rad.
    """
    mid = 0.5 * (lo + hi) if math.isfinite(lo + hi) else 0.0
    k0 = round((mid - value) / (2 * math.pi))
    # value + 2πk computed from value itself, so a value already in range is exact.
    candidates = [value + 2 * math.pi * (k0 + k) if k0 + k else value for k in (-2, -1, 0, 1, 2)]
    inside = [c for c in candidates if lo - RANGE_SLACK <= c <= hi + RANGE_SLACK]
    if inside:
        return min(max(min(inside, key=lambda c: (abs(c - mid), -c)), lo), hi)
    return min(candidates, key=lambda c: max(lo - c, c - hi))


def both_pi(lo: float, hi: float, tol: float) -> bool:
    """Whether both ``-π`` and ``+π`` are in ``[lo, hi]`` (to within ``tol``, rad):
    only then is a value at π written ``±π``."""
    return lo <= -math.pi + tol and hi >= math.pi - tol


def into_range(
    q: np.ndarray, limits: np.ndarray, prismatic: np.ndarray, slack: np.ndarray | float
) -> np.ndarray | None:
    """A configuration put into the joint-limit box, or ``None`` when it is outside.

    Revolute values outside their range are moved by ``2πk`` when that brings them
    in; values outside by at most ``slack`` (a refinement landing a few ulps past a
    set that lies on a limit) are clipped onto the limit.

    Args:
        q: ``(n,)`` configuration (rad / length unit).
        limits: ``(n, 2)`` lower/upper bounds.
        prismatic: ``(n,)`` bools.
        slack: how far outside (rad / length unit, per joint or one number) still counts.

    Returns:
        The configuration in the box, or ``None``.
    """
    q = np.array(q, dtype=float)
    lo, hi = limits[:, 0], limits[:, 1]
    out = (q < lo) | (q > hi)
    for j in np.flatnonzero(out & ~np.asarray(prismatic, dtype=bool)):
        q[j] = in_range(float(q[j]), float(lo[j]), float(hi[j]))
    over = np.maximum(lo - q, q - hi)
    if np.any(over > slack):
        return None
    return np.clip(q, lo, hi)
